// The SQLite store: breeding sessions, their members, votes and picks, session
// events, visibility and the gallery (migrations 0004, 0005 and 0006). Every change
// to a session records its event in the same transaction, so WatchSession's
// event ids never skip a committed change nor report an uncommitted one.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"
#include "server/storage/sqlite_statements.h"
#include "server/storage/sqlite_store_impl.h"

namespace evo::storage::internal {
namespace {

std::optional<SessionRole> RoleOf(const SessionRecord& session,
                                  const std::string& user) {
  for (const SessionMember& m : session.members) {
    if (m.user == user) return m.role;
  }
  return std::nullopt;
}

// A session event of `kind` by `actor`, stamped with the population's current
// generation and now.
absl::Status RecordEvent(Connection& db, const SessionRecord& session,
                         SessionEvent event) {
  EVO_ASSIGN_OR_RETURN(const PopulationRecord population,
                               LoadPopulation(db, session.population_id));
  event.session_id = session.id;
  event.generation = population.generation;
  event.time_ms = NowMs();
  return InsertEvent(db, event);
}

// Inside a write: the session, if the genome is in its population's current
// generation (NOT_FOUND / FAILED_PRECONDITION otherwise) and `user` may vote
// (PERMISSION_DENIED for a watcher or a non-member; "" is always allowed).
absl::StatusOr<SessionRecord> CheckBallot(Connection& db, int64_t session_id,
                                          int64_t genome_id,
                                          const std::string& user,
                                          absl::string_view action) {
  EVO_ASSIGN_OR_RETURN(SessionRecord session,
                               LoadSession(db, session_id));
  if (!user.empty() && RoleOf(session, user) != SessionRole::kBreeder) {
    return absl::PermissionDeniedError(
        absl::StrCat(user, " is not a breeder of session ", session_id,
                     " and cannot ", action));
  }
  EVO_ASSIGN_OR_RETURN(const PopulationRecord population,
                               LoadPopulation(db, session.population_id));
  EVO_ASSIGN_OR_RETURN(const GenomeRecord genome,
                               LoadGenome(db, genome_id));
  if (genome.population_id != population.id ||
      genome.generation != population.generation) {
    return absl::FailedPreconditionError(
        absl::StrCat("genome ", genome_id, " is not in the current generation ",
                     population.generation));
  }
  return session;
}

}  // namespace

absl::StatusOr<SessionRecord> SqliteStoreImpl::CreateSession(
    const SessionRecord& session) {
  if (session.brood_size < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("session brood_size ", session.brood_size, " is below 1"));
  }
  EVO_RETURN_IF_ERROR(NotNaN(session.vote_weight, "vote_weight"));
  return Write<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_ASSIGN_OR_RETURN(const PopulationRecord population,
                                     LoadPopulation(db, session.population_id));
        EVO_ASSIGN_OR_RETURN(
            const std::optional<int64_t> taken,
            FindSessionIdByCode(db, session.join_code));
        if (taken.has_value()) {
          return absl::AlreadyExistsError("the session join_code is in use");
        }
        SessionRecord record = session;
        record.create_time_ms = NowMs();
        EVO_ASSIGN_OR_RETURN(record.id, InsertSession(db, record));
        EVO_RETURN_IF_ERROR(
            UpsertMember(db, record.id, {record.owner, SessionRole::kBreeder},
                         record.create_time_ms));
        EVO_RETURN_IF_ERROR(SetBreedingMode(
            db, record.population_id, record.vote_weight, record.picks_only));
        if (population.visibility == Visibility::kPrivate) {
          EVO_RETURN_IF_ERROR(
              SetVisibilityRow(db, population.id, Visibility::kMembers));
        }
        SessionEvent created;
        created.kind = SessionEventKind::kCreated;
        created.actor = record.owner;
        created.subject = record.owner;
        created.role = SessionRole::kBreeder;
        EVO_RETURN_IF_ERROR(RecordEvent(db, record, created));
        return LoadSession(db, record.id);
      });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::GetSession(int64_t id) {
  return Read<SessionRecord>(
      [&](Connection& db) { return LoadSession(db, id); });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::FindSessionByJoinCode(
    const std::string& join_code) {
  return Read<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> id,
                                     FindSessionIdByCode(db, join_code));
        if (!id.has_value()) {
          return absl::NotFoundError("join code does not exist");
        }
        return LoadSession(db, *id);
      });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::SetSessionMember(
    int64_t session_id, const SessionMember& member, const std::string& actor) {
  return Write<SessionRecord>([&](Connection& db)
                                  -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const SessionRecord session,
                                 LoadSession(db, session_id));
    EVO_ASSIGN_OR_RETURN(const bool exists,
                                 UserExists(db, member.user));
    if (!exists) {
      return absl::NotFoundError(
          absl::StrCat("user ", member.user, " does not exist"));
    }
    if (member.user == session.owner && member.role != SessionRole::kBreeder) {
      return absl::FailedPreconditionError(
          "the session's owner is always a breeder");
    }
    EVO_RETURN_IF_ERROR(DeleteDeparture(db, session_id, member.user));
    const std::optional<SessionRole> before = RoleOf(session, member.user);
    if (before == member.role) return session;
    EVO_RETURN_IF_ERROR(UpsertMember(db, session_id, member, NowMs()));
    SessionEvent event;
    event.kind = before.has_value() ? SessionEventKind::kRoleChanged
                                    : SessionEventKind::kJoined;
    event.actor = actor;
    event.subject = member.user;
    event.role = member.role;
    EVO_RETURN_IF_ERROR(RecordEvent(db, session, event));
    return LoadSession(db, session_id);
  });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::JoinSessionByCode(
    const std::string& join_code, const std::string& user) {
  return Write<SessionRecord>([&](Connection& db)
                                  -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> id,
                                 FindSessionIdByCode(db, join_code));
    if (!id.has_value()) return absl::NotFoundError("join code does not exist");
    EVO_ASSIGN_OR_RETURN(const SessionRecord session,
                                 LoadSession(db, *id));
    if (RoleOf(session, user).has_value()) return session;
    EVO_ASSIGN_OR_RETURN(const bool exists, UserExists(db, user));
    if (!exists) {
      return absl::NotFoundError(absl::StrCat("user ", user, " does not exist"));
    }
    EVO_ASSIGN_OR_RETURN(const std::optional<Departure> departure,
                                 FindDeparture(db, *id, user));
    if (departure.has_value() && departure->removed) {
      return absl::PermissionDeniedError(absl::StrCat(
          "the owner removed ", user, " from session ", *id,
          "; only an invitation brings ", user, " back"));
    }
    const SessionMember member{
        user, departure.has_value() ? departure->role : SessionRole::kBreeder};
    EVO_RETURN_IF_ERROR(DeleteDeparture(db, *id, user));
    EVO_RETURN_IF_ERROR(UpsertMember(db, *id, member, NowMs()));
    SessionEvent event;
    event.kind = SessionEventKind::kJoined;
    event.actor = user;
    event.subject = user;
    event.role = member.role;
    EVO_RETURN_IF_ERROR(RecordEvent(db, session, event));
    return LoadSession(db, *id);
  });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::SetSessionJoinCode(
    int64_t session_id, const std::string& join_code) {
  return Write<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_RETURN_IF_ERROR(SetJoinCode(db, session_id, join_code));
        return LoadSession(db, session_id);
      });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::RemoveSessionMember(
    int64_t session_id, const std::string& user, const std::string& actor) {
  return Write<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_ASSIGN_OR_RETURN(const SessionRecord session,
                                     LoadSession(db, session_id));
        if (user == session.owner) {
          return absl::FailedPreconditionError(
              absl::StrCat(user, " owns session ", session_id,
                           " and cannot leave it; delete the session instead"));
        }
        const std::optional<SessionRole> role = RoleOf(session, user);
        EVO_RETURN_IF_ERROR(DeleteMemberRow(db, session_id, user));
        const Departure departure{role.value_or(SessionRole::kBreeder),
                                  /*removed=*/actor != user};
        EVO_RETURN_IF_ERROR(
            RecordDeparture(db, session_id, user, departure, NowMs()));
        SessionEvent event;
        event.kind = SessionEventKind::kLeft;
        event.actor = actor;
        event.subject = user;
        EVO_RETURN_IF_ERROR(RecordEvent(db, session, event));
        return LoadSession(db, session_id);
      });
}

absl::Status SqliteStoreImpl::DeleteSession(int64_t session_id) {
  return WriteStatus(
      [&](Connection& db) { return DeleteSessionRow(db, session_id); });
}

absl::StatusOr<std::vector<SessionRecord>> SqliteStoreImpl::ListSessions(
    const std::string& member, int64_t after_id, int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Sessions = std::vector<SessionRecord>;
  return Read<Sessions>([&](Connection& db) -> absl::StatusOr<Sessions> {
    EVO_ASSIGN_OR_RETURN(const std::vector<int64_t> ids,
                                 ListSessionIds(db, member, after_id, limit));
    Sessions sessions;
    for (const int64_t id : ids) {
      EVO_ASSIGN_OR_RETURN(SessionRecord s, LoadSession(db, id));
      sessions.push_back(std::move(s));
    }
    return sessions;
  });
}

absl::StatusOr<bool> SqliteStoreImpl::IsSessionBreeder(
    int64_t population_id, const std::string& user) {
  return Read<bool>([&](Connection& db) {
    return IsMemberOfPopulation(db, population_id, user,
                                /*breeders_only=*/true);
  });
}

absl::StatusOr<bool> SqliteStoreImpl::IsSessionMember(int64_t population_id,
                                                      const std::string& user) {
  return Read<bool>([&](Connection& db) {
    return IsMemberOfPopulation(db, population_id, user);
  });
}

absl::StatusOr<std::vector<SessionEvent>> SqliteStoreImpl::ListSessionEvents(
    int64_t session_id, int64_t after_id, int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Events = std::vector<SessionEvent>;
  return Read<Events>([&](Connection& db) -> absl::StatusOr<Events> {
    EVO_RETURN_IF_ERROR(LoadSession(db, session_id).status());
    return LoadEvents(db, session_id, after_id, limit);
  });
}

absl::StatusOr<int64_t> SqliteStoreImpl::LastSessionEventId(
    int64_t session_id) {
  return Read<int64_t>([&](Connection& db) -> absl::StatusOr<int64_t> {
    EVO_RETURN_IF_ERROR(LoadSession(db, session_id).status());
    EVO_ASSIGN_OR_RETURN(
        Statement s, db.Prepare("SELECT COALESCE(MAX(id), 0) FROM "
                                "session_events WHERE session_id = ?1"));
    s.BindInt(1, session_id);
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    return row ? s.Int(0) : 0;
  });
}

absl::StatusOr<PopulationRecord> SqliteStoreImpl::SetVisibility(
    int64_t population_id, Visibility visibility) {
  if (visibility != Visibility::kPrivate && visibility != Visibility::kPublic &&
      visibility != Visibility::kMembers) {
    return absl::InvalidArgumentError(
        absl::StrCat("visibility ", static_cast<int>(visibility),
                     " is not private (1), public (2) or members (3)"));
  }
  return Write<PopulationRecord>(
      [&](Connection& db) -> absl::StatusOr<PopulationRecord> {
        EVO_RETURN_IF_ERROR(LoadPopulation(db, population_id).status());
        if (visibility == Visibility::kPrivate) {
          EVO_ASSIGN_OR_RETURN(const int64_t sessions,
                                       CountSessionsOf(db, population_id));
          if (sessions > 0) {
            return absl::FailedPreconditionError(absl::StrCat(
                "population ", population_id, " has ", sessions,
                " breeding session(s) whose members would lose sight of it; "
                "delete them first, or choose MEMBERS"));
          }
        }
        EVO_RETURN_IF_ERROR(
            SetVisibilityRow(db, population_id, visibility));
        return LoadPopulation(db, population_id);
      });
}

absl::Status SqliteStoreImpl::SetVote(int64_t session_id, int64_t genome_id,
                                      const std::string& user, int value) {
  if (value < -1 || value > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("vote value ", value, " is not -1, 0 or +1"));
  }
  return WriteStatus([&](Connection& db) -> absl::Status {
    EVO_ASSIGN_OR_RETURN(
        const SessionRecord session,
        CheckBallot(db, session_id, genome_id, user, "vote"));
    EVO_RETURN_IF_ERROR(WriteBallot(
        db, "votes", session_id, genome_id, user,
        value == 0 ? std::nullopt : std::optional<int>(value), NowMs()));
    SessionEvent event;
    event.kind = SessionEventKind::kVote;
    event.actor = user;
    event.genome_id = genome_id;
    event.value = value;
    return RecordEvent(db, session, event);
  });
}

absl::Status SqliteStoreImpl::SetPick(int64_t session_id, int64_t genome_id,
                                      const std::string& user, bool picked) {
  return WriteStatus([&](Connection& db) -> absl::Status {
    EVO_ASSIGN_OR_RETURN(
        const SessionRecord session,
        CheckBallot(db, session_id, genome_id, user, "pick"));
    EVO_RETURN_IF_ERROR(
        WriteBallot(db, "picks", session_id, genome_id, user,
                    picked ? std::optional<int>(1) : std::nullopt, NowMs()));
    SessionEvent event;
    event.kind = SessionEventKind::kPick;
    event.actor = user;
    event.genome_id = genome_id;
    event.value = picked ? 1 : 0;
    return RecordEvent(db, session, event);
  });
}

absl::StatusOr<std::vector<Ballot>> SqliteStoreImpl::ListBallots(
    int64_t population_id, int64_t generation) {
  return Read<std::vector<Ballot>>(
      [&](Connection& db) -> absl::StatusOr<std::vector<Ballot>> {
        EVO_RETURN_IF_ERROR(LoadPopulation(db, population_id).status());
        return LoadBallots(db, population_id, generation);
      });
}

absl::StatusOr<GalleryEntry> SqliteStoreImpl::Publish(
    int64_t genome_id, const std::string& title, const std::string& publisher) {
  return Write<GalleryEntry>(
      [&](Connection& db) -> absl::StatusOr<GalleryEntry> {
        EVO_ASSIGN_OR_RETURN(const GenomeRecord genome,
                                     LoadGenome(db, genome_id));
        if (genome.state != GenomeState::kDone) {
          return absl::FailedPreconditionError(absl::StrCat(
              "genome ", genome_id,
              genome.state == GenomeState::kFailed
                  ? " failed its evaluation and cannot be published"
                  : " is not evaluated yet; publish it once it is"));
        }
        EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> existing,
                                     FindGalleryIdByGenome(db, genome_id));
        if (existing.has_value()) {
          return absl::AlreadyExistsError(
              absl::StrCat("genome ", genome_id,
                           " is already in the gallery as entry ", *existing));
        }
        EVO_ASSIGN_OR_RETURN(
            const int64_t id,
            InsertGalleryEntry(db, genome_id, title, publisher, NowMs()));
        EVO_ASSIGN_OR_RETURN(std::vector<GalleryEntry> entries,
                                     LoadGallery(db, id, 0, 1, ""));
        if (entries.empty()) return GalleryEntryNotFound(id);
        return std::move(entries[0]);
      });
}

absl::StatusOr<GalleryEntry> SqliteStoreImpl::GetGalleryEntry(int64_t id) {
  return Read<GalleryEntry>(
      [&](Connection& db) -> absl::StatusOr<GalleryEntry> {
        EVO_ASSIGN_OR_RETURN(std::vector<GalleryEntry> entries,
                                     LoadGallery(db, id, 0, 1, ""));
        if (entries.empty() || id < 1) return GalleryEntryNotFound(id);
        return std::move(entries[0]);
      });
}

absl::StatusOr<std::vector<GalleryEntry>> SqliteStoreImpl::ListGallery(
    int64_t before_id, int limit, const std::string& species) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Entries = std::vector<GalleryEntry>;
  return Read<Entries>([&](Connection& db) {
    return LoadGallery(db, std::nullopt, before_id, limit, species);
  });
}

absl::StatusOr<std::optional<int64_t>> SqliteStoreImpl::FindGalleryEntry(
    int64_t genome_id) {
  return Read<std::optional<int64_t>>(
      [&](Connection& db) { return FindGalleryIdByGenome(db, genome_id); });
}

absl::Status SqliteStoreImpl::Unpublish(int64_t entry_id) {
  return WriteStatus(
      [&](Connection& db) { return DeleteGalleryRow(db, entry_id); });
}

}  // namespace evo::storage::internal

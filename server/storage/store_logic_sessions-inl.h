// Internal to server/storage (included by store_logic.h): StoreLogic's
// breeding sessions, their members, votes and picks, session events,
// visibility and the gallery. Every change to a session records its event in
// the same transaction, so WatchSession's event ids never skip a committed
// change nor report an uncommitted one.
#ifndef EVO_SERVER_STORAGE_STORE_LOGIC_SESSIONS_INL_H_
#define EVO_SERVER_STORAGE_STORE_LOGIC_SESSIONS_INL_H_

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"
#include "server/storage/store_logic.h"

namespace evo::storage::internal {

inline std::optional<SessionRole> RoleOf(const SessionRecord& session,
                                         const std::string& user) {
  for (const SessionMember& m : session.members) {
    if (m.user == user) return m.role;
  }
  return std::nullopt;
}

// A session event of `kind` by `actor`, stamped with the population's current
// generation and now.
template <typename Db>
absl::Status RecordEvent(Db& db, const SessionRecord& session,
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
template <typename Db>
absl::StatusOr<SessionRecord> CheckBallot(Db& db, int64_t session_id,
                                          int64_t genome_id,
                                          const std::string& user,
                                          absl::string_view action) {
  EVO_ASSIGN_OR_RETURN(SessionRecord session, LoadSession(db, session_id));
  if (!user.empty() && RoleOf(session, user) != SessionRole::kBreeder) {
    return absl::PermissionDeniedError(
        absl::StrCat(user, " is not a breeder of session ", session_id,
                     " and cannot ", action));
  }
  EVO_ASSIGN_OR_RETURN(const PopulationRecord population,
                       LoadPopulation(db, session.population_id));
  EVO_ASSIGN_OR_RETURN(const GenomeRecord genome, LoadGenome(db, genome_id));
  if (genome.population_id != population.id ||
      genome.generation != population.generation) {
    return absl::FailedPreconditionError(
        absl::StrCat("genome ", genome_id, " is not in the current generation ",
                     population.generation));
  }
  return session;
}

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::CreateSession(
    const SessionRecord& session) {
  if (session.brood_size < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("session brood_size ", session.brood_size, " is below 1"));
  }
  EVO_RETURN_IF_ERROR(NotNaN(session.vote_weight, "vote_weight"));
  return Write<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const PopulationRecord population,
                         LoadPopulation(db, session.population_id));
    EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> taken,
                         FindSessionIdByCode(db, session.join_code));
    if (taken.has_value()) {
      return absl::AlreadyExistsError("the session join_code is in use");
    }
    SessionRecord record = session;
    record.create_time_ms = NowMs();
    EVO_ASSIGN_OR_RETURN(record.id, InsertSession(db, record));
    EVO_RETURN_IF_ERROR(UpsertMember(db, record.id,
                                     {record.owner, SessionRole::kBreeder},
                                     record.create_time_ms));
    EVO_RETURN_IF_ERROR(SetBreedingMode(db, record.population_id,
                                        record.vote_weight, record.picks_only));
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

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::GetSession(int64_t id) {
  return Read<SessionRecord>([&](Db& db) { return LoadSession(db, id); });
}

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::FindSessionByJoinCode(
    const std::string& join_code) {
  return Read<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> id,
                         FindSessionIdByCode(db, join_code));
    if (!id.has_value()) {
      return absl::NotFoundError("join code does not exist");
    }
    return LoadSession(db, *id);
  });
}

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::SetSessionMember(
    int64_t session_id, const SessionMember& member, const std::string& actor) {
  return Write<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const SessionRecord session,
                         LoadSession(db, session_id));
    EVO_ASSIGN_OR_RETURN(const bool exists, UserExists(db, member.user));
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

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::JoinSessionByCode(
    const std::string& join_code, const std::string& user) {
  return Write<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
    EVO_ASSIGN_OR_RETURN(const std::optional<int64_t> id,
                         FindSessionIdByCode(db, join_code));
    if (!id.has_value()) return absl::NotFoundError("join code does not exist");
    EVO_ASSIGN_OR_RETURN(const SessionRecord session, LoadSession(db, *id));
    if (RoleOf(session, user).has_value()) return session;
    EVO_ASSIGN_OR_RETURN(const bool exists, UserExists(db, user));
    if (!exists) {
      return absl::NotFoundError(
          absl::StrCat("user ", user, " does not exist"));
    }
    EVO_ASSIGN_OR_RETURN(const std::optional<Departure> departure,
                         FindDeparture(db, *id, user));
    if (departure.has_value() && departure->removed) {
      return absl::PermissionDeniedError(
          absl::StrCat("the owner removed ", user, " from session ", *id,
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

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::SetSessionJoinCode(
    int64_t session_id, const std::string& join_code) {
  return Write<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
    EVO_RETURN_IF_ERROR(SetJoinCode(db, session_id, join_code));
    return LoadSession(db, session_id);
  });
}

template <typename Backend>
absl::StatusOr<SessionRecord> StoreLogic<Backend>::RemoveSessionMember(
    int64_t session_id, const std::string& user, const std::string& actor) {
  return Write<SessionRecord>([&](Db& db) -> absl::StatusOr<SessionRecord> {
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

template <typename Backend>
absl::Status StoreLogic<Backend>::DeleteSession(int64_t session_id) {
  return WriteStatus([&](Db& db) { return DeleteSessionRow(db, session_id); });
}

template <typename Backend>
absl::StatusOr<std::vector<SessionRecord>> StoreLogic<Backend>::ListSessions(
    const std::string& member, int64_t after_id, int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Sessions = std::vector<SessionRecord>;
  return Read<Sessions>([&](Db& db) -> absl::StatusOr<Sessions> {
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

template <typename Backend>
absl::StatusOr<bool> StoreLogic<Backend>::IsSessionBreeder(
    int64_t population_id, const std::string& user) {
  return Read<bool>([&](Db& db) {
    return IsMemberOfPopulation(db, population_id, user,
                                /*breeders_only=*/true);
  });
}

template <typename Backend>
absl::StatusOr<bool> StoreLogic<Backend>::IsSessionMember(
    int64_t population_id, const std::string& user) {
  return Read<bool>(
      [&](Db& db) { return IsMemberOfPopulation(db, population_id, user); });
}

template <typename Backend>
absl::StatusOr<std::vector<SessionEvent>>
StoreLogic<Backend>::ListSessionEvents(int64_t session_id, int64_t after_id,
                                       int limit) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Events = std::vector<SessionEvent>;
  return Read<Events>([&](Db& db) -> absl::StatusOr<Events> {
    EVO_RETURN_IF_ERROR(LoadSession(db, session_id).status());
    return LoadEvents(db, session_id, after_id, limit);
  });
}

template <typename Backend>
absl::StatusOr<int64_t> StoreLogic<Backend>::LastSessionEventId(
    int64_t session_id) {
  return Read<int64_t>([&](Db& db) -> absl::StatusOr<int64_t> {
    EVO_RETURN_IF_ERROR(LoadSession(db, session_id).status());
    return LastEventIdIn(db, session_id);
  });
}

template <typename Backend>
absl::StatusOr<PopulationRecord> StoreLogic<Backend>::SetVisibility(
    int64_t population_id, Visibility visibility) {
  EVO_RETURN_IF_ERROR(CheckVisibility(visibility));
  return Write<PopulationRecord>(
      [&](Db& db) -> absl::StatusOr<PopulationRecord> {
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
        EVO_RETURN_IF_ERROR(SetVisibilityRow(db, population_id, visibility));
        return LoadPopulation(db, population_id);
      });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::SetVote(int64_t session_id, int64_t genome_id,
                                          const std::string& user, int value) {
  if (value < -1 || value > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("vote value ", value, " is not -1, 0 or +1"));
  }
  return WriteStatus([&](Db& db) -> absl::Status {
    EVO_ASSIGN_OR_RETURN(const SessionRecord session,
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

template <typename Backend>
absl::Status StoreLogic<Backend>::SetPick(int64_t session_id, int64_t genome_id,
                                          const std::string& user,
                                          bool picked) {
  return WriteStatus([&](Db& db) -> absl::Status {
    EVO_ASSIGN_OR_RETURN(const SessionRecord session,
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

template <typename Backend>
absl::StatusOr<std::vector<Ballot>> StoreLogic<Backend>::ListBallots(
    int64_t population_id, int64_t generation) {
  return Read<std::vector<Ballot>>(
      [&](Db& db) -> absl::StatusOr<std::vector<Ballot>> {
        EVO_RETURN_IF_ERROR(LoadPopulation(db, population_id).status());
        return LoadBallots(db, population_id, generation);
      });
}

template <typename Backend>
absl::StatusOr<GalleryEntry> StoreLogic<Backend>::Publish(
    int64_t genome_id, const std::string& title, const std::string& publisher) {
  return Write<GalleryEntry>([&](Db& db) -> absl::StatusOr<GalleryEntry> {
    EVO_ASSIGN_OR_RETURN(const GenomeRecord genome, LoadGenome(db, genome_id));
    if (genome.state != GenomeState::kDone) {
      return absl::FailedPreconditionError(
          absl::StrCat("genome ", genome_id,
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

template <typename Backend>
absl::StatusOr<GalleryEntry> StoreLogic<Backend>::GetGalleryEntry(int64_t id) {
  return Read<GalleryEntry>([&](Db& db) -> absl::StatusOr<GalleryEntry> {
    EVO_ASSIGN_OR_RETURN(std::vector<GalleryEntry> entries,
                         LoadGallery(db, id, 0, 1, ""));
    if (entries.empty() || id < 1) return GalleryEntryNotFound(id);
    return std::move(entries[0]);
  });
}

template <typename Backend>
absl::StatusOr<std::vector<GalleryEntry>> StoreLogic<Backend>::ListGallery(
    int64_t before_id, int limit, const std::string& species) {
  EVO_RETURN_IF_ERROR(CheckLimit(limit));
  using Entries = std::vector<GalleryEntry>;
  return Read<Entries>([&](Db& db) {
    return LoadGallery(db, std::nullopt, before_id, limit, species);
  });
}

template <typename Backend>
absl::StatusOr<std::optional<int64_t>> StoreLogic<Backend>::FindGalleryEntry(
    int64_t genome_id) {
  return Read<std::optional<int64_t>>(
      [&](Db& db) { return FindGalleryIdByGenome(db, genome_id); });
}

template <typename Backend>
absl::Status StoreLogic<Backend>::Unpublish(int64_t entry_id) {
  return WriteStatus([&](Db& db) { return DeleteGalleryRow(db, entry_id); });
}

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_STORE_LOGIC_SESSIONS_INL_H_

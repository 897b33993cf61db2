// The SQLite store: breeding sessions, their members, votes and picks, session
// events and the gallery (migrations 0004 and 0005).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/storage/sqlite_statements.h"
#include "server/storage/sqlite_store_impl.h"
#include "server/storage/status_macros.h"

namespace evo::storage::internal {

absl::StatusOr<SessionRecord> SqliteStoreImpl::CreateSession(
    const SessionRecord& session) {
  if (session.brood_size < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("session brood_size ", session.brood_size, " is below 1"));
  }
  EVO_STORAGE_RETURN_IF_ERROR(NotNaN(session.vote_weight, "vote_weight"));
  return Write<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_STORAGE_RETURN_IF_ERROR(
            internal::LoadPopulation(db, session.population_id).status());
        EVO_STORAGE_ASSIGN_OR_RETURN(
            const std::optional<int64_t> taken,
            internal::FindSessionIdByCode(db, session.join_code));
        if (taken.has_value()) {
          return absl::AlreadyExistsError("the session join_code is in use");
        }
        SessionRecord record = session;
        record.create_time_ms = NowMs();
        EVO_STORAGE_ASSIGN_OR_RETURN(record.id,
                                     internal::InsertSession(db, record));
        EVO_STORAGE_RETURN_IF_ERROR(internal::UpsertMember(
            db, record.id, {record.owner, SessionRole::kBreeder},
            record.create_time_ms));
        EVO_STORAGE_RETURN_IF_ERROR(internal::SetBreedingMode(
            db, record.population_id, record.vote_weight, record.picks_only));
        return internal::LoadSession(db, record.id);
      });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::GetSession(int64_t id) {
  return Read<SessionRecord>(
      [&](Connection& db) { return internal::LoadSession(db, id); });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::FindSessionByJoinCode(
    const std::string& join_code) {
  return Read<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_STORAGE_ASSIGN_OR_RETURN(
            const std::optional<int64_t> id,
            internal::FindSessionIdByCode(db, join_code));
        if (!id.has_value()) {
          return absl::NotFoundError("join code does not exist");
        }
        return internal::LoadSession(db, *id);
      });
}

absl::StatusOr<SessionRecord> SqliteStoreImpl::SetSessionMember(
    int64_t session_id, const SessionMember& member) {
  return Write<SessionRecord>(
      [&](Connection& db) -> absl::StatusOr<SessionRecord> {
        EVO_STORAGE_ASSIGN_OR_RETURN(const SessionRecord session,
                                     internal::LoadSession(db, session_id));
        EVO_STORAGE_ASSIGN_OR_RETURN(const bool exists,
                                     internal::UserExists(db, member.user));
        if (!exists) {
          return absl::NotFoundError(
              absl::StrCat("user ", member.user, " does not exist"));
        }
        if (member.user == session.owner &&
            member.role != SessionRole::kBreeder) {
          return absl::FailedPreconditionError(
              "the session's owner is always a breeder");
        }
        EVO_STORAGE_RETURN_IF_ERROR(
            internal::UpsertMember(db, session_id, member, NowMs()));
        return internal::LoadSession(db, session_id);
      });
}

// Inside a write: NOT_FOUND / FAILED_PRECONDITION unless the genome is in the
// session population's current generation.
absl::Status CheckBallotTarget(Connection& db, int64_t session_id,
                               int64_t genome_id) {
  EVO_STORAGE_ASSIGN_OR_RETURN(const SessionRecord session,
                               internal::LoadSession(db, session_id));
  EVO_STORAGE_ASSIGN_OR_RETURN(
      const PopulationRecord population,
      internal::LoadPopulation(db, session.population_id));
  EVO_STORAGE_ASSIGN_OR_RETURN(const GenomeRecord genome,
                               internal::LoadGenome(db, genome_id));
  if (genome.population_id != population.id ||
      genome.generation != population.generation) {
    return absl::FailedPreconditionError(
        absl::StrCat("genome ", genome_id, " is not in the current generation ",
                     population.generation));
  }
  return absl::OkStatus();
}

absl::Status SqliteStoreImpl::SetVote(int64_t session_id, int64_t genome_id,
                                      const std::string& user, int value) {
  if (value < -1 || value > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("vote value ", value, " is not -1, 0 or +1"));
  }
  return WriteStatus([&](Connection& db) -> absl::Status {
    EVO_STORAGE_RETURN_IF_ERROR(CheckBallotTarget(db, session_id, genome_id));
    return internal::WriteBallot(
        db, "votes", session_id, genome_id, user,
        value == 0 ? std::nullopt : std::optional<int>(value), NowMs());
  });
}

absl::Status SqliteStoreImpl::SetPick(int64_t session_id, int64_t genome_id,
                                      const std::string& user, bool picked) {
  return WriteStatus([&](Connection& db) -> absl::Status {
    EVO_STORAGE_RETURN_IF_ERROR(CheckBallotTarget(db, session_id, genome_id));
    return internal::WriteBallot(db, "picks", session_id, genome_id, user,
                                 picked ? std::optional<int>(1) : std::nullopt,
                                 NowMs());
  });
}

absl::StatusOr<std::vector<Ballot>> SqliteStoreImpl::ListBallots(
    int64_t population_id, int64_t generation) {
  return Read<std::vector<Ballot>>(
      [&](Connection& db) -> absl::StatusOr<std::vector<Ballot>> {
        EVO_STORAGE_RETURN_IF_ERROR(
            internal::LoadPopulation(db, population_id).status());
        return internal::LoadBallots(db, population_id, generation);
      });
}

}  // namespace evo::storage::internal

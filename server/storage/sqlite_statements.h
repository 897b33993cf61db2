// Internal to server/storage: the SQL of the store (schema: migrations/*.sql)
// and the conversions between rows and records. Each function runs its
// statements on the given connection, inside whatever transaction the caller
// opened: the writer's batch transaction for writes, a read transaction for
// reads.
#ifndef EVO_SERVER_STORAGE_SQLITE_STATEMENTS_H_
#define EVO_SERVER_STORAGE_SQLITE_STATEMENTS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/store.h"
#include "server/storage/store_checks.h"

namespace evo::storage::internal {

// Populations.
absl::StatusOr<PopulationRecord> LoadPopulation(Connection& db, int64_t id);
// Store::ListPopulations (viewer "": every population).
absl::StatusOr<std::vector<PopulationRecord>> LoadPopulations(
    Connection& db, int64_t after_id, int limit, const std::string& viewer);
// Inserts every field but id (returned); create_time_ms is taken from `record`.
absl::StatusOr<int64_t> InsertPopulation(Connection& db,
                                         const PopulationRecord& record);
absl::Status UpdateProgress(Connection& db, int64_t id, int64_t generation,
                            int64_t target_generation);
// NOT_FOUND when there is no such population. Cascades to its genomes.
absl::Status DeletePopulationRow(Connection& db, int64_t id);

// Genomes.
// Inserts a pending genome and its parents; returns the record as stored.
absl::StatusOr<GenomeRecord> InsertGenome(Connection& db, int64_t population_id,
                                          int64_t generation, int index,
                                          const NewGenome& genome,
                                          int64_t create_time_ms);
// InsertGenome for each genome, genomes[i] with index indexes[i], in order;
// their records.
absl::StatusOr<std::vector<GenomeRecord>> InsertGenomes(
    Connection& db, int64_t population_id, int64_t generation,
    const std::vector<int>& indexes, const std::vector<NewGenome>& genomes,
    int64_t create_time_ms);
// The genome with its parents, or nullopt.
absl::StatusOr<std::optional<GenomeRecord>> FindGenome(Connection& db,
                                                       int64_t id);
absl::StatusOr<GenomeRecord> LoadGenome(Connection& db, int64_t id);
// Validated by the caller: the population exists, limit in range.
absl::StatusOr<std::vector<GenomeRecord>> QueryGenomes(
    Connection& db, const GenomeQuery& query);
// The SQL of QueryGenomes and CountGenomes for `query` (its parameters bound
// by them), for tests of their query plans.
std::string ListGenomesSql(const GenomeQuery& query);
std::string CountGenomesSql(const GenomeQuery& query);
// How many rows QueryGenomes would give without the limit.
absl::StatusOr<int64_t> CountGenomeRows(Connection& db,
                                        const GenomeQuery& query);
// Done genomes of one generation, by id (points and picked unset: the
// store's logic adds the ballots).
absl::StatusOr<std::vector<GenomeRecord>> LoadDoneGenomes(Connection& db,
                                                          int64_t population_id,
                                                          int64_t generation);
absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinished(Connection& db);
absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinishedIn(
    Connection& db, int64_t population_id);
// The fence of a shared database's coordinators (coordination.h): an SQLite
// file has one server, which drives every population.
inline absl::Status CheckLeaseOf(Connection&, int64_t) {
  return absl::OkStatus();
}
inline absl::Status CheckLeaseOfGenomes(Connection&,
                                        const std::vector<int64_t>&) {
  return absl::OkStatus();
}
absl::StatusOr<int64_t> CountAllUnfinished(Connection& db);
// Populations with this owner.
absl::StatusOr<int64_t> CountPopulationsOf(Connection& db,
                                           const std::string& owner);
// Unfinished genomes of the populations with this owner.
absl::StatusOr<int64_t> CountUnfinishedOfOwner(Connection& db,
                                               const std::string& owner);
absl::StatusOr<int64_t> CountUnfinishedIn(Connection& db, int64_t population_id,
                                          int64_t generation);
// MAX(idx) + 1 of the generation, 0 when it has no member.
absl::StatusOr<int64_t> NextIndex(Connection& db, int64_t population_id,
                                  int64_t generation);
// Store::SummarizeGenerations of generations first..last (validated by the
// caller: 0 <= first <= last <= the population's generation), one summary
// each, in order (generation_stats.cc).
absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerationRows(
    Connection& db, int64_t population_id, int64_t first, int64_t last);
// pending -> running; any other state (or a missing genome) is left alone.
absl::Status SetRunning(Connection& db, int64_t genome_id);
// Stores the outcome (done or failed); a missing genome is ignored.
absl::Status SetOutcome(Connection& db, const EvaluationOutcome& outcome);
// Both, for many genomes, in order (a later outcome for a genome wins).
absl::Status SetRunning(Connection& db, const std::vector<int64_t>& ids);
absl::Status SetOutcomes(Connection& db,
                         const std::vector<EvaluationOutcome>& outcomes);

// Store::NewestGenomeId.
absl::StatusOr<int64_t> NewestGenomeIdIn(Connection& db);
// Store::DatabaseSizeBytes.
absl::StatusOr<int64_t> DatabaseBytes(Connection& db);

// Users (Store::AddUser and friends, with the same errors). Each runs inside
// the caller's write (or read) transaction.
absl::StatusOr<UserRecord> UpsertUser(Connection& db, const std::string& name,
                                      const std::string& token_sha256,
                                      int64_t now_ms);
absl::Status RevokeUserRow(Connection& db, const std::string& name,
                           int64_t now_ms);
absl::StatusOr<UserRecord> FindUserByHash(Connection& db,
                                          const std::string& token_sha256);
// Every user, revoked ones too, by name.
absl::StatusOr<std::vector<UserRecord>> ListUserRows(Connection& db);

// Sessions, votes and picks (sqlite_session_statements.cc).
absl::StatusOr<int64_t> InsertSession(Connection& db,
                                      const SessionRecord& session);
absl::StatusOr<std::optional<int64_t>> FindSessionIdByCode(
    Connection& db, const std::string& join_code);
// With its members.
absl::StatusOr<SessionRecord> LoadSession(Connection& db, int64_t id);
absl::Status UpsertMember(Connection& db, int64_t session_id,
                          const SessionMember& member, int64_t now_ms);
absl::StatusOr<bool> UserExists(Connection& db, const std::string& name);
absl::Status SetBreedingMode(Connection& db, int64_t population_id,
                             double vote_weight, bool picks_only);
// table "votes" or "picks"; no value deletes the user's row on the genome.
absl::Status WriteBallot(Connection& db, const char* table, int64_t session_id,
                         int64_t genome_id, const std::string& user,
                         std::optional<int> value, int64_t now_ms);
absl::StatusOr<std::vector<Ballot>> LoadBallots(Connection& db,
                                                int64_t population_id,
                                                int64_t generation);

// Session events, membership and visibility (migrations/0005_sharing.sql).
absl::Status InsertEvent(Connection& db, const SessionEvent& event);
// A kAdvanced event in every session of the population.
absl::Status InsertAdvancedEvents(Connection& db, int64_t population_id,
                                  int64_t generation, const std::string& actor,
                                  int64_t now_ms);
// The newest event's id of the session, 0 when it has none.
absl::StatusOr<int64_t> LastEventIdIn(Connection& db, int64_t session_id);
absl::StatusOr<std::vector<SessionEvent>> LoadEvents(Connection& db,
                                                     int64_t session_id,
                                                     int64_t after_id,
                                                     int limit);
// Departures (migrations/0006_session_departures.sql): the role a user had
// when it left, and whether the owner removed it. RecordDeparture replaces an
// earlier row; DeleteDeparture deletes none quietly.
absl::Status RecordDeparture(Connection& db, int64_t session_id,
                             const std::string& user, const Departure& d,
                             int64_t now_ms);
absl::StatusOr<std::optional<Departure>> FindDeparture(
    Connection& db, int64_t session_id, const std::string& user);
absl::Status DeleteDeparture(Connection& db, int64_t session_id,
                             const std::string& user);
// ALREADY_EXISTS when another session has the code.
absl::Status SetJoinCode(Connection& db, int64_t session_id,
                         const std::string& join_code);
// NOT_FOUND "bob is not a member of session 3".
absl::Status DeleteMemberRow(Connection& db, int64_t session_id,
                             const std::string& user);
absl::Status DeleteSessionRow(Connection& db, int64_t session_id);
absl::StatusOr<std::vector<int64_t>> ListSessionIds(Connection& db,
                                                    const std::string& member,
                                                    int64_t after_id,
                                                    int limit);
// breeders_only: members with the breeder role only.
absl::StatusOr<bool> IsMemberOfPopulation(Connection& db, int64_t population_id,
                                          const std::string& user,
                                          bool breeders_only = false);
absl::StatusOr<int64_t> CountSessionsOf(Connection& db, int64_t population_id);
absl::Status SetVisibilityRow(Connection& db, int64_t population_id,
                              Visibility visibility);

// The gallery.
absl::StatusOr<int64_t> InsertGalleryEntry(Connection& db, int64_t genome_id,
                                           const std::string& title,
                                           const std::string& publisher,
                                           int64_t now_ms);
absl::StatusOr<std::optional<int64_t>> FindGalleryIdByGenome(Connection& db,
                                                             int64_t genome_id);
// Entries newest first: only `id` when set; ids < before_id unless 0; of
// `species` unless "".
absl::StatusOr<std::vector<GalleryEntry>> LoadGallery(
    Connection& db, std::optional<int64_t> id, int64_t before_id, int limit,
    const std::string& species);
absl::Status DeleteGalleryRow(Connection& db, int64_t id);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_SQLITE_STATEMENTS_H_

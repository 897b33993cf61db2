// Internal to server/storage: the SQL of the PostgreSQL store (schema:
// migrations/postgresql/*.sql) and the conversions between rows and records.
// Every function has the contract of its namesake in sqlite_statements.h (the
// same arguments, results and errors), so StoreLogic (store_logic.h) runs
// unchanged on either; each runs inside the caller's transaction.
#ifndef EVO_SERVER_STORAGE_PG_STATEMENTS_H_
#define EVO_SERVER_STORAGE_PG_STATEMENTS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/storage/pg_coordination.h"
#include "server/storage/pg_db.h"
#include "server/storage/store.h"
#include "server/storage/store_checks.h"

namespace evo::storage::internal {

// Populations.
absl::StatusOr<PopulationRecord> LoadPopulation(PgConnection& db, int64_t id);
// Store::ListPopulations (viewer "": every population).
absl::StatusOr<std::vector<PopulationRecord>> LoadPopulations(
    PgConnection& db, int64_t after_id, int limit, const std::string& viewer);
// Inserts every field but id (returned); create_time_ms is taken from `record`.
absl::StatusOr<int64_t> InsertPopulation(PgConnection& db,
                                         const PopulationRecord& record);
absl::Status UpdateProgress(PgConnection& db, int64_t id, int64_t generation,
                            int64_t target_generation);
// NOT_FOUND when there is no such population. Cascades to its genomes.
absl::Status DeletePopulationRow(PgConnection& db, int64_t id);

// Genomes.
// Inserts pending genomes, genomes[i] with index indexes[i], in one
// statement; their records as stored, in order.
absl::StatusOr<std::vector<GenomeRecord>> InsertGenomes(
    PgConnection& db, int64_t population_id, int64_t generation,
    const std::vector<int>& indexes, const std::vector<NewGenome>& genomes,
    int64_t create_time_ms);
// The genome with its parents, or nullopt.
absl::StatusOr<std::optional<GenomeRecord>> FindGenome(PgConnection& db,
                                                       int64_t id);
absl::StatusOr<GenomeRecord> LoadGenome(PgConnection& db, int64_t id);
// Validated by the caller: the population exists, limit in range.
absl::StatusOr<std::vector<GenomeRecord>> QueryGenomes(
    PgConnection& db, const GenomeQuery& query);
// How many rows QueryGenomes would give without the limit.
absl::StatusOr<int64_t> CountGenomeRows(PgConnection& db,
                                        const GenomeQuery& query);
// Done genomes of one generation, by id (points and picked unset: the
// store's logic adds the ballots).
absl::StatusOr<std::vector<GenomeRecord>> LoadDoneGenomes(PgConnection& db,
                                                          int64_t population_id,
                                                          int64_t generation);
absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinished(PgConnection& db);
absl::StatusOr<std::vector<GenomeRecord>> LoadUnfinishedIn(
    PgConnection& db, int64_t population_id);
absl::StatusOr<int64_t> CountAllUnfinished(PgConnection& db);
// Populations with this owner.
absl::StatusOr<int64_t> CountPopulationsOf(PgConnection& db,
                                           const std::string& owner);
// Unfinished genomes of the populations with this owner.
absl::StatusOr<int64_t> CountUnfinishedOfOwner(PgConnection& db,
                                               const std::string& owner);
absl::StatusOr<int64_t> CountUnfinishedIn(PgConnection& db,
                                          int64_t population_id,
                                          int64_t generation);
// MAX(idx) + 1 of the generation, 0 when it has no member.
absl::StatusOr<int64_t> NextIndex(PgConnection& db, int64_t population_id,
                                  int64_t generation);
// Store::SummarizeGenerations of generations first..last (validated by the
// caller: 0 <= first <= last <= the population's generation), one summary
// each, in order .
absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerationRows(
    PgConnection& db, int64_t population_id, int64_t first, int64_t last);
// pending -> running; any other state (or a missing genome) is left alone.
// One statement for all of them.
absl::Status SetRunning(PgConnection& db, const std::vector<int64_t>& ids);
// Stores the outcomes (done or failed) in one statement; missing genomes are
// ignored, and of two outcomes for one genome the later wins.
absl::Status SetOutcomes(PgConnection& db,
                         const std::vector<EvaluationOutcome>& outcomes);

// Store::NewestGenomeId.
absl::StatusOr<int64_t> NewestGenomeIdIn(PgConnection& db);
// Store::DatabaseSizeBytes.
absl::StatusOr<int64_t> DatabaseBytes(PgConnection& db);

// Users (Store::AddUser and friends, with the same errors). Each runs inside
// the caller's write (or read) transaction.
absl::StatusOr<UserRecord> UpsertUser(PgConnection& db, const std::string& name,
                                      const std::string& token_sha256,
                                      int64_t now_ms);
absl::Status RevokeUserRow(PgConnection& db, const std::string& name,
                           int64_t now_ms);
absl::StatusOr<UserRecord> FindUserByHash(PgConnection& db,
                                          const std::string& token_sha256);
// Every user, revoked ones too, by name.
absl::StatusOr<std::vector<UserRecord>> ListUserRows(PgConnection& db);

// Sessions, votes and picks (pg_session_statements.cc).
absl::StatusOr<int64_t> InsertSession(PgConnection& db,
                                      const SessionRecord& session);
absl::StatusOr<std::optional<int64_t>> FindSessionIdByCode(
    PgConnection& db, const std::string& join_code);
// With its members.
absl::StatusOr<SessionRecord> LoadSession(PgConnection& db, int64_t id);
absl::Status UpsertMember(PgConnection& db, int64_t session_id,
                          const SessionMember& member, int64_t now_ms);
absl::StatusOr<bool> UserExists(PgConnection& db, const std::string& name);
absl::Status SetBreedingMode(PgConnection& db, int64_t population_id,
                             double vote_weight, bool picks_only);
// table "votes" or "picks"; no value deletes the user's row on the genome.
absl::Status WriteBallot(PgConnection& db, const char* table,
                         int64_t session_id, int64_t genome_id,
                         const std::string& user, std::optional<int> value,
                         int64_t now_ms);
absl::StatusOr<std::vector<Ballot>> LoadBallots(PgConnection& db,
                                                int64_t population_id,
                                                int64_t generation);

// Session events, membership and visibility.
absl::Status InsertEvent(PgConnection& db, const SessionEvent& event);
// A kAdvanced event in every session of the population.
absl::Status InsertAdvancedEvents(PgConnection& db, int64_t population_id,
                                  int64_t generation, const std::string& actor,
                                  int64_t now_ms);
// The newest event's id of the session, 0 when it has none.
absl::StatusOr<int64_t> LastEventIdIn(PgConnection& db, int64_t session_id);
absl::StatusOr<std::vector<SessionEvent>> LoadEvents(PgConnection& db,
                                                     int64_t session_id,
                                                     int64_t after_id,
                                                     int limit);
// Departures: the role a user had
// when it left, and whether the owner removed it. RecordDeparture replaces an
// earlier row; DeleteDeparture deletes none quietly.
absl::Status RecordDeparture(PgConnection& db, int64_t session_id,
                             const std::string& user, const Departure& d,
                             int64_t now_ms);
absl::StatusOr<std::optional<Departure>> FindDeparture(PgConnection& db,
                                                       int64_t session_id,
                                                       const std::string& user);
absl::Status DeleteDeparture(PgConnection& db, int64_t session_id,
                             const std::string& user);
// ALREADY_EXISTS when another session has the code.
absl::Status SetJoinCode(PgConnection& db, int64_t session_id,
                         const std::string& join_code);
// NOT_FOUND "bob is not a member of session 3".
absl::Status DeleteMemberRow(PgConnection& db, int64_t session_id,
                             const std::string& user);
absl::Status DeleteSessionRow(PgConnection& db, int64_t session_id);
absl::StatusOr<std::vector<int64_t>> ListSessionIds(PgConnection& db,
                                                    const std::string& member,
                                                    int64_t after_id,
                                                    int limit);
// breeders_only: members with the breeder role only.
absl::StatusOr<bool> IsMemberOfPopulation(PgConnection& db,
                                          int64_t population_id,
                                          const std::string& user,
                                          bool breeders_only = false);
absl::StatusOr<int64_t> CountSessionsOf(PgConnection& db,
                                        int64_t population_id);
absl::Status SetVisibilityRow(PgConnection& db, int64_t population_id,
                              Visibility visibility);

// The gallery.
absl::StatusOr<int64_t> InsertGalleryEntry(PgConnection& db, int64_t genome_id,
                                           const std::string& title,
                                           const std::string& publisher,
                                           int64_t now_ms);
absl::StatusOr<std::optional<int64_t>> FindGalleryIdByGenome(PgConnection& db,
                                                             int64_t genome_id);
// Entries newest first: only `id` when set; ids < before_id unless 0; of
// `species` unless "".
absl::StatusOr<std::vector<GalleryEntry>> LoadGallery(
    PgConnection& db, std::optional<int64_t> id, int64_t before_id, int limit,
    const std::string& species);
absl::Status DeleteGalleryRow(PgConnection& db, int64_t id);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_PG_STATEMENTS_H_

// The durable store of populations and genomes: interfaces, one per role
// (PopulationStore, UserStore, SessionStore, GalleryStore) and Store, all of
// them, so that a PostgreSQL store can sit beside the SQLite one
// (sqlite_store.h); the service layer sees only this header and records.h.
//
// Every method is thread-safe. Writes are durable when they return OK: the data
// is committed (SQLite: WAL, one writer thread batching concurrent writes into
// one transaction) and survives a kill -9 of the process. Reads see every write
// that returned before the read started.
//
// Errors: NOT_FOUND naming the missing thing ("population 7 does not exist"),
// FAILED_PRECONDITION when the state forbids a write, INTERNAL for database
// failures.
#ifndef EVO_SERVER_STORAGE_STORE_H_
#define EVO_SERVER_STORAGE_STORE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/storage/records.h"

namespace evo::storage {

// Populations, their genomes, their evaluation and breeding (the engine's and
// most handlers' role).
class PopulationStore {
 public:
  virtual ~PopulationStore() = default;

  // Creates the population (id and create time assigned) and its generation 0
  // in one transaction. generation / target_generation are stored as given
  // (normally 0). generation0's members are stored as generation 0 (their
  // `generation` is ignored) with their own `index`; INVALID_ARGUMENT when an
  // index is negative or repeated, or a double of the record is NaN;
  // RESOURCE_EXHAUSTED past a quota.
  virtual absl::StatusOr<PopulationRecord> CreatePopulation(
      const PopulationRecord& population,
      const std::vector<NewGenome>& generation0, const Quota& quota) = 0;
  absl::StatusOr<PopulationRecord> CreatePopulation(
      const PopulationRecord& population,
      const std::vector<NewGenome>& generation0) {
    return CreatePopulation(population, generation0, Quota());
  }
  virtual absl::StatusOr<PopulationRecord> GetPopulation(int64_t id) = 0;
  // Populations with id > after_id, by id, at most `limit` ([1, 10000]), that
  // `viewer` may see: with viewer "" all of them, otherwise those it owns, the
  // public ones and those with owner "".
  virtual absl::StatusOr<std::vector<PopulationRecord>> ListPopulations(
      int64_t after_id, int limit, const std::string& viewer) = 0;
  // Every population (viewer ""): for the engine and the server's statistics.
  absl::StatusOr<std::vector<PopulationRecord>> ListPopulations(
      int64_t after_id, int limit) {
    return ListPopulations(after_id, limit, "");
  }
  // Deletes the population and all its genomes.
  virtual absl::Status DeletePopulation(int64_t id) = 0;

  // Atomically: target = max(target, generation) + generations. Returns the
  // record.
  virtual absl::StatusOr<PopulationRecord> AddTargetGenerations(
      int64_t id, int64_t generations) = 0;
  // Atomically: target = generation (evolution stops at this generation
  // boundary).
  virtual absl::StatusOr<PopulationRecord> CancelEvolution(int64_t id) = 0;

  // Inserts genomes into the population's current (newest) generation; each
  // NewGenome's `generation` is ignored and its `index` is assigned after the
  // generation's existing members. Returns them, in order. RESOURCE_EXHAUSTED
  // past the quota's max_unfinished.
  virtual absl::StatusOr<std::vector<GenomeRecord>> AddGenomes(
      int64_t population_id, const std::vector<NewGenome>& genomes,
      const Quota& quota) = 0;
  absl::StatusOr<std::vector<GenomeRecord>> AddGenomes(
      int64_t population_id, const std::vector<NewGenome>& genomes) {
    return AddGenomes(population_id, genomes, Quota());
  }
  virtual absl::StatusOr<GenomeRecord> GetGenome(int64_t id) = 0;
  // NOT_FOUND for a missing population; INVALID_ARGUMENT for a limit out of
  // range or a NaN after_fitness. kByFitnessDesc with a state other than kDone
  // is empty.
  virtual absl::StatusOr<std::vector<GenomeRecord>> ListGenomes(
      const GenomeQuery& query) = 0;
  // How many genomes ListGenomes would give for `query` without its limit,
  // page after page (the same snapshot rules: a count, not a promise). The
  // same errors, but any limit.
  virtual absl::StatusOr<int64_t> CountGenomes(const GenomeQuery& query) = 0;
  // The largest genome id assigned so far, in any population (0 before the
  // first). Ids are never reused, so every genome added later has a larger
  // one: GenomeQuery::through_id set to it bounds a listing to the genomes
  // that exist now.
  virtual absl::StatusOr<int64_t> NewestGenomeId() = 0;
  // NOT_FOUND unless 0 <= generation <= the population's generation. As
  // SummarizeGenerations(population_id, generation, 1) gives it.
  virtual absl::StatusOr<GenerationSummary> SummarizeGeneration(
      int64_t population_id, int64_t generation) = 0;
  // The summaries of generations first_generation, first_generation + 1, ...
  // up to the population's newest, at most `limit` ([1, 10000]) of them, in
  // order, one per generation: from one read of just those generations'
  // genomes (one query, one snapshot). Empty when first_generation is past
  // the newest. NOT_FOUND for a missing population; INVALID_ARGUMENT for a
  // negative first_generation or a limit out of range.
  virtual absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerations(
      int64_t population_id, int64_t first_generation, int limit) = 0;

  // Every genome still pending or running (after a restart: to be run again),
  // by id.
  virtual absl::StatusOr<std::vector<GenomeRecord>> ListUnfinished() = 0;
  // The same, of one population (a coordinator taking over its lease,
  // coordination.h). Empty for a missing population.
  virtual absl::StatusOr<std::vector<GenomeRecord>> ListUnfinished(
      int64_t population_id) = 0;
  // MarkRunning, RecordOutcomes and AdvanceGeneration are the engine's bulk
  // writes: a store may run them after the API's waiting writes (the SQLite
  // store does; batch_writer.h), never instead of them. A store shared by
  // several coordinators refuses them with ABORTED for a population whose
  // lease is not this coordinator's (coordination.h), changing nothing.
  // Pending genomes become running; others (and ids that no longer exist) are
  // left.
  virtual absl::Status MarkRunning(const std::vector<int64_t>& genome_ids) = 0;
  // Stores results (state kDone or kFailed). Outcomes for genomes that no
  // longer exist (population deleted) are ignored. An ok outcome with a NaN
  // measure is stored as failed ("the evaluation's fitness is NaN"): NaN cannot
  // be stored.
  virtual absl::Status RecordOutcomes(
      const std::vector<EvaluationOutcome>& outcomes) = 0;

  // Breeds the next generation in one read-then-write transaction (BEGIN
  // IMMEDIATE in SQLite): if the population's generation is `from_generation`,
  // its target is beyond it and none of that generation's genomes is
  // unfinished, calls `breed` with the population and that generation's done
  // genomes (by id), inserts what it returns as generation from_generation + 1
  // (pending), advances the population's generation and returns the new
  // genomes. Otherwise changes nothing and returns an empty vector. An error
  // from `breed` aborts the transaction and is returned. The children keep
  // their own `index` (INVALID_ARGUMENT when negative or repeated). `breed`
  // runs inside the write transaction, on the store's writer thread, so every
  // other write waits for it: it must be quick, and must not write to the store
  // (such a write returns FAILED_PRECONDITION instead of deadlocking).
  using Breeder = std::function<absl::StatusOr<std::vector<NewGenome>>(
      const PopulationRecord& population,
      const std::vector<GenomeRecord>& done)>;
  virtual absl::StatusOr<std::vector<GenomeRecord>> AdvanceGeneration(
      int64_t population_id, int64_t from_generation, const Breeder& breed) = 0;

  // Breeds the next generation now (a breeding session's Advance), in one
  // read-then-write transaction: FAILED_PRECONDITION "the current generation is
  // N" unless the population's generation is `expected_generation`, and
  // "generation N is still being evaluated" while one of its genomes is
  // unfinished; otherwise raises the target to at least N + 1 and breeds as
  // AdvanceGeneration does, returning the new genomes. Of concurrent calls with
  // the same expected generation exactly one succeeds.
  // Both record a kAdvanced event in every session of the population (actor
  // `actor` for AdvanceNow, "" for AdvanceGeneration).
  // RESOURCE_EXHAUSTED when the bred generation exceeds the quota's
  // max_unfinished.
  virtual absl::StatusOr<std::vector<GenomeRecord>> AdvanceNow(
      int64_t population_id, int64_t expected_generation, const Breeder& breed,
      const std::string& actor, const Quota& quota) = 0;
  absl::StatusOr<std::vector<GenomeRecord>> AdvanceNow(
      int64_t population_id, int64_t expected_generation, const Breeder& breed,
      const std::string& actor = "") {
    return AdvanceNow(population_id, expected_generation, breed, actor,
                      Quota());
  }

  // Ancestors of a genome, breadth first, up to `depth` generations back (the
  // genome itself excluded), each once. Within a level: in the order the level
  // before lists them, each genome's parents in order. Parents that no longer
  // exist are skipped. INVALID_ARGUMENT for a negative depth; 0 gives none.
  virtual absl::StatusOr<std::vector<GenomeRecord>> ListAncestors(
      int64_t genome_id, int depth) = 0;

  // Changes a population's visibility. FAILED_PRECONDITION for kPrivate while
  // the population has sessions (their members would lose sight of it).
  virtual absl::StatusOr<PopulationRecord> SetVisibility(
      int64_t population_id, Visibility visibility) = 0;

  virtual absl::StatusOr<int64_t> CountUnfinished() = 0;
  // Genomes still pending or running in the populations `owner` owns ("": those
  // made without authentication): a user's queued evaluations, for the quota.
  virtual absl::StatusOr<int64_t> CountUnfinishedByOwner(
      const std::string& owner) = 0;
  // The database's size (SQLite: page_count * page_size, committed WAL pages
  // included).
  virtual absl::StatusOr<int64_t> DatabaseSizeBytes() = 0;
};

// Accounts: the users and the SHA-256 of their tokens (auth.h, `evod user`).
class UserStore {
 public:
  virtual ~UserStore() = default;

  // Users. AddUser: ALREADY_EXISTS when an unrevoked user of that name exists;
  // re-adding a revoked user gives it the new token hash and clears revoked.
  // INVALID_ARGUMENT for a bad name or a hash that is not 64 lowercase hex
  // digits (or is another user's). RevokeUser: NOT_FOUND when there is no such
  // user; revoking a revoked user changes nothing. FindUserByTokenHash:
  // NOT_FOUND when no user has that hash or it is revoked. Never cached: a
  // revocation counts at once.
  virtual absl::StatusOr<UserRecord> AddUser(
      const std::string& name, const std::string& token_sha256) = 0;
  virtual absl::Status RevokeUser(const std::string& name) = 0;
  virtual absl::StatusOr<UserRecord> FindUserByTokenHash(
      const std::string& token_sha256) = 0;
};

// Breeding sessions: members, votes, picks and their event log.
class SessionStore {
 public:
  virtual ~SessionStore() = default;

  // Sessions. CreateSession: NOT_FOUND for a missing population, ALREADY_EXISTS
  // for a join code in use, INVALID_ARGUMENT for a brood_size < 1 or a NaN
  // vote_weight; the owner becomes a breeder member. It also sets the
  // population's breeding vote_weight and picks_only to the session's (the last
  // session created decides), in the same transaction, so that an automatic
  // Evolve run breeds with the votes too, and makes a kPrivate population
  // kMembers (a session shares it with its members). Records a kCreated event.
  // Get/FindSessionByJoinCode: NOT_FOUND
  // ("session 3 does not exist", "join code ... does not exist").
  // SetSessionMember adds the user or changes its role (NOT_FOUND for a missing
  // session or user; the owner's role stays breeder: FAILED_PRECONDITION); an
  // owner's invitation also clears a removal (see RemoveSessionMember).
  virtual absl::StatusOr<SessionRecord> CreateSession(
      const SessionRecord& session) = 0;
  virtual absl::StatusOr<SessionRecord> GetSession(int64_t id) = 0;
  virtual absl::StatusOr<SessionRecord> FindSessionByJoinCode(
      const std::string& join_code) = 0;
  // `actor` is recorded in the kJoined / kRoleChanged event (nothing is
  // recorded when the role does not change).
  virtual absl::StatusOr<SessionRecord> SetSessionMember(
      int64_t session_id, const SessionMember& member,
      const std::string& actor) = 0;
  absl::StatusOr<SessionRecord> SetSessionMember(int64_t session_id,
                                                 const SessionMember& member) {
    return SetSessionMember(session_id, member, member.user);
  }
  // Joins `user` to the session with `join_code`, in one transaction. A member
  // keeps its role (nothing is recorded); a user who left rejoins with the
  // role it had; a user the owner removed gets PERMISSION_DENIED ("the owner
  // removed bob from session 3; only an invitation brings bob back");
  // anyone else joins as a breeder. A kJoined event by `user`. NOT_FOUND for
  // an unknown code ("join code does not exist") or user.
  virtual absl::StatusOr<SessionRecord> JoinSessionByCode(
      const std::string& join_code, const std::string& user) = 0;
  // Replaces the session's join code; the old one stops working at once.
  // NOT_FOUND for a missing session, ALREADY_EXISTS for a code in use.
  virtual absl::StatusOr<SessionRecord> SetSessionJoinCode(
      int64_t session_id, const std::string& join_code) = 0;
  // Removes a member (a kLeft event by `actor`), remembering its role and,
  // when `actor` is not the member itself, that it was removed (see
  // JoinSessionByCode; SetSessionMember forgets both). NOT_FOUND for a missing
  // session or a user who is not a member ("bob is not a member of session
  // 3"); FAILED_PRECONDITION for the owner (who deletes the session instead).
  // The member's votes and picks stay, attributed to it.
  virtual absl::StatusOr<SessionRecord> RemoveSessionMember(
      int64_t session_id, const std::string& user,
      const std::string& actor) = 0;
  // Deletes the session, its members and events (votes and picks stay, with
  // no session). NOT_FOUND for a missing one.
  virtual absl::Status DeleteSession(int64_t session_id) = 0;
  // Sessions with id > after_id, by id, at most `limit` ([1, 10000]), that
  // `member` belongs to ("": every session).
  virtual absl::StatusOr<std::vector<SessionRecord>> ListSessions(
      const std::string& member, int64_t after_id, int limit) = 0;
  // Whether `user` is a member of any session on the population.
  // ... as a breeder.
  virtual absl::StatusOr<bool> IsSessionBreeder(int64_t population_id,
                                                const std::string& user) = 0;
  virtual absl::StatusOr<bool> IsSessionMember(int64_t population_id,
                                               const std::string& user) = 0;
  // The session's events with id > after_id, by id, at most `limit` ([1,
  // 10000]); NOT_FOUND for a missing session. LastSessionEventId: the newest
  // event's id (0 when none).
  virtual absl::StatusOr<std::vector<SessionEvent>> ListSessionEvents(
      int64_t session_id, int64_t after_id, int limit) = 0;
  virtual absl::StatusOr<int64_t> LastSessionEventId(int64_t session_id) = 0;
  // Records `user`'s vote (value +1 / -1; 0 withdraws it) or pick on a genome,
  // replacing that user's earlier one, in one read-then-write transaction: the
  // genome must be in the session population's current generation, else
  // FAILED_PRECONDITION "genome 12 is not in the current generation 4"
  // (NOT_FOUND for a missing session or genome, INVALID_ARGUMENT for another
  // value), and PERMISSION_DENIED unless `user` is a breeder member ("" : the
  // anonymous user of single-user mode, always allowed). Records a kVote /
  // kPick event.
  virtual absl::Status SetVote(int64_t session_id, int64_t genome_id,
                               const std::string& user, int value) = 0;
  virtual absl::Status SetPick(int64_t session_id, int64_t genome_id,
                               const std::string& user, bool picked) = 0;
  // Every vote and pick on the genomes of a population's generation, by genome
  // id then user.
  virtual absl::StatusOr<std::vector<Ballot>> ListBallots(
      int64_t population_id, int64_t generation) = 0;
};

// The gallery of published genomes.
class GalleryStore {
 public:
  virtual ~GalleryStore() = default;

  // The gallery. Publish: FAILED_PRECONDITION unless the genome is evaluated
  // (kDone), ALREADY_EXISTS when it is already published ("genome 12 is
  // already in the gallery as entry 3"), NOT_FOUND for a missing genome.
  // ListGallery: newest first, entries with id < before_id (0: from the
  // newest), at most `limit` ([1, 10000]), of one species unless "".
  // FindGalleryEntry: the entry of a genome, if it is published.
  virtual absl::StatusOr<GalleryEntry> Publish(
      int64_t genome_id, const std::string& title,
      const std::string& publisher) = 0;
  virtual absl::StatusOr<GalleryEntry> GetGalleryEntry(int64_t id) = 0;
  virtual absl::StatusOr<std::vector<GalleryEntry>> ListGallery(
      int64_t before_id, int limit, const std::string& species) = 0;
  virtual absl::StatusOr<std::optional<int64_t>> FindGalleryEntry(
      int64_t genome_id) = 0;
  // NOT_FOUND for a missing entry.
  virtual absl::Status Unpublish(int64_t entry_id) = 0;
};

// The whole store: every role, as one object (a backend implements them all;
// a caller may take only the role it needs).
class Store : public PopulationStore,
              public UserStore,
              public SessionStore,
              public GalleryStore {
 public:
  ~Store() override = default;
};

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_STORE_H_

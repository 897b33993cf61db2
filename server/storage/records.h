// The records the store keeps and returns: populations, genomes and their
// metrics, users, sessions, events, gallery entries, and the arguments of its
// queries and quotas. Plain values (copyable, no behaviour); store.h has the
// interfaces that read and write them.
#ifndef EVO_SERVER_STORAGE_RECORDS_H_
#define EVO_SERVER_STORAGE_RECORDS_H_

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "server/evolution/breeding.h"
#include "server/sim/path.h"
#include "server/sim/settings.h"

namespace evo::storage {

// Which evaluation metric is a population's fitness.
enum class FitnessMetric {
  kDisplacement = 0,
  kDistance = 1,
  kHeadHeight = 2,
  kUprightDisplacement = 3,
  kFollowPath = 4,  // -path_error against the population's fitness_path
};

// What a gait map axis measures: one of a genome's Metrics (GaitMeasure in
// the API, the same values).
enum class GaitMeasure {
  kDisplacement = 1,
  kDistance = 2,
  kHeadHeight = 3,
  kUprightDisplacement = 4,
  kMotorClock = 5,
};

struct GaitAxisRecord {
  GaitMeasure measure = GaitMeasure::kDisplacement;
  double min = 0, max = 1;  // min < max
  int bins = 10;            // [1, 100]
};

// A MAP-Elites population's grid (docs/model.md 6.9), stored bit-exact.
struct MapElitesGrid {
  GaitAxisRecord x, y;
};

// Who may see a population (server/service/access.h has the rules): the owner
// only; everyone; or the owner and the members of the population's sessions.
enum class Visibility { kPrivate = 1, kPublic = 2, kMembers = 3 };

enum class GenomeState { kPending = 0, kRunning = 1, kDone = 2, kFailed = 3 };

struct PopulationRecord {
  int64_t id = 0;  // assigned by the store, >= 1, never reused
  std::string display_name;
  std::string species;
  int size = 0;  // genomes bred per generation
  uint64_t seed = 0;
  sim::Settings settings;                // every field stored bit-exact
  evolution::BreedingSettings breeding;  // every field stored bit-exact
  FitnessMetric fitness = FitnessMetric::kDisplacement;
  // kFollowPath: the path (docs/model.md 5.8), stored bit-exact; empty for
  // every other fitness.
  sim::TargetPath fitness_path;
  // Set: the population breeds as a map of gaits (MAP-Elites); unset: the
  // plain genetic algorithm.
  std::optional<MapElitesGrid> map_elites;
  int64_t generation = 0;         // newest generation that exists
  int64_t target_generation = 0;  // Evolve's goal; == generation when idle
  int64_t create_time_ms = 0;     // Unix ms, assigned by the store
  std::string owner;  // the user who created it; "" without authentication
  Visibility visibility = Visibility::kPrivate;
};

// An account: a name and the SHA-256 of its API token (never the token).
struct UserRecord {
  std::string name;                   // 1-64 of [A-Za-z0-9_.-]
  std::string token_sha256;           // 64 lowercase hex digits
  int64_t created_ms = 0;             // Unix ms, assigned by the store
  std::optional<int64_t> revoked_ms;  // set once revoked
};

// What one evaluation measured, as the store keeps it (docs/model.md 5.2): a
// genome's results (GenomeRecord) and a worker's report of them
// (EvaluationOutcome) share this one definition.
struct Metrics {
  double fitness = 0;  // the population's fitness metric's value
  double displacement = 0;
  double distance = 0;
  double head_height = 0;
  // 0 and 1 for genomes evaluated before migrations/0007 stored them.
  double upright_displacement = 0;
  double motor_clock = 1;
  // 0 without a path, and for genomes evaluated before migrations/0008.
  double path_error = 0;
  uint64_t trace_hash = 0;
};

// A genome to insert. The store assigns id and create time; state starts
// kPending.
struct NewGenome {
  int64_t generation = 0;
  int index = 0;  // position within its generation (the breeding child index)
  std::vector<double> genes;
  evolution::Origin origin = evolution::Origin::kRandom;
  std::vector<int64_t> parents;  // genome ids, in order
  uint64_t seed = 0;
  std::string creator;  // user name, or "" for the server
};

struct GenomeRecord : Metrics {
  int64_t id = 0;
  int64_t population_id = 0;
  int64_t generation = 0;
  int index = 0;
  std::vector<double> genes;  // bit-exact
  evolution::Origin origin = evolution::Origin::kRandom;
  std::vector<int64_t> parents;
  uint64_t seed = 0;
  std::string creator;
  GenomeState state = GenomeState::kPending;
  // The inherited Metrics are set when state == kDone.
  // Set when state == kFailed.
  std::string error;
  int64_t create_time_ms = 0;
  // Interactive breeding, filled by AdvanceGeneration's `done` only (elsewhere
  // 0 / false): the sum of every user's vote (+1 / -1) on the genome, and
  // whether any user picked it.
  double points = 0;
  bool picked = false;
};

// Breeding sessions (migration 0004).
enum class SessionRole { kBreeder = 1, kWatcher = 2 };

struct SessionMember {
  std::string user;
  SessionRole role = SessionRole::kBreeder;
};

struct SessionRecord {
  int64_t id = 0;  // assigned by the store, >= 1, never reused
  int64_t population_id = 0;
  std::string owner;      // the population's owner; a breeder member
  std::string join_code;  // unique among sessions
  double vote_weight = 1.0;
  bool picks_only = false;
  int brood_size = 12;                 // >= 1
  int64_t create_time_ms = 0;          // Unix ms, assigned by the store
  std::vector<SessionMember> members;  // by user name; the owner included
};

// One user's vote and pick on one genome; a vote's value is +1 or -1, 0 for
// none.
struct Ballot {
  int64_t genome_id = 0;
  std::string user;
  int value = 0;
  bool picked = false;
};

// What happened in a session (WatchSession's events), stored in order with the
// change it reports, in the same transaction.
enum class SessionEventKind {
  kCreated = 1,      // the owner opened the session
  kJoined = 2,       // `subject` became a member with `role`
  kRoleChanged = 3,  // `subject`'s role became `role`
  kLeft = 4,         // `subject` left (actor == subject) or was removed
  kVote = 5,         // `actor` voted `value` (+1 / -1; 0 withdrew) on genome
  kPick = 6,         // `actor` picked (value 1) or unpicked (0) genome
  kAdvanced = 7,     // the population bred `generation` (actor "" : Evolve)
};

struct SessionEvent {
  int64_t id = 0;  // increasing, unique across sessions; never reused
  int64_t session_id = 0;
  SessionEventKind kind = SessionEventKind::kCreated;
  std::string actor;    // who did it; "" for the server
  std::string subject;  // kJoined, kRoleChanged, kLeft: the member concerned
  std::optional<SessionRole> role;  // kJoined, kRoleChanged
  int64_t genome_id = 0;            // kVote, kPick
  int value = 0;                    // kVote, kPick
  int64_t generation = 0;  // the population's current generation after it
  int64_t time_ms = 0;     // Unix ms
};

// A published genome (the gallery).
struct GalleryEntry {
  int64_t id = 0;  // assigned by the store, >= 1, never reused
  std::string title;
  std::string publisher;  // user name ("" without authentication)
  int64_t publish_time_ms = 0;
  GenomeRecord genome;  // as it is now
  std::string species;  // the genome's population's
};

// The result of evaluating one genome, as the workers report it.
struct EvaluationOutcome : Metrics {  // the Metrics when ok
  int64_t genome_id = 0;
  bool ok = false;  // false: failed, with `error`
  std::string error;
};

struct GenerationSummary {
  int64_t generation = 0;
  int64_t members = 0;
  int64_t done = 0;
  int64_t failed = 0;
  int64_t unfinished = 0;  // pending or running
  // Over the done members' fitnesses, every field 0 when none is done. With
  // them sorted ascending, x[0] <= ... <= x[n-1] (n = done):
  double best_fitness = 0;     // x[n-1]
  double mean_fitness = 0;     // (x[0] + x[1] + ... + x[n-1]) / n, added in order
  int64_t best_genome_id = 0;  // lowest id among the best
  double worst_fitness = 0;    // x[0]
  // Quartiles, linearly interpolated between closest ranks (numpy's default
  // "linear" method): for p = 0.25, 0.5, 0.75 and h = (n - 1) * p,
  // x[floor(h)] + (h - floor(h)) * (x[floor(h) + 1] - x[floor(h)]).
  double q1_fitness = 0;
  double median_fitness = 0;
  double q3_fitness = 0;
};

enum class GenomeOrder {
  kById = 0,  // id ascending
  kByFitnessDesc =
      1,  // done genomes only: fitness descending, then id ascending
};

struct GenomeQuery {
  int64_t population_id = 0;
  std::optional<int64_t> generation;
  std::optional<GenomeState> state;
  GenomeOrder order = GenomeOrder::kById;
  // Keyset paging. kById: only ids > after_id (also "since id" following).
  int64_t after_id = 0;
  // kByFitnessDesc: only rows strictly after (after_fitness, after_id) in the
  // order. Without it, kByFitnessDesc starts at the best (after_id is then
  // ignored).
  std::optional<double> after_fitness;
  // Only ids <= through_id (a listing bounded to the genomes that existed at
  // its start: NewestGenomeId then). Both orders.
  int64_t through_id = std::numeric_limits<int64_t>::max();
  int limit = 100;  // [1, 10000] (room for a page of 1000 plus one)
};

// Limits that a write checks inside its own transaction, against the owner of
// the population it writes: concurrent requests are serialised by the writer,
// so exactly those that fit succeed (a check made before writing would let
// all of them pass). 0 means no limit. `setting` names the limit in the
// RESOURCE_EXHAUSTED message, e.g. "evod --max-queued-per-user".
struct Quota {
  // Unfinished (pending or running) genomes of the owner's populations, the
  // write's own included.
  int64_t max_unfinished = 0;
  std::string unfinished_setting;
  // Populations the owner has, a new one included (CreatePopulation).
  int64_t max_populations = 0;
  std::string populations_setting;
};

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_RECORDS_H_

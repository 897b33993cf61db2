// Several coordinators (evod processes) on one database: leases on
// populations, and the changes the others make.
//
// One coordinator at a time drives a population (evaluates its pending
// genomes and breeds its next generation): the holder of its lease. A lease
// is taken when it is free or has expired, renewed by its holder and released
// when the holder stops. A coordinator that dies without releasing (kill -9)
// loses its leases when they expire; another then claims them and carries on
// from what is stored, so the lineage is the one a single coordinator breeds
// (breeding depends only on stored data).
//
// Fencing: a store shared this way refuses the engine's bulk writes
// (MarkRunning, RecordOutcomes, AdvanceGeneration) for a population whose
// lease another coordinator holds, with ABORTED. So a coordinator that
// stalled past its lease's expiry (a long pause, a partition) and lost the
// lease to another writes nothing more for that population. Every other
// write, from any coordinator, is allowed: the API's writes go to the
// database, and the lease holder hears of them through WaitForChanges.
//
// Thread-safe, except WaitForChanges: one thread at a time.
#ifndef EVO_SERVER_STORAGE_COORDINATION_H_
#define EVO_SERVER_STORAGE_COORDINATION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace evo::storage {

// What other coordinators changed.
struct Changes {
  // Populations whose genomes, settings, target or sessions changed, or that
  // were deleted; each once, in no particular order.
  std::vector<int64_t> populations;
  // The feed was (re)connected: changes since the last call may be missing,
  // so treat every population as changed.
  bool everything = false;
  // Another coordinator released its leases (it stopped): its populations
  // with work are free to claim now (ClaimOrphans), not only after expiry.
  bool released = false;
};

class Coordination {
 public:
  virtual ~Coordination() = default;

  // This coordinator's name, unique among those sharing the database.
  virtual const std::string& name() const = 0;
  // How long a lease lasts without renewal.
  virtual absl::Duration lease_time() const = 0;

  // Takes the population's lease if it is free, expired or already ours
  // (extending it). True when it is ours; false when another coordinator
  // holds it or the population does not exist.
  virtual absl::StatusOr<bool> Claim(int64_t population_id) = 0;
  // Takes the lease of every population that has work (an unfinished genome,
  // or a target beyond its generation) and whose lease is free or expired.
  // Returns the populations newly taken, by id.
  virtual absl::StatusOr<std::vector<int64_t>> ClaimOrphans() = 0;
  // Extends our leases of `keep` by lease_time() and releases our others.
  // Returns those of `keep` that are ours (the rest expired and were taken
  // over, or never were ours), by id.
  virtual absl::StatusOr<std::vector<int64_t>> Renew(
      const std::vector<int64_t>& keep) = 0;
  // Releases every lease of ours (a clean stop: others may take over at
  // once).
  virtual absl::Status ReleaseAll() = 0;

  // Waits up to `timeout` for changes committed by other coordinators and
  // returns them (none on timeout). The first call, and the first after a
  // lost connection, returns `everything`. UNAVAILABLE while the database
  // cannot be reached (the next call tries again).
  virtual absl::StatusOr<Changes> WaitForChanges(absl::Duration timeout) = 0;
};

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_COORDINATION_H_

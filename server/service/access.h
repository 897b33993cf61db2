// Access control of populations and their genomes (evo.proto, "Access"):
//   - the owner may do everything;
//   - a population with owner "" (made in single-user mode, evod
//     --insecure-no-auth) and every call of the anonymous Caller{""} (that
//     mode) may do everything;
//   - anyone else may read a PUBLIC population but not change it
//     (PERMISSION_DENIED), and a PRIVATE one does not exist for them: NOT_FOUND
//     with the store's message for a missing id, so that its existence does not
//     leak;
//   - a MEMBERS population is PUBLIC to the members of its sessions and
//     PRIVATE to everyone else;
//   - a published genome (in the gallery) is readable by everyone.
#ifndef EVO_SERVER_SERVICE_ACCESS_H_
#define EVO_SERVER_SERVICE_ACCESS_H_

#include <cstdint>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/service/auth.h"
#include "server/storage/store.h"

namespace evo::service {

// Readable without asking the store: the caller owns it, it is ownerless or
// public, or the caller is the anonymous user. Session membership (MEMBERS)
// is not considered: use ReadableBy.
bool Readable(const Caller& caller, const storage::PopulationRecord& p);
bool Writable(const Caller& caller, const storage::PopulationRecord& p);
// Readable, or MEMBERS and the caller is a member of one of its sessions (one
// store read, only then).
absl::StatusOr<bool> ReadableBy(storage::Store* store, const Caller& caller,
                                const storage::PopulationRecord& p);

// OK, or NOT_FOUND "population N does not exist" (Readable only).
absl::Status CanRead(const Caller& caller, const storage::PopulationRecord& p);

// OK when Writable; NOT_FOUND as CanRead when not `readable` (by default:
// Readable); otherwise PERMISSION_DENIED "only its owner (alice) can ACTION
// populations/N".
absl::Status CanWrite(const Caller& caller, const storage::PopulationRecord& p,
                      absl::string_view action);
absl::Status CanWrite(const Caller& caller, const storage::PopulationRecord& p,
                      absl::string_view action, bool readable);

// The population `id` if the caller may read it (or write it, for `action`);
// a missing one is NOT_FOUND as the store reports it.
absl::StatusOr<storage::PopulationRecord> ReadablePopulation(
    storage::Store* store, const Caller& caller, int64_t id);
absl::StatusOr<storage::PopulationRecord> WritablePopulation(
    storage::Store* store, const Caller& caller, int64_t id,
    absl::string_view action);

// The genome `id` and its population, if the caller may read that population
// or the genome is published; otherwise NOT_FOUND "genome N does not exist",
// as for a missing genome.
absl::StatusOr<std::pair<storage::GenomeRecord, storage::PopulationRecord>>
ReadableGenome(storage::Store* store, const Caller& caller, int64_t id);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_ACCESS_H_

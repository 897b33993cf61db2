// Internal to server/storage: the checks and conversions every backend's store
// makes before and around its SQL (store_logic.h), so that SQLite and
// PostgreSQL refuse the same input with the same message.
#ifndef EVO_SERVER_STORAGE_STORE_CHECKS_H_
#define EVO_SERVER_STORAGE_STORE_CHECKS_H_

#include <chrono>
#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/storage/records.h"

namespace evo::storage::internal {

// The wall clock in Unix ms: create and event times.
inline int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// INVALID_ARGUMENT "NAME is NaN, which cannot be stored" for a NaN.
absl::Status NotNaN(double value, absl::string_view name);
// INVALID_ARGUMENT unless 1 <= limit <= 10000.
absl::Status CheckLimit(int limit);
// INVALID_ARGUMENT for a NaN setting (named) or an unknown visibility.
absl::Status CheckPopulation(const PopulationRecord& p);
// INVALID_ARGUMENT unless `visibility` is one of Visibility's values.
absl::Status CheckVisibility(Visibility visibility);
// A generation given whole (generation 0, a bred one): indexes >= 0, distinct.
absl::Status CheckIndexes(const std::vector<NewGenome>& genomes);
// NaN cannot be stored. An ok outcome with a NaN measure becomes a failure
// saying so, rather than failing the whole call: the genome must not stay
// unfinished.
EvaluationOutcome Storable(const EvaluationOutcome& o);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_STORE_CHECKS_H_

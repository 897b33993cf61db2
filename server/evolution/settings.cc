// ValidateBreedingSettings (docs/model.md section 6, "Settings").
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "server/evolution/breeding.h"
#include "server/sim/exact_number.h"

namespace evo::evolution {
namespace {

// OK when lo <= value <= hi (NaN and infinities fail).
absl::Status CheckRange(const char* field, double value, double lo, double hi) {
  if (std::isfinite(value) && value >= lo && value <= hi) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("breeding.", field, " is ", sim::ExactNumber(value),
                   "; it must be in [", lo, ", ", hi, "]"));
}

absl::Status CheckIntRange(const char* field, int value, int lo, int hi) {
  if (value >= lo && value <= hi) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("breeding.", field, " is ", value, "; it must be an ",
                   "integer in [", lo, ", ", hi, "]"));
}

// Every enum here has the values 0 and 1.
absl::Status CheckEnum(const char* field, int value, const char* zero,
                       const char* one) {
  if (value == 0 || value == 1) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("breeding.", field, " is ",
                                                 value, "; it must be 0 (",
                                                 zero, ") or 1 (", one, ")"));
}

}  // namespace

absl::Status ValidateBreedingSettings(const BreedingSettings& settings,
                                      int population_size) {
  if (population_size < 1 || population_size > kMaxPopulationSize) {
    return absl::InvalidArgumentError(absl::StrCat("size is ", population_size,
                                                   "; it must be in [1, ",
                                                   kMaxPopulationSize, "]"));
  }
  const absl::Status checks[] = {
      CheckRange("mutation_rate", settings.mutation_rate, 0, 1),
      CheckRange("mutation_sigma", settings.mutation_sigma, 0, 1),
      CheckEnum("crossover", static_cast<int>(settings.crossover), "uniform",
                "one-point"),
      CheckEnum("reproduction", static_cast<int>(settings.reproduction),
                "sexual", "asexual"),
      CheckEnum("selection", static_cast<int>(settings.selection), "tournament",
                "fitness-proportional"),
      CheckIntRange("tournament_size", settings.tournament_size, 1,
                    kMaxTournamentSize),
      CheckIntRange("elitism", settings.elitism, 0, population_size),
      CheckRange("vote_weight", settings.vote_weight, 0, kMaxVoteWeight),
  };
  for (const absl::Status& status : checks) {
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

}  // namespace evo::evolution

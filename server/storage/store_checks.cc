#include "server/storage/store_checks.h"

#include <cmath>
#include <unordered_set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {

constexpr int kMaxLimit = 10000;

absl::Status CheckLimit(int limit) {
  if (limit < 1 || limit > kMaxLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit ", limit, " is outside [1, ", kMaxLimit, "]"));
  }
  return absl::OkStatus();
}

absl::Status NotNaN(double value, absl::string_view name) {
  if (std::isnan(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, " is NaN, which cannot be stored"));
  }
  return absl::OkStatus();
}

absl::Status CheckVisibility(Visibility visibility) {
  if (visibility != Visibility::kPrivate && visibility != Visibility::kPublic &&
      visibility != Visibility::kMembers) {
    return absl::InvalidArgumentError(
        absl::StrCat("visibility ", static_cast<int>(visibility),
                     " is not private (1), public (2) or members (3)"));
  }
  return absl::OkStatus();
}

absl::Status CheckPopulation(const PopulationRecord& p) {
  const sim::Settings& s = p.settings;
  const evolution::BreedingSettings& b = p.breeding;
  const std::pair<double, const char*> doubles[] = {
      {s.duration_s, "settings.duration_s"},
      {s.frame_rate, "settings.frame_rate"},
      {s.gravity, "settings.gravity"},
      {s.restitution, "settings.restitution"},
      {s.restitution_threshold, "settings.restitution_threshold"},
      {s.friction, "settings.friction"},
      {s.linear_damping, "settings.linear_damping"},
      {s.angular_damping, "settings.angular_damping"},
      {s.muscle_strength, "settings.muscle_strength"},
      {s.muscle_power, "settings.muscle_power"},
      {s.upright_fraction, "settings.upright_fraction"},
      {b.mutation_rate, "breeding.mutation_rate"},
      {b.mutation_sigma, "breeding.mutation_sigma"},
      {b.vote_weight, "breeding.vote_weight"},
  };
  for (const auto& [value, name] : doubles) {
    EVO_RETURN_IF_ERROR(NotNaN(value, name));
  }
  return CheckVisibility(p.visibility);
}

absl::Status CheckIndexes(const std::vector<NewGenome>& genomes) {
  std::unordered_set<int> seen;
  for (const NewGenome& genome : genomes) {
    if (genome.index < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("genome index ", genome.index, " is negative"));
    }
    if (!seen.insert(genome.index).second) {
      return absl::InvalidArgumentError(absl::StrCat(
          "genome index ", genome.index, " appears twice in one generation"));
    }
  }
  return absl::OkStatus();
}

EvaluationOutcome Storable(const EvaluationOutcome& o) {
  if (!o.ok) return o;
  const std::pair<double, const char*> measures[] = {
      {o.fitness, "fitness"},
      {o.displacement, "displacement"},
      {o.distance, "distance"},
      {o.head_height, "head_height"},
      {o.upright_displacement, "upright_displacement"},
      {o.motor_clock, "motor_clock"},
  };
  for (const auto& [value, name] : measures) {
    if (!std::isnan(value)) continue;
    EvaluationOutcome failed;
    failed.genome_id = o.genome_id;
    failed.error = absl::StrCat("the evaluation's ", name, " is NaN");
    return failed;
  }
  return o;
}

}  // namespace evo::storage::internal

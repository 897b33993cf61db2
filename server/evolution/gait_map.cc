#include "server/evolution/gait_map.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"

namespace evo::evolution {

int GaitAxis::BinOf(double v) const {
  if (!(max > min)) return 0;
  const double scaled = std::floor((v - min) / (max - min) * bins);
  if (!(scaled >= 0)) return 0;  // below the range (or NaN)
  return scaled >= bins ? bins - 1 : static_cast<int>(scaled);
}

absl::StatusOr<GaitAxis> ResolveGaitAxis(absl::Span<const double> values,
                                         std::optional<double> min,
                                         std::optional<double> max, int bins,
                                         const char* field) {
  GaitAxis axis;
  axis.bins = bins == 0 ? kDefaultGaitBins : bins;
  if (axis.bins < 1 || axis.bins > kMaxGaitBins) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ".bins is ", bins, "; it must be in [1, ", kMaxGaitBins, "]"));
  }
  double lo = values.empty() ? 0.0 : values[0], hi = values.empty() ? 1.0 : lo;
  for (double v : values) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  axis.min = min.value_or(lo);
  axis.max = max.value_or(hi);
  if (!std::isfinite(axis.min) || !std::isfinite(axis.max)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": min and max must be finite"));
  }
  if (axis.min > axis.max) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": min ", axis.min, " is above max ", axis.max));
  }
  return axis;
}

std::vector<GaitCell> BuildGaitMap(absl::Span<const GaitSample> samples,
                                   const GaitAxis& x, const GaitAxis& y) {
  std::map<std::pair<int, int>, GaitCell> cells;  // keyed (y, x): the order
  for (const GaitSample& s : samples) {
    const int bx = x.BinOf(s.x), by = y.BinOf(s.y);
    auto [it, added] = cells.try_emplace({by, bx});
    GaitCell& cell = it->second;
    ++cell.count;
    const bool better = added || s.fitness > cell.best_fitness ||
                        (s.fitness == cell.best_fitness && s.id < cell.best_id);
    if (!better) continue;
    cell.x = bx;
    cell.y = by;
    cell.best_id = s.id;
    cell.best_fitness = s.fitness;
    cell.best_x = s.x;
    cell.best_y = s.y;
  }
  std::vector<GaitCell> out;
  out.reserve(cells.size());
  for (auto& [key, cell] : cells) out.push_back(cell);
  return out;
}

absl::StatusOr<std::vector<Offspring>> BreedMapElites(
    const std::vector<Candidate>& candidates,
    const std::vector<std::pair<double, double>>& measures, const GaitAxis& x,
    const GaitAxis& y, int size, const BreedingSettings& settings,
    uint64_t population_seed, int64_t generation) {
  if (absl::Status valid = ValidateBreedingSettings(settings, size);
      !valid.ok()) {
    return valid;
  }
  if (generation < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "generation is ", generation, "; a bred generation must be >= 1"));
  }
  if (candidates.empty()) {
    return absl::InvalidArgumentError("no candidates to breed from");
  }
  if (measures.size() != candidates.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        measures.size(), " measures for ", candidates.size(), " candidates"));
  }
  std::vector<GaitSample> samples;
  std::map<int64_t, size_t> by_id;
  for (size_t k = 0; k < candidates.size(); ++k) {
    const Candidate& c = candidates[k];
    if (!std::isfinite(c.fitness) || !std::isfinite(measures[k].first) ||
        !std::isfinite(measures[k].second)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "candidate ", c.id, " has a non-finite fitness or measure"));
    }
    if (c.genes.size() != candidates[0].genes.size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "candidate ", c.id, " has ", c.genes.size(), " genes; candidate ",
          candidates[0].id, " has ", candidates[0].genes.size()));
    }
    samples.push_back({c.id, c.fitness, measures[k].first, measures[k].second});
    by_id[c.id] = k;
  }
  std::vector<const Candidate*> elites;
  for (const GaitCell& cell : BuildGaitMap(samples, x, y)) {
    elites.push_back(&candidates[by_id.at(cell.best_id)]);
  }
  const uint64_t gen = static_cast<uint64_t>(generation);
  const uint64_t e = elites.size();
  std::vector<Offspring> children;
  children.reserve(elites.size() + static_cast<size_t>(size));
  for (uint64_t i = 0; i < e + static_cast<uint64_t>(size); ++i) {
    Offspring child;
    child.seed = StreamSeed(population_seed, gen, i);
    if (i < e) {
      child.genes = elites[i]->genes;
      child.origin = Origin::kElite;
      child.parents = {elites[i]->id};
      children.push_back(std::move(child));
      continue;
    }
    children.push_back(BreedOne(settings, child.seed,
                                [&](RandomStream* stream) -> const Candidate& {
                                  return *elites[stream->Below(e)];
                                }));
  }
  return children;
}

}  // namespace evo::evolution

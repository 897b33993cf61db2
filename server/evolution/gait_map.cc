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

}  // namespace evo::evolution

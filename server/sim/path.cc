#include "server/sim/path.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/sim/math.h"

namespace evo::sim {
namespace {

absl::Status PathError(absl::string_view field, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

}  // namespace

absl::Status ValidateTargetPath(const TargetPath& path, int dims) {
  const size_t values = path.points.size();
  if (values % static_cast<size_t>(dims) != 0) {
    return PathError(
        "points", absl::StrCat(values, " coordinates are not whole points of ",
                               dims, " (x, y", dims == 3 ? ", z)" : ")"));
  }
  const size_t count = values / static_cast<size_t>(dims);
  if (count < static_cast<size_t>(kMinPathPoints) ||
      count > static_cast<size_t>(kMaxPathPoints)) {
    return PathError("points",
                     absl::StrCat(count, " points; a path has ", kMinPathPoints,
                                  " to ", kMaxPathPoints));
  }
  for (size_t i = 0; i < values; ++i) {
    const double v = path.points[i];
    if (!(std::fabs(v) <= kMaxPathCoordinate)) {
      return PathError(absl::StrCat("points[", i, "]"),
                       absl::StrCat(v, " is not a finite coordinate within +-",
                                    kMaxPathCoordinate, " standing heights"));
    }
  }
  if (path.times.empty()) return absl::OkStatus();
  if (path.times.size() != count) {
    return PathError("times",
                     absl::StrCat(path.times.size(), " times for ", count,
                                  " points; give one per point or none"));
  }
  for (size_t i = 0; i < count; ++i) {
    const double t = path.times[i];
    if (!(std::fabs(t) <= kMaxPathTime)) {
      return PathError(
          absl::StrCat("times[", i, "]"),
          absl::StrCat(t, " is not a finite time within +-", kMaxPathTime));
    }
    if (i > 0 && t < path.times[i - 1]) {
      return PathError(
          absl::StrCat("times[", i, "]"),
          absl::StrCat(t, " is before the time of the point before, ",
                       path.times[i - 1]));
    }
  }
  if (!(path.times.back() > path.times.front())) {
    return PathError("times", "the last time must be after the first");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<const CompiledPath>> CompiledPath::Compile(
    const TargetPath& path, int dims) {
  if (absl::Status valid = ValidateTargetPath(path, dims); !valid.ok()) {
    return valid;
  }
  std::shared_ptr<CompiledPath> compiled(new CompiledPath());
  compiled->dims_ = dims;
  compiled->source_ = path;
  compiled->points_ = path.points;
  const size_t n = path.points.size() / static_cast<size_t>(dims);
  std::vector<double>& u = compiled->fraction_;
  u.resize(n);
  if (!path.times.empty()) {
    // u_i = (t_i - t_0) / (t_last - t_0); exactly 0 first and 1 last.
    const double span = path.times.back() - path.times.front();
    for (size_t i = 0; i < n; ++i)
      u[i] = (path.times[i] - path.times.front()) / span;
    return std::shared_ptr<const CompiledPath>(std::move(compiled));
  }
  // Arc length: s_0 = 0, s_i = s_{i-1} + |p_i - p_{i-1}|; u_i = s_i / s_last.
  u[0] = 0.0;
  for (size_t i = 1; i < n; ++i) {
    double squared = 0.0;
    for (int d = 0; d < dims; ++d) {
      const double delta =
          compiled->points_[i * static_cast<size_t>(dims) +
                            static_cast<size_t>(d)] -
          compiled->points_[(i - 1) * static_cast<size_t>(dims) +
                            static_cast<size_t>(d)];
      squared += delta * delta;
    }
    u[i] = u[i - 1] + Sqrt(squared);
  }
  const double length = u[n - 1];
  for (size_t i = 0; i < n; ++i) {
    // A path of length 0 (every point the same) is "stay here": any spread
    // gives the same target.
    u[i] = length > 0.0 ? u[i] / length
                        : static_cast<double>(i) / static_cast<double>(n - 1);
  }
  return std::shared_ptr<const CompiledPath>(std::move(compiled));
}

void CompiledPath::At(double u, int* segment, double* out) const {
  const int last = point_count() - 1;
  int a = *segment;
  // The segment [u_a, u_{a+1}] holding u; the last one holds u >= 1.
  while (a + 1 < last && fraction_[static_cast<size_t>(a + 1)] < u) ++a;
  *segment = a;
  const double ua = fraction_[static_cast<size_t>(a)];
  const double ub = fraction_[static_cast<size_t>(a + 1)];
  double f = ub > ua ? (u - ua) / (ub - ua) : 0.0;
  f = f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
  for (int d = 0; d < dims_; ++d) {
    const double pa = Point(a, d), pb = Point(a + 1, d);
    out[d] = pa + f * (pb - pa);
  }
}

}  // namespace evo::sim

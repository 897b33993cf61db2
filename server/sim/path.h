// A path for the head to follow: the FOLLOW_PATH fitness's target, drawn by a
// person (docs/model.md 5.8). The path is given in standing heights, so one
// drawing fits a figure of any size, and each of its points has a time (given,
// or spread by arc length), so it says when the head should be where.
//
// Pure: no I/O. A CompiledPath is immutable and safe to share between
// threads read-only.
#ifndef EVO_SERVER_SIM_PATH_H_
#define EVO_SERVER_SIM_PATH_H_

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace evo::sim {

inline constexpr int kMinPathPoints = 2;
inline constexpr int kMaxPathPoints = 1000;
// |coordinate| at most this many standing heights.
inline constexpr double kMaxPathCoordinate = 1000.0;
// |time| at most this (any unit: only the times' proportions matter).
inline constexpr double kMaxPathTime = 1e9;
// The scale below which a figure's standing height is not used: a figure
// lying flat at the start still has a path of finite size, metres.
inline constexpr double kMinPathScale = 0.05;

// What a client gives and a store keeps, bit-exact.
struct TargetPath {
  // Point-major, dims coordinates a point, in standing heights (the figure's
  // highest node's height at t = 0). 2D: (x forward, y up). 3D: (x, y) on the
  // ground and z up. Horizontal coordinates are relative to the first point:
  // the path starts where node 0 starts. The vertical one is the height
  // above the ground.
  std::vector<double> points = {};
  // Empty (the head should move along the path at an even speed), or one per
  // point, non-decreasing, the last greater than the first: when the drawing
  // passed each point. Mapped linearly onto the run, first to t = 0, last to
  // the run's end.
  std::vector<double> times = {};

  bool empty() const { return points.empty(); }
  friend bool operator==(const TargetPath&, const TargetPath&) = default;
};

// OK, or INVALID_ARGUMENT naming the field ("points", "points[7]",
// "times[3]") and what is wrong: a point count outside [2, 1000], a
// coordinate count not a multiple of dims, a non-finite or too large value,
// times of the wrong count, decreasing, or all equal. Precondition: dims is 2
// or 3.
absl::Status ValidateTargetPath(const TargetPath& path, int dims);

// A validated path with each point's time as a fraction u in [0, 1] of the
// run: u_i = (t_i - t_0) / (t_last - t_0) with times, else the arc length
// up to point i over the whole length (i / (n - 1) for a path of length 0).
class CompiledPath {
 public:
  // INVALID_ARGUMENT as ValidateTargetPath.
  static absl::StatusOr<std::shared_ptr<const CompiledPath>> Compile(
      const TargetPath& path, int dims);

  int dims() const { return dims_; }
  // The path as given (to send it on, or store it).
  const TargetPath& source() const { return source_; }
  int point_count() const { return static_cast<int>(fraction_.size()); }
  // Coordinate d of point i, standing heights. Preconditions: indices in range.
  double Point(int i, int d) const {
    return points_[static_cast<size_t>(i * dims_ + d)];
  }

  // The path's point at time fraction u in [0, 1], linearly between the two
  // points whose fractions bracket u, into out[0 .. dims): for the segment
  // from a to b, f = (u - u_a) / (u_b - u_a) (0 when u_b == u_a) and
  //   p = a + f (b - a).
  // *segment is where the search starts and is left at the segment used, so
  // a run that asks for non-decreasing u walks the path once; start it at 0.
  void At(double u, int* segment, double* out) const;

 private:
  CompiledPath() = default;
  int dims_ = 2;
  TargetPath source_;
  std::vector<double> points_;
  std::vector<double> fraction_;  // u_i, one per point: 0 first, 1 last
};

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_PATH_H_

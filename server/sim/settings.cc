#include "server/sim/settings.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "server/sim/exact_number.h"

namespace evo::sim {
namespace {

// Checks lo <= value <= hi (or lo < value when lo_open; value < hi when
// hi_open).
absl::Status CheckRange(const char* field, double value, double lo, double hi,
                        bool lo_open, bool hi_open) {
  const bool ok = std::isfinite(value) &&
                  (lo_open ? value > lo : value >= lo) &&
                  (hi_open ? value < hi : value <= hi);
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("settings.", field, " is ", ExactNumber(value),
                   "; it must be a finite number in ", lo_open ? "(" : "[", lo,
                   ", ", hi, hi_open ? ")" : "]"));
}

}  // namespace

int64_t Settings::step_count() const {
  return std::llround(duration_s * steps_per_second);
}

Settings DefaultSettings(int physics_version) {
  Settings s;
  s.physics_version = physics_version;
  if (physics_version == 2) {
    s.muscle_strength = 2.0;
    s.muscle_power = 1.0;
  }
  return s;
}

absl::Status ValidateSettings(const Settings& s) {
  if (s.physics_version < 1 || s.physics_version > kLatestPhysicsVersion) {
    return absl::InvalidArgumentError(absl::StrCat(
        "settings.physics_version is ", s.physics_version,
        "; it must be 1 or 2"));
  }
  if (s.steps_per_second < kMinStepsPerSecond ||
      s.steps_per_second > kMaxStepsPerSecond) {
    return absl::InvalidArgumentError(
        absl::StrCat("settings.steps_per_second is ", s.steps_per_second,
                     "; it must be an integer in [", kMinStepsPerSecond, ", ",
                     kMaxStepsPerSecond, "]"));
  }
  const double rate = s.steps_per_second;
  struct Check {
    const char* field;
    double value, lo, hi;
    bool lo_open, hi_open;
  };
  const Check checks[] = {
      {"duration_s", s.duration_s, 0.0, kMaxDurationSeconds, true, false},
      {"frame_rate", s.frame_rate, 0.0, rate, true, false},
      {"gravity", s.gravity, 0.0, 100.0, false, false},
      {"restitution", s.restitution, 0.0, 1.0, false, false},
      {"restitution_threshold", s.restitution_threshold, 0.0, 100.0, false,
       false},
      {"friction", s.friction, 0.0, 10.0, false, false},
      {"linear_damping", s.linear_damping, 0.0, rate, false, true},
      {"angular_damping", s.angular_damping, 0.0, rate, false, true},
      {"muscle_strength", s.muscle_strength, 0.0, 1000.0, true, false},
      {"muscle_power", s.muscle_power, 0.0, 1000.0, true, false},
      {"upright_fraction", s.upright_fraction, 0.0, 1.0, false, false},
  };
  for (const Check& c : checks) {
    absl::Status status =
        CheckRange(c.field, c.value, c.lo, c.hi, c.lo_open, c.hi_open);
    if (!status.ok()) return status;
  }
  if (s.step_count() < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("settings.duration_s is ", ExactNumber(s.duration_s),
                     "; it must cover at least one step of ", s.dt(), " s"));
  }
  if (s.impulse_iterations < 1 ||
      s.impulse_iterations > kMaxImpulseIterations) {
    return absl::InvalidArgumentError(absl::StrCat(
        "settings.impulse_iterations is ", s.impulse_iterations,
        "; it must be an integer in [1, ", kMaxImpulseIterations, "]"));
  }
  return absl::OkStatus();
}

}  // namespace evo::sim

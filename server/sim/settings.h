// Simulation settings: evaluation length, trace sampling, the physics version
// and its constants (docs/model.md 4 and 7).
//
// A default-constructed Settings is physics version 1 with docs/model.md 4's
// defaults, which must never change: stored fitnesses and trace hashes were
// computed with them. DefaultSettings(2) gives version 2's defaults. Every field
// that changes the motion changes the trace hash.
#ifndef EVO_SERVER_SIM_SETTINGS_H_
#define EVO_SERVER_SIM_SETTINGS_H_

#include <cstdint>

#include "absl/status/status.h"

namespace evo::sim {

// Limits that keep one evaluation bounded in time and memory.
inline constexpr double kMaxDurationSeconds = 120.0;
inline constexpr int kMinStepsPerSecond = 30;
inline constexpr int kMaxStepsPerSecond = 1000;
inline constexpr int kMaxImpulseIterations = 64;
inline constexpr int kLatestPhysicsVersion = 2;

struct Settings {
  // 1: docs/model.md 4 (infinitely strong joints, a per-contact cap and a lift
  // that removes penetration). 2: docs/model.md 7 (finite muscle strength and
  // power; the motor clock yields). Stored with every population, forever.
  int physics_version = 1;
  // Simulated time in seconds, (0, 120]. Rounded to a whole number of steps (>=
  // 1).
  double duration_s = 10.0;
  // Motion-trace frames per second, (0, steps_per_second]. Sampling only: does
  // not change the motion or the trace hash.
  double frame_rate = 30.0;
  // Fixed time step is 1 / steps_per_second; integer in [30, 1000].
  int steps_per_second = 120;
  double gravity = 9.81;               // m/s^2, [0, 100].
  double restitution = 0.2;            // [0, 1].
  double restitution_threshold = 0.5;  // m/s approach speed, [0, 100].
  double friction = 0.9;               // Coulomb coefficient, [0, 10].
  double linear_damping = 0.1;         // 1/s, [0, steps_per_second).
  double angular_damping = 0.5;        // 1/s, [0, steps_per_second).
  int impulse_iterations = 4;          // [1, 64].
  // Version 1: the cap on each contact's normal force, in body weights.
  // Version 2: the cap on the total ground reaction under the contacts that
  // the shape change pushes into the ground, in body weights. (0, 1000].
  double muscle_strength = 3.0;
  // Version 2 only: the most work the muscles do through the ground per
  // second, in body weights times metres per second (M g * 1 m/s watts).
  // (0, 1000]. Version 1 ignores it.
  double muscle_power = 1.0;
  // The UPRIGHT_DISPLACEMENT fitness counts forward motion only while node 0
  // is at least this fraction of the figure's standing height above the
  // ground. [0, 1]. Changes no motion and no trace hash.
  double upright_fraction = 0.5;

  // Fixed time step in seconds.
  double dt() const { return 1.0 / steps_per_second; }
  // Number of steps an evaluation runs: round(duration_s * steps_per_second).
  int64_t step_count() const;
};

// The defaults of a physics version (1 or 2): for 2, muscle_strength 2 body
// weights and muscle_power 1.
Settings DefaultSettings(int physics_version);

// OK, or INVALID_ARGUMENT naming the first offending field and its allowed
// range.
absl::Status ValidateSettings(const Settings& settings);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SETTINGS_H_

// Simulation settings: evaluation length, trace sampling and physics constants.
// The defaults are MODEL.md's and must never change: stored fitnesses and trace
// hashes were computed with them. Every field that changes the motion changes
// the trace hash.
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

struct Settings {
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
  double muscle_strength =
      3.0;  // Contact force cap in body weights, (0, 1000].

  // Fixed time step in seconds.
  double dt() const { return 1.0 / steps_per_second; }
  // Number of steps an evaluation runs: round(duration_s * steps_per_second).
  int64_t step_count() const;
};

// OK, or INVALID_ARGUMENT naming the first offending field and its allowed
// range.
absl::Status ValidateSettings(const Settings& settings);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SETTINGS_H_

// The compiled, immutable form of one figure under one set of settings:
// everything a step needs, laid out flat in fixed-size arrays indexed by limb
// and node (no allocation while stepping). Built once per
// evaluation by Compile().
//
// A Model is a value: copyable, and safe to share between threads read-only.
#ifndef EVO_SERVER_SIM_MODEL_H_
#define EVO_SERVER_SIM_MODEL_H_

#include <array>
#include <cstdint>
#include <memory>

#include "absl/status/statusor.h"
#include "server/sim/body.h"
#include "server/sim/math.h"
#include "server/sim/path.h"
#include "server/sim/settings.h"

namespace evo::sim {

// One rotation axis of one joint, ready to evaluate:
//   theta(t) = rest + amplitude * sin(omega t + phase)   when on,
//   theta(t) = rest                                      when off.
// Every joint of a figure shares omega, so a step computes the motor clock
// (sin omega t, cos omega t) once and each joint expands
//   sin(omega t + phase) = sin(omega t) cos(phase) + cos(omega t) sin(phase)
// with its phase's cosine and sine precomputed; a switched-off joint's
// direction (cos rest, sin rest) is precomputed too.
struct CompiledMotor {
  double rest = 0, amplitude = 0, phase = 0;
  bool on = false;
  double phase_cos = 1, phase_sin = 0;
  double rest_cos = 1, rest_sin = 0;
};

struct Model {
  int dims = 2;
  int limb_count = 0;
  int node_count = 0;

  // Per limb k. Limb k runs from node start_node[k] to node k + 1. Its
  // reference frame is that of limb ref_limb[k] (limb 0 for start nodes 0 and
  // 1, else the limb that created the start node), turned half a turn when
  // reversed[k] (start node 0).
  std::array<int, kMaxLimbs> start_node{};
  std::array<int, kMaxLimbs> ref_limb{};
  std::array<bool, kMaxLimbs> reversed{};
  std::array<double, kMaxLimbs> length{};       // m
  std::array<double, kMaxLimbs> mass{};         // kg
  std::array<double, kMaxLimbs> rod_inertia{};  // m L^2 / 12, kg m^2
  std::array<CompiledMotor, kMaxLimbs> pitch{};
  std::array<CompiledMotor, kMaxLimbs> yaw{};  // 3D only.
  double omega = 0;                            // 2 pi rate, rad/s

  double total_mass = 0;  // M, kg
  double inv_mass = 0;    // 1 / M

  // Derived from the settings.
  Settings settings;
  double dt = 0;            // s
  double inv_dt = 0;        // 1/s
  int64_t step_count = 0;   // steps per evaluation
  double linear_keep = 1;   // 1 - linear_damping dt
  double angular_keep = 1;  // 1 - angular_damping dt
  // Version 1: muscle_strength M g dt, N s per contact per step. Version 2:
  // +infinity (the ground itself is rigid; the muscles are limited below).
  double max_normal_impulse = 0;
  // Version 2 (docs/model.md 7): the motor clock advances in whole ticks of
  // dt / kMotorTicksPerStep; a step's muscles may push the ground with at most
  // max_push_impulse = muscle_strength M g dt (N s) and do at most
  // max_muscle_work = muscle_power M g (1 m/s) dt (J) of work through it.
  double motor_tick = 0;  // s
  double max_push_impulse = 0;
  double max_muscle_work = 0;

  // Not physics: the path node 0 is scored against (Evaluation::path_error),
  // or null. Set by the caller after Compile; shared, immutable.
  std::shared_ptr<const CompiledPath> target_path;
};

// Version 2's motor clock resolution: a step advances it by 0..32 ticks.
inline constexpr int kMotorTicksPerStep = 32;
// Version 2: after a step that yielded, the clock speeds up again by at most
// this many ticks a step (a quarter of full speed), so a figure at its
// muscles' limit does not retry full speed at every step.
inline constexpr int kMotorRecoveryTicks = 8;

// Version 2 (docs/model.md 7.3): the advance a step tries first, from the
// last step's advance d and its headroom h = min(Jmuscle / push,
// sqrt(Wmuscle / effort)) (>= 1 once it stood; +infinity without push):
//   d == 0 ? R : min(32, d + R, floor(d h)),  R = kMotorRecoveryTicks,
// since push grows about as d and effort as d^2.
inline int NextFirstAdvance(int advance, double headroom) {
  if (advance == 0) return kMotorRecoveryTicks;
  const int ceiling =
      advance + kMotorRecoveryTicks < kMotorTicksPerStep
          ? advance + kMotorRecoveryTicks
          : kMotorTicksPerStep;
  const double predicted = static_cast<double>(advance) * headroom;
  return predicted < static_cast<double>(ceiling)
             ? static_cast<int>(predicted)
             : ceiling;
}

// What one step did at the ground, for the energy audit (docs/model.md 7.5).
// E below is the rigid motion's mechanical energy,
//   E = M |v|^2 / 2 + (L - L_int) . w / 2 + M g (height of c),
// w the body's angular velocity (in 2D, (L - L_int)^2 / (2 I)).
struct StepReport {
  int contacts = 0;         // nodes the contact solve treated
  int motor_ticks = 0;      // ticks the motor clock advanced (32: full speed)
  double push_impulse = 0;  // N s: normal impulse under pushing contacts
  double muscle_work = 0;   // J: -sum_i j_i . u_i, the shape's work on them
  double ground_energy = 0;  // J: E after the ground acted - E before it
  double deepest = 0;        // m: deepest node below y = 0 after the step
};

// Compiles a validated phenotype under validated settings. INVALID_ARGUMENT if
// either fails validation.
absl::StatusOr<Model> Compile(const Phenotype& phenotype,
                              const Settings& settings);

// The motor clock at time t (seconds): SinCos(omega t).
inline SinCosResult MotorClock(const Model& model, double t) {
  return SinCos(model.omega * t);
}

// The joint angle of a switched-on motor axis, given the motor clock.
inline double JointAngle(const CompiledMotor& m, SinCosResult clock) {
  return m.rest +
         m.amplitude * (clock.sin * m.phase_cos + clock.cos * m.phase_sin);
}

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_MODEL_H_

// Planar physics of docs/model.md sections 4 (version 1) and 7 (version 2):
// the figure is one rigid body whose shape is a prescribed function of its
// motor clock; gravity, damping and the ground (y = 0, sequential impulses
// with friction and restitution) act on it as a whole. The model's
// settings.physics_version selects the step.
//
// Usage:
//   State2 s = InitialState2(model);       // standing on the ground at t = 0
//   for (int64_t k = 0; k < model.step_count; ++k) Step2(model, &s);
//
// Pure: no I/O, clocks, threads or allocation. A State2 belongs to one thread
// at a time; a Model may be shared.
#ifndef EVO_SERVER_SIM_PHYSICS2D_H_
#define EVO_SERVER_SIM_PHYSICS2D_H_

#include <array>
#include <cstdint>

#include "server/sim/body.h"
#include "server/sim/math.h"
#include "server/sim/model.h"

namespace evo::sim {

// The body-frame shape at one instant, a pure function of time.
struct Shape2 {
  std::array<Vec2, kMaxNodes>
      node;  // b_i - b_c: node offsets from the centre of mass
  std::array<Vec2, kMaxLimbs>
      rod;  // d_k: rod-centre offsets from the centre of mass
  // beta_k: rod angle in the body frame, up to a constant per limb (only its
  // change over a step is used).
  std::array<double, kMaxLimbs> angle;
  Vec2 com;        // b_c in the body frame (node 0 at the origin)
  double inertia;  // about b_c, kg m^2
};

// Fills `shape` with the body-frame shape at time t (seconds).
void ComputeShape2(const Model& model, double t, Shape2* shape);

struct State2 {
  // The physical state; the trace hash covers exactly these, in this order.
  Vec2 c;    // centre of mass, world, m
  Vec2 v;    // its velocity, m/s
  double a;  // body-frame angle, rad (counter-clockwise)
  double L;  // total angular momentum about c, kg m^2/s (counter-clockwise)

  // Version 2's motor clock in ticks of model.motor_tick (version 1's clock
  // is the step's time, and this stays 0). Hashed after the four above.
  int64_t motor_ticks;
  // Version 2: the advance the next step tries first (32 at the start;
  // NextFirstAdvance, docs/model.md 7.3).
  int motor_advance;

  // Derived, kept so that a step need not recompute them.
  int64_t step;  // k: the state is at time t_k = k dt
  // Body-frame shapes at t_k (shapes[k & 1]) and t_{k-1}; a step writes the
  // other one, so nothing is copied.
  std::array<Shape2, 2> shapes;
  std::array<Vec2, kMaxNodes>
      offset;  // world node offsets R(a) (b_i - b_c) at t_k
};

// The start of docs/model.md 4: t = 0, a = initial_angle, c.x = 0, c.y such that the
// lowest node touches y = 0, v = 0, L = 0. Precondition: model.dims == 2.
State2 InitialState2(const Model& model, double initial_angle = 0.0);

// Advances `state` by one fixed step, t_k -> t_{k+1}. Precondition: model.dims
// == 2. A non-finite result is left in the state for the caller to detect
// (IsFinite). Fills `report` when it is not null (slower: it computes
// energies).
void Step2(const Model& model, State2* state, StepReport* report = nullptr);

// The body-frame shape at the state's time t_k.
inline const Shape2& CurrentShape(const State2& s) {
  return s.shapes[s.step & 1];
}

// Up to this many states advance together in StepLanes2.
inline constexpr int kMaxLanes = 8;

// Advances `count` (1..kMaxLanes) independent states by one step each, exactly
// as Step2 would, bit for bit (precondition: the models share one physics
// version); faster per state, because the lanes' long serial
// chains (the sequential impulses) overlap in the CPU. models[l] drives
// states[l]; lanes may share a model but not a state.
void StepLanes2(const Model* const* models, State2* const* states, int count);

// The instruction sets StepLanes2 can run its lanes in. Every path gives the
// same bits (the golden hashes hold on each); only the speed differs.
enum class LanePath {
  kBaseline,  // two lanes to a register: SSE2 (or simd2.h's portable form)
  kAvx2,      // four to a register, where the CPU (and this build) has AVX2
};
// Whether this build and CPU can run `path` (kBaseline always).
bool LanePathAvailable(LanePath path);
// Makes StepLanes2 take `path` from now on, in every thread (for tests and
// benchmarks; the default is the widest available). False, and nothing
// changes, when the path is not available. Thread-safe.
bool SetLanePath(LanePath path);
LanePath CurrentLanePath();
const char* LanePathName(LanePath path);  // "avx2", "sse2" or "portable"

// World position of node i.
inline Vec2 NodePosition(const State2& s, int i) {
  return s.c + s.offset[static_cast<size_t>(i)];
}

bool IsFinite(const State2& s);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_PHYSICS2D_H_

// Spatial physics of docs/model.md sections 4 and 7 (with their 3D parts): as
// physics2d.h, with a quaternion orientation, full inertia tensors (rods get a
// small radius so a straight figure's tensor is not singular), a midpoint
// rotation update and 2D friction in the ground plane z = 0.
//
// Pure: no I/O, clocks, threads or allocation. A State3 belongs to one thread
// at a time; a Model may be shared.
#ifndef EVO_SERVER_SIM_PHYSICS3D_H_
#define EVO_SERVER_SIM_PHYSICS3D_H_

#include <array>
#include <cstdint>

#include "server/sim/body.h"
#include "server/sim/math.h"
#include "server/sim/model.h"

namespace evo::sim {

// Radius given to every rod for its moment about its own axis: m rho^2 / 2.
inline constexpr double kRodRadius = 0.02;  // m

// The body-frame shape at one instant, a pure function of time.
struct Shape3 {
  std::array<Vec3, kMaxNodes> node;  // b_i - b_c
  std::array<Vec3, kMaxLimbs> rod;   // d_k: rod-centre offsets from b_c
  std::array<Vec3, kMaxLimbs> axis;  // e_k: unit rod directions
  Vec3 com;                          // b_c (node 0 at the origin)
  Mat3 inertia;                      // I_body about b_c, kg m^2
  Mat3 inv_inertia;                  // I_body^-1
};

// Fills `shape` with the body-frame shape at time t (seconds).
void ComputeShape3(const Model& model, double t, Shape3* shape);

struct State3 {
  // The physical state; the trace hash covers exactly these, in this order.
  Vec3 c;  // centre of mass, world (z up), m
  Vec3 v;  // m/s
  Quat q;  // body-to-world rotation, unit, Hamilton (w, x, y, z)
  Vec3 L;  // total angular momentum about c, world axes, kg m^2/s

  // Version 2's motor clock in ticks of model.motor_tick (0 in version 1).
  int64_t motor_ticks;
  int motor_advance;  // version 2: as State2::motor_advance

  // Derived, kept so that a step need not recompute them.
  int64_t step;                  // the state is at t_k = k dt
  std::array<Shape3, 2> shapes;  // shapes[k & 1] at t_k, the other at t_{k-1}
  std::array<Vec3, kMaxNodes>
      offset;  // world node offsets R(q) (b_i - b_c) at t_k
};

// t = 0, q = initial_orientation, c = (0, 0, h) with the lowest node at z = 0,
// v = 0, L = 0. Precondition: model.dims == 3, initial_orientation a unit
// quaternion.
State3 InitialState3(const Model& model, Quat initial_orientation = Quat{});

// Advances by one fixed step (docs/model.md 4 or 7, by the model's physics
// version). Precondition: model.dims == 3. Fills `report` when not null.
void Step3(const Model& model, State3* state, StepReport* report = nullptr);

// Up to this many states advance together in StepLanes3.
inline constexpr int kMaxLanes3 = 8;

// Advances `count` (1..kMaxLanes3) independent states by one step each,
// exactly as Step3 would, bit for bit (precondition: the models share one
// physics version, and model.dims == 3); faster per state, because the
// lanes' serial chains (the midpoint rotation, the sequential impulses)
// overlap in the CPU. models[l] drives states[l]; lanes may share a model but
// not a state.
void StepLanes3(const Model* const* models, State3* const* states, int count);

inline const Shape3& CurrentShape(const State3& s) {
  return s.shapes[s.step & 1];
}
inline Vec3 NodePosition(const State3& s, int i) {
  return s.c + s.offset[static_cast<size_t>(i)];
}
bool IsFinite(const State3& s);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_PHYSICS3D_H_

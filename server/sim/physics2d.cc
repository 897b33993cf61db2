#include "server/sim/physics2d.h"

#include <algorithm>
#include <cmath>

namespace evo::sim {

// Forward kinematics in the body frame (MODEL.md 3, 4.1):
//   dir_0 = (1, 0), b_0 = 0, b_1 = L_0 dir_0
//   theta_k = rest_k + A_k sin(omega t + phi_k)   (model.h: one motor clock a step)
//   dir_k = Rot(theta_k) ref_k,  ref_k = dir_{ref_limb(k)}, negated when reversed
//   b_{k+1} = b_{p_k} + L_k dir_k
// then the centre of mass and inertia of the rods:
//   b_c = sum m_k mid_k / M,  I = sum (m_k L_k^2 / 12 + m_k |mid_k - b_c|^2).
void ComputeShape2(const Model& model, double t, Shape2* shape) {
  const int n = model.limb_count;
  std::array<Vec2, kMaxLimbs> dir;
  std::array<Vec2, kMaxNodes> node;
  std::array<Vec2, kMaxLimbs> mid;
  dir[0] = {1.0, 0.0};
  node[0] = {0.0, 0.0};
  node[1] = {model.length[0], 0.0};
  shape->angle[0] = 0.0;
  const SinCosResult clock = MotorClock(model, t);
  for (int k = 1; k < n; ++k) {
    const CompiledMotor& motor = model.pitch[static_cast<size_t>(k)];
    double theta, c, s;
    if (motor.on) {
      theta = JointAngle(motor, clock);
      const SinCosResult cs = SinCos(theta);
      c = cs.cos;
      s = cs.sin;
    } else {
      theta = motor.rest;
      c = motor.rest_cos;
      s = motor.rest_sin;
    }
    const int ref = model.ref_limb[static_cast<size_t>(k)];
    Vec2 ref_dir = dir[static_cast<size_t>(ref)];
    if (model.reversed[static_cast<size_t>(k)]) ref_dir = {-ref_dir.x, -ref_dir.y};
    dir[static_cast<size_t>(k)] = Rotate(ref_dir, c, s);
    shape->angle[static_cast<size_t>(k)] = shape->angle[static_cast<size_t>(ref)] + theta;
    node[static_cast<size_t>(k + 1)] =
        node[static_cast<size_t>(model.start_node[static_cast<size_t>(k)])] +
        model.length[static_cast<size_t>(k)] * dir[static_cast<size_t>(k)];
  }
  Vec2 weighted{0.0, 0.0};
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    mid[i] = 0.5 * (node[static_cast<size_t>(model.start_node[i])] + node[i + 1]);
    weighted = weighted + model.mass[i] * mid[i];
  }
  const Vec2 com = model.inv_mass * weighted;
  double inertia = 0.0;
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const Vec2 d = mid[i] - com;
    shape->rod[i] = d;
    inertia += model.rod_inertia[i] + model.mass[i] * Dot(d, d);
  }
  for (int i = 0; i <= n; ++i) {
    shape->node[static_cast<size_t>(i)] = node[static_cast<size_t>(i)] - com;
  }
  shape->com = com;
  shape->inertia = inertia;
}

State2 InitialState2(const Model& model, double initial_angle) {
  State2 s{};
  s.step = 0;
  s.a = initial_angle;
  ComputeShape2(model, 0.0, &s.shapes[0]);
  const SinCosResult rot = SinCos(initial_angle);
  double lowest = 0.0;
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    s.offset[j] = Rotate(s.shapes[0].node[j], rot.cos, rot.sin);
    lowest = i == 0 ? s.offset[j].y : std::min(lowest, s.offset[j].y);
  }
  s.c = {0.0, -lowest};
  return s;
}

namespace {

// One node touching the ground, with what the impulse loop needs of it.
struct Contact2 {
  Vec2 r;               // world offset from c
  Vec2 u;               // node velocity from the shape change alone
  double normal_mass;   // 1 / (1/M + (r x n)^2 / I), n = (0, 1)
  double tangent_mass;  // 1 / (1/M + (r x t)^2 / I), t = (1, 0)
  double w_per_normal;   // r.x / I: spin per unit normal impulse
  double w_per_tangent;  // r.y / I: spin per unit (negative) tangent impulse
  double target_vn;     // normal velocity the normal impulse aims for
  double jn, jt;         // accumulated impulses this step, from 0
};

// Everything one lane's step carries from contact detection to the impulse solve.
struct StepWork2 {
  std::array<Contact2, kMaxNodes> contacts;
  int count;           // contacts in use, in node order
  double deepest;      // deepest penetration before any impulse, m
  double w;            // body angular velocity (L - L_int) / I, rad/s
};

// Step 5, one contact of one iteration (sequential impulses):
//   v_p = v + w x r + u
//   normal:   jn' = clamp(jn + m_n (target - v_p.y), 0, F_max dt),  apply (0, jn' - jn)
//   friction: jt' = clamp(jt - m_t v_p.x, -mu jn', mu jn'),        apply (jt' - jt, 0)
// where applying j gives v += j / M, L += r x j and w += (r x j) / I, the same as
// recomputing w = (L - L_int) / I but off the serial chain from impulse to impulse.
inline void ApplyContactImpulses(const Model& model, Contact2* c, double* w,
                                 State2* s) {
  const double vpy = (s->v.y + c->u.y) + *w * c->r.x;
  const double jn = std::clamp(c->jn + c->normal_mass * (c->target_vn - vpy), 0.0,
                               model.max_normal_impulse);
  const double dn = jn - c->jn;
  c->jn = jn;
  s->v.y += dn * model.inv_mass;
  s->L += c->r.x * dn;
  *w += c->w_per_normal * dn;

  const double vpx = (s->v.x + c->u.x) - *w * c->r.y;
  const double limit = model.settings.friction * jn;
  const double jt = std::clamp(c->jt - c->tangent_mass * vpx, -limit, limit);
  const double dt = jt - c->jt;
  c->jt = jt;
  s->v.x += dt * model.inv_mass;
  s->L -= c->r.y * dt;
  *w -= c->w_per_tangent * dt;
}

// Steps 1-4 and the contact detection of step 5, for one lane.
void BeginStep(const Model& model, State2* s, StepWork2* work) {
  const int64_t next_step = s->step + 1;
  const double t = static_cast<double>(next_step) * model.dt;  // t_{k+1} = (k+1) dt
  const Shape2& prev = s->shapes[static_cast<size_t>(s->step & 1)];
  Shape2& next = s->shapes[static_cast<size_t>(next_step & 1)];
  // 1. Shape at t_{k+1}.
  ComputeShape2(model, t, &next);

  // 2. Internal angular momentum of the shape change (a scalar, frame-independent):
  //   L_int = sum m_k d_k x d_k' + (m_k L_k^2 / 12) beta_k'
  // with d_k' = (d_k(t_{k+1}) - d_k(t_k)) / dt, so d x d' = d_old x d_new / dt.
  double l_int = 0.0;
  for (int k = 0; k < model.limb_count; ++k) {
    const size_t i = static_cast<size_t>(k);
    l_int += model.mass[i] * Cross(prev.rod[i], next.rod[i]) +
             model.rod_inertia[i] * (next.angle[i] - prev.angle[i]);
  }
  l_int *= model.inv_dt;

  // 3. Gravity and damping: v.y -= g dt; v *= 1 - c_v dt; L *= 1 - c_w dt;
  //    w = (L - L_int) / I.
  s->v.y -= model.settings.gravity * model.dt;
  s->v = model.linear_keep * s->v;
  s->L *= model.angular_keep;
  const double inv_inertia = 1.0 / next.inertia;
  const double w = (s->L - l_int) * inv_inertia;

  // 4. Integrate: c += v dt; a += w dt.
  s->c = s->c + model.dt * s->v;
  s->a += w * model.dt;

  // 5. Ground contact with the new orientation.
  //   r_i = R(a) (b_i - b_c)(t_{k+1}),  u_i = R(a) [(b_i - b_c)(t_{k+1}) - (.)(t_k)] / dt
  const SinCosResult rot = SinCos(s->a);
  work->w = w;
  int count = 0;
  double deepest = 0.0;
  const double bounce = model.settings.restitution;
  const double threshold = model.settings.restitution_threshold;
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    const Vec2 r = Rotate(next.node[j], rot.cos, rot.sin);
    s->offset[j] = r;
    const double height = s->c.y + r.y;
    if (!(height < 0.0)) continue;
    Contact2& c = work->contacts[static_cast<size_t>(count++)];
    c.r = r;
    c.u = model.inv_dt * Rotate(next.node[j] - prev.node[j], rot.cos, rot.sin);
    c.normal_mass = 1.0 / (model.inv_mass + r.x * r.x * inv_inertia);
    c.tangent_mass = 1.0 / (model.inv_mass + r.y * r.y * inv_inertia);
    c.w_per_normal = r.x * inv_inertia;
    c.w_per_tangent = r.y * inv_inertia;
    // Approach speed before any impulse: v_n0 = (v + w x r + u).y.
    const double vn0 = s->v.y + w * r.x + c.u.y;
    c.target_vn = -vn0 > threshold ? -bounce * vn0 : 0.0;
    c.jn = 0.0;
    c.jt = 0.0;
    deepest = std::max(deepest, -height);
  }
  work->count = count;
  work->deepest = deepest;
}

// The impulse solve for W lanes at once. Each lane sees exactly the sequence of
// operations a lone Step2 performs; interleaving independent lanes only lets the CPU
// overlap their (long, serial) dependency chains.
template <int W>
void SolveLanes(const Model* const* models, State2* const* states, StepWork2* work) {
  int iterations = 0, most = 0;
  for (int l = 0; l < W; ++l) {
    iterations = std::max(iterations, models[l]->settings.impulse_iterations);
    most = std::max(most, work[l].count);
  }
  for (int iter = 0; iter < iterations; ++iter) {
    for (int ci = 0; ci < most; ++ci) {
      for (int l = 0; l < W; ++l) {
        if (ci < work[l].count && iter < models[l]->settings.impulse_iterations) {
          ApplyContactImpulses(*models[l], &work[l].contacts[static_cast<size_t>(ci)],
                               &work[l].w, states[l]);
        }
      }
    }
  }
}

// The lift of step 5 (positions only, by the deepest penetration measured before the
// impulses) and the clock.
inline void FinishStep(const StepWork2& work, State2* s) {
  if (work.count > 0) s->c.y += work.deepest;
  s->step += 1;
}

template <int W>
void StepLanes(const Model* const* models, State2* const* states) {
  StepWork2 work[W];
  for (int l = 0; l < W; ++l) BeginStep(*models[l], states[l], &work[l]);
  SolveLanes<W>(models, states, work);
  for (int l = 0; l < W; ++l) FinishStep(work[l], states[l]);
}

}  // namespace

void Step2(const Model& model, State2* s) {
  const Model* models[1] = {&model};
  State2* states[1] = {s};
  StepLanes<1>(models, states);
}

void StepLanes2(const Model* const* models, State2* const* states, int count) {
  switch (count) {
    case 1:
      return StepLanes<1>(models, states);
    case 2:
      return StepLanes<2>(models, states);
    case 3:
      return StepLanes<3>(models, states);
    default:
      return StepLanes<4>(models, states);
  }
}

bool IsFinite(const State2& s) {
  return std::isfinite(s.c.x) && std::isfinite(s.c.y) && std::isfinite(s.v.x) &&
         std::isfinite(s.v.y) && std::isfinite(s.a) && std::isfinite(s.L);
}

}  // namespace evo::sim

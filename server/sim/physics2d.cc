#include "server/sim/physics2d.h"

#include <emmintrin.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "server/sim/sincos_lanes.h"

namespace evo::sim {

namespace {

// Forward-kinematics scratch of one lane.
struct Kinematics2 {
  std::array<Vec2, kMaxLimbs> dir;
  std::array<Vec2, kMaxNodes> node;
};

// Vec2 arithmetic on (x, y) in one SSE2 register: each element is exactly
// its scalar operation. Rotate's c x - s y is computed as c x + (-s) y (in
// IEEE-754 a - b is a + (-b), and (-s) y is -(s y)), and s x + c y as
// c y + s x.
inline __m128d LoadVec2(const Vec2& v) { return _mm_loadu_pd(&v.x); }
inline void StoreVec2(__m128d v, Vec2* out) { _mm_storeu_pd(&out->x, v); }
// Rotate(v, c, s), given sin_pair = (-s, s).
inline __m128d RotateVec2(__m128d v, double c, __m128d sin_pair) {
  return _mm_add_pd(_mm_mul_pd(_mm_set1_pd(c), v),
                    _mm_mul_pd(sin_pair, _mm_shuffle_pd(v, v, 1)));
}

inline void StartKinematics(const Model& model, Kinematics2* kin,
                            Shape2* shape) {
  kin->dir[0] = {1.0, 0.0};
  kin->node[0] = {0.0, 0.0};
  kin->node[1] = {model.length[0], 0.0};
  shape->angle[0] = 0.0;
}

// The joint angle of limb k >= 1 at the step's motor clock (model.h: one motor
// clock a step): theta_k = rest_k + A_k sin(omega t + phi_k), or rest_k when
// the joint is off (whose SinCos is then exactly the precomputed rest_cos and
// rest_sin, model.cc).
inline double LimbAngle(const Model& model, int k, double clock_sin,
                        double clock_cos) {
  const CompiledMotor& motor = model.pitch[static_cast<size_t>(k)];
  return motor.on ? JointAngle(motor, {clock_sin, clock_cos}) : motor.rest;
}

// Forward kinematics of limb k >= 1 in the body frame (MODEL.md 3, 4.1), given
// theta_k and its cosine and sine:
//   dir_k = Rot(theta_k) ref_k,  ref_k = dir_{ref_limb(k)}, negated when
//   reversed;  b_{k+1} = b_{p_k} + L_k dir_k
inline void PlaceLimb(const Model& model, int k, double theta, double c,
                      double s, Kinematics2* kin, Shape2* shape) {
  const size_t i = static_cast<size_t>(k);
  const size_t ref = static_cast<size_t>(model.ref_limb[i]);
  __m128d ref_dir = LoadVec2(kin->dir[ref]);
  if (model.reversed[i]) ref_dir = _mm_xor_pd(ref_dir, _mm_set1_pd(-0.0));
  const __m128d dir = RotateVec2(ref_dir, c, _mm_set_pd(s, -s));
  StoreVec2(dir, &kin->dir[i]);
  shape->angle[i] = shape->angle[ref] + theta;
  StoreVec2(
      _mm_add_pd(LoadVec2(kin->node[static_cast<size_t>(model.start_node[i])]),
                 _mm_mul_pd(_mm_set1_pd(model.length[i]), dir)),
      &kin->node[i + 1]);
}

// The centre of mass and inertia of the rods, and the offsets from it:
//   mid_k = (b_{p_k} + b_{k+1}) / 2,  b_c = sum m_k mid_k / M,
//   I = sum (m_k L_k^2 / 12 + m_k |mid_k - b_c|^2).
// Given the shape one step earlier (`prev`, or null), also returns Integrate's
// sum for L_int, sum m_k d_k(t_k) x d_k(t_{k+1}) + (m_k L_k^2 / 12)
// (beta_k(t_{k+1}) - beta_k(t_k)), in limb order as Integrate would add it,
// while d_k is still in a register; else 0.
inline double FinishShape(const Model& model, const Kinematics2& kin,
                          const Shape2* prev, Shape2* shape) {
  const int n = model.limb_count;
  std::array<Vec2, kMaxLimbs> mid;
  __m128d weighted = _mm_setzero_pd();
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const __m128d m = _mm_mul_pd(
        _mm_set1_pd(0.5),
        _mm_add_pd(LoadVec2(kin.node[static_cast<size_t>(model.start_node[i])]),
                   LoadVec2(kin.node[i + 1])));
    StoreVec2(m, &mid[i]);
    weighted = _mm_add_pd(weighted, _mm_mul_pd(_mm_set1_pd(model.mass[i]), m));
  }
  const __m128d com = _mm_mul_pd(_mm_set1_pd(model.inv_mass), weighted);
  double inertia = 0.0, l_int = 0.0;
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const __m128d d = _mm_sub_pd(LoadVec2(mid[i]), com);
    StoreVec2(d, &shape->rod[i]);
    if (prev != nullptr) {
      const Vec2 rod{_mm_cvtsd_f64(d), _mm_cvtsd_f64(_mm_unpackhi_pd(d, d))};
      l_int += model.mass[i] * Cross(prev->rod[i], rod) +
               model.rod_inertia[i] * (shape->angle[i] - prev->angle[i]);
    }
    const __m128d dd = _mm_mul_pd(d, d);  // Dot(d, d) = d.x d.x + d.y d.y
    const double dot =
        _mm_cvtsd_f64(dd) + _mm_cvtsd_f64(_mm_unpackhi_pd(dd, dd));
    inertia += model.rod_inertia[i] + model.mass[i] * dot;
  }
  for (int i = 0; i <= n; ++i) {
    const size_t j = static_cast<size_t>(i);
    StoreVec2(_mm_sub_pd(LoadVec2(kin.node[j]), com), &shape->node[j]);
  }
  StoreVec2(com, &shape->com);
  shape->inertia = inertia;
  return l_int;
}

// s[l], c[l] = SinCos(theta[l]) for the lanes that have limb k, two lanes at a
// time; a pair (or lone lane) whose joints are both off takes the precomputed
// rest_sin and rest_cos, which are exactly SinCos(rest) (model.cc).
template <int W>
void JointSinCos(const Model* const* models, int k, const double* theta,
                 double* s, double* c) {
  const size_t i = static_cast<size_t>(k);
  for (int l = 0; l < W; l += 2) {
    const bool two = l + 1 < W;
    bool on = false;
    for (int m = l; m < (two ? l + 2 : l + 1); ++m)
      on = on || (k < models[m]->limb_count && models[m]->pitch[i].on);
    if (on && two) {
      SinCosLanes<2>(theta + l, s + l, c + l);
    } else if (on) {
      SinCosLanes<1>(theta + l, s + l, c + l);
    } else {
      for (int m = l; m < (two ? l + 2 : l + 1); ++m) {
        s[m] = models[m]->pitch[i].rest_sin;
        c[m] = models[m]->pitch[i].rest_cos;
      }
    }
  }
}

template <int W>
void ComputeShapeLanes(const Model* const* models, const double* t,
                       const Shape2* const* prev, Shape2* const* shapes,
                       double* l_int) {
  Kinematics2 kin[W];
  double clock_arg[W], clock_sin[W], clock_cos[W];
  int most = 0;
  for (int l = 0; l < W; ++l) {
    StartKinematics(*models[l], &kin[l], shapes[l]);
    clock_arg[l] = models[l]->omega * t[l];  // MotorClock
    most = std::max(most, models[l]->limb_count);
  }
  SinCosLanes<W>(clock_arg, clock_sin, clock_cos);
  for (int k = 1; k < most; ++k) {
    // A lane with fewer limbs computes a sine it does not use.
    double theta[W], s[W], c[W];
    for (int l = 0; l < W; ++l) {
      theta[l] = k < models[l]->limb_count
                     ? LimbAngle(*models[l], k, clock_sin[l], clock_cos[l])
                     : 0.0;
    }
    JointSinCos<W>(models, k, theta, s, c);
    for (int l = 0; l < W; ++l) {
      if (k < models[l]->limb_count)
        PlaceLimb(*models[l], k, theta[l], c[l], s[l], &kin[l], shapes[l]);
    }
  }
  for (int l = 0; l < W; ++l) {
    l_int[l] = FinishShape(*models[l], kin[l],
                           prev == nullptr ? nullptr : prev[l], shapes[l]);
  }
}

}  // namespace

void ComputeShape2(const Model& model, double t, Shape2* shape) {
  const Model* models[1] = {&model};
  Shape2* shapes[1] = {shape};
  double unused;
  ComputeShapeLanes<1>(models, &t, nullptr, shapes, &unused);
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

// The contacts of two lanes, structure-of-arrays: field[slot][lane of the
// pair], so that one SSE2 instruction serves both lanes. A slot at or beyond a
// lane's contact count is padding (active[slot][lane] clear).
struct ContactPair2 {
  struct alignas(16) Slot {
    double rx[2], ry[2];      // r: world offset from c
    double ux[2], uy[2];      // u: node velocity from the shape change alone
    double normal_mass[2];    // 1 / (1/M + (r x n)^2 / I), n = (0, 1)
    double tangent_mass[2];   // 1 / (1/M + (r x t)^2 / I), t = (1, 0)
    double w_per_normal[2];   // r.x / I: spin per unit normal impulse
    double w_per_tangent[2];  // r.y / I: spin per unit (negative) tangent
    double target_vn[2];      // normal velocity the normal impulse aims for
    // All ones where the slot holds a contact; all zeros for padding.
    uint64_t active[2];
    // -0.0 for padding, +0.0 (all zeros) where active: what an impulse change
    // becomes in a padding slot.
    double padding_delta[2];
  };
  std::array<Slot, kMaxNodes> slot;
};

// Padding whose impulse changes, forced to -0, leave a lane's velocities
// exactly as they are: x + (-0) == x, and 1 * (-0) == -0, -1 * (-0) == +0 and
// x - (+0) == x for every x (including -0). The other fields only keep the
// discarded arithmetic finite.
inline void PadContact(ContactPair2::Slot* c, int lane) {
  c->rx[lane] = 1.0;
  c->ry[lane] = -1.0;
  c->ux[lane] = 0.0;
  c->uy[lane] = 0.0;
  c->normal_mass[lane] = 0.0;
  c->tangent_mass[lane] = 0.0;
  c->w_per_normal[lane] = 1.0;
  c->w_per_tangent[lane] = -1.0;
  c->target_vn[lane] = 0.0;
  c->active[lane] = 0;
  c->padding_delta[lane] = -0.0;
}

// Everything one lane's step carries from contact detection to the impulse
// solve.
struct StepWork2 {
  ContactPair2::Slot* contacts;  // its pair's slots
  int lane;                      // 0 or 1 within the pair
  int count;                     // contacts in use, in node order
  double deepest;                // deepest penetration before any impulse, m
  double w;                      // body angular velocity (L - L_int) / I, rad/s
  double inv_inertia;            // 1 / I at t_{k+1}
};

// Step 5, one contact of one iteration (sequential impulses), for both lanes
// of a pair:
//   v_p = v + w x r + u
//   normal:   jn' = clamp(jn + m_n (target - v_p.y), 0, F_max dt),
//             apply (0, jn' - jn)
//   friction: jt' = clamp(jt - m_t v_p.x, -mu jn', mu jn'), apply (jt' - jt, 0)
// where applying j gives v += j / M, L += r x j and w += (r x j) / I, the same
// as recomputing w = (L - L_int) / I but off the serial chain from impulse to
// impulse. Per lane, exactly a lone figure's operations: clamp(v, lo, hi) is
// max(lo, min(hi, v)) in SSE2's sense (minpd returns its second operand
// unless the first is smaller, maxpd unless the first is larger), which
// equals std::clamp's v < lo ? lo : hi < v ? hi : v whenever lo <= hi, for
// NaN, infinities and signed zeros alike.
struct SolvePair2 {
  __m128d vx, vy, L, w;
  __m128d inv_mass, max_normal_impulse, friction;
};

inline void ApplyContactImpulses(const ContactPair2::Slot& c, __m128d* jn_acc,
                                 __m128d* jt_acc, SolvePair2* s) {
  const __m128d rx = _mm_load_pd(c.rx), ry = _mm_load_pd(c.ry);
  const __m128d active = _mm_load_pd(reinterpret_cast<const double*>(c.active));
  const __m128d padding = _mm_load_pd(c.padding_delta);
  const __m128d vpy =
      _mm_add_pd(_mm_add_pd(s->vy, _mm_load_pd(c.uy)), _mm_mul_pd(s->w, rx));
  const __m128d jn_raw = _mm_add_pd(
      *jn_acc, _mm_mul_pd(_mm_load_pd(c.normal_mass),
                          _mm_sub_pd(_mm_load_pd(c.target_vn), vpy)));
  const __m128d jn =
      _mm_max_pd(_mm_setzero_pd(), _mm_min_pd(s->max_normal_impulse, jn_raw));
  const __m128d dn =
      _mm_or_pd(_mm_and_pd(active, _mm_sub_pd(jn, *jn_acc)), padding);
  *jn_acc = jn;
  s->vy = _mm_add_pd(s->vy, _mm_mul_pd(dn, s->inv_mass));
  s->L = _mm_add_pd(s->L, _mm_mul_pd(rx, dn));
  s->w = _mm_add_pd(s->w, _mm_mul_pd(_mm_load_pd(c.w_per_normal), dn));

  const __m128d vpx =
      _mm_sub_pd(_mm_add_pd(s->vx, _mm_load_pd(c.ux)), _mm_mul_pd(s->w, ry));
  const __m128d limit = _mm_mul_pd(s->friction, jn);
  const __m128d neg_limit = _mm_xor_pd(limit, _mm_set1_pd(-0.0));
  const __m128d jt_raw =
      _mm_sub_pd(*jt_acc, _mm_mul_pd(_mm_load_pd(c.tangent_mass), vpx));
  const __m128d jt = _mm_max_pd(neg_limit, _mm_min_pd(limit, jt_raw));
  const __m128d dt =
      _mm_or_pd(_mm_and_pd(active, _mm_sub_pd(jt, *jt_acc)), padding);
  *jt_acc = jt;
  s->vx = _mm_add_pd(s->vx, _mm_mul_pd(dt, s->inv_mass));
  s->L = _mm_sub_pd(s->L, _mm_mul_pd(ry, dt));
  s->w = _mm_sub_pd(s->w, _mm_mul_pd(_mm_load_pd(c.w_per_tangent), dt));
}

// The shape a step computes: at t_{k+1}, into the state's spare shape buffer.
inline Shape2* NextShape(State2* s) {
  return &s->shapes[static_cast<size_t>((s->step + 1) & 1)];
}
inline double NextTime(const Model& model, const State2& s) {
  return static_cast<double>(s.step + 1) * model.dt;  // t_{k+1} = (k+1) dt
}

// Steps 2-4 for one lane, once step 1 has put the shape at t_{k+1} into
// NextShape(s) and summed `l_int_sum` (FinishShape). Leaves w and 1 / I for
// step 5 in work.
inline void Integrate(const Model& model, double l_int_sum, State2* s,
                      StepWork2* work) {
  const Shape2& next = *NextShape(s);

  // 2. Internal angular momentum of the shape change (a scalar,
  // frame-independent):
  //   L_int = sum m_k d_k x d_k' + (m_k L_k^2 / 12) beta_k'
  // with d_k' = (d_k(t_{k+1}) - d_k(t_k)) / dt, so d x d' = d_old x d_new / dt.
  const double l_int = l_int_sum * model.inv_dt;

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
  work->w = w;
  work->inv_inertia = inv_inertia;
}

// The contact detection of step 5 for one lane, with rot = (sin a, cos a) of
// the new orientation:
//   r_i = R(a) (b_i - b_c)(t_{k+1}),  u_i = R(a) [(b_i - b_c)(t_{k+1}) -
//   (.)(t_k)] / dt
// A node is in contact when c.y + r_i.y < 0.
inline void DetectContacts(const Model& model, SinCosResult rot, State2* s,
                           StepWork2* work) {
  const Shape2& prev = s->shapes[static_cast<size_t>(s->step & 1)];
  const Shape2& next = *NextShape(s);
  const double inv_inertia = work->inv_inertia;
  const double w = work->w;
  const int lane = work->lane;
  int count = 0;
  double deepest = 0.0;
  const double bounce = model.settings.restitution;
  const double threshold = model.settings.restitution_threshold;
  const __m128d sin_pair = _mm_set_pd(rot.sin, -rot.sin);
  const auto rotate = [&](__m128d v) {
    return RotateVec2(v, rot.cos, sin_pair);
  };
  const __m128d inv_mass = _mm_set1_pd(model.inv_mass);
  const __m128d inv_inertia2 = _mm_set1_pd(inv_inertia);
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    const __m128d r2 = rotate(_mm_loadu_pd(&next.node[j].x));
    _mm_storeu_pd(&s->offset[j].x, r2);
    const Vec2 r = s->offset[j];
    const double height = s->c.y + r.y;
    if (!(height < 0.0)) continue;
    ContactPair2::Slot& c = work->contacts[count++];
    c.rx[lane] = r.x;
    c.ry[lane] = r.y;
    // u = inv_dt * Rotate(next - prev), then 1 / (1/M + r.x^2 / I) and
    // 1 / (1/M + r.y^2 / I) side by side, and r / I.
    const __m128d u2 =
        _mm_mul_pd(_mm_set1_pd(model.inv_dt),
                   rotate(_mm_sub_pd(_mm_loadu_pd(&next.node[j].x),
                                     _mm_loadu_pd(&prev.node[j].x))));
    const __m128d masses = _mm_div_pd(
        _mm_set1_pd(1.0),
        _mm_add_pd(inv_mass, _mm_mul_pd(_mm_mul_pd(r2, r2), inv_inertia2)));
    const __m128d w_per = _mm_mul_pd(r2, inv_inertia2);
    double u[2], mass[2], per[2];
    _mm_storeu_pd(u, u2);
    _mm_storeu_pd(mass, masses);
    _mm_storeu_pd(per, w_per);
    c.ux[lane] = u[0];
    c.uy[lane] = u[1];
    c.normal_mass[lane] = mass[0];
    c.tangent_mass[lane] = mass[1];
    c.w_per_normal[lane] = per[0];
    c.w_per_tangent[lane] = per[1];
    // Approach speed before any impulse: v_n0 = (v + w x r + u).y.
    const double vn0 = s->v.y + w * r.x + u[1];
    c.target_vn[lane] = -vn0 > threshold ? -bounce * vn0 : 0.0;
    c.active[lane] = ~uint64_t{0};
    c.padding_delta[lane] = 0.0;
    deepest = std::max(deepest, -height);
  }
  work->count = count;
  work->deepest = deepest;
}

// The impulse solve of a lone figure (Step2, traces): the same operations as
// ApplyContactImpulses, in scalars, with nothing to pad.
inline void SolveLone(const Model& model, State2* state,
                      const StepWork2& work) {
  double vx = state->v.x, vy = state->v.y, L = state->L, w = work.w;
  const double inv_mass = model.inv_mass;
  const double max_normal_impulse = model.max_normal_impulse;
  const double friction = model.settings.friction;
  // The accumulated impulses start at +0; read only once written.
  double jn_acc[kMaxNodes], jt_acc[kMaxNodes];
  for (int iter = 0; iter < model.settings.impulse_iterations; ++iter) {
    for (int ci = 0; ci < work.count; ++ci) {
      if (iter == 0) jn_acc[ci] = jt_acc[ci] = 0.0;
      const ContactPair2::Slot& c = work.contacts[ci];
      const double vpy = (vy + c.uy[0]) + w * c.rx[0];
      const double jn =
          std::clamp(jn_acc[ci] + c.normal_mass[0] * (c.target_vn[0] - vpy),
                     0.0, max_normal_impulse);
      const double dn = jn - jn_acc[ci];
      jn_acc[ci] = jn;
      vy += dn * inv_mass;
      L += c.rx[0] * dn;
      w += c.w_per_normal[0] * dn;

      const double vpx = (vx + c.ux[0]) - w * c.ry[0];
      const double limit = friction * jn;
      const double jt =
          std::clamp(jt_acc[ci] - c.tangent_mass[0] * vpx, -limit, limit);
      const double dt = jt - jt_acc[ci];
      jt_acc[ci] = jt;
      vx += dt * inv_mass;
      L -= c.ry[0] * dt;
      w -= c.w_per_tangent[0] * dt;
    }
  }
  state->v = {vx, vy};
  state->L = L;
}

// The solve's start for W lanes in pairs: pads each pair up to pair_most[p]
// contacts (a lane beyond W, mirroring the last, is all padding) and loads
// each pair's velocities and constants.
template <int W>
void StartPairs(const Model* const* models, State2* const* states,
                StepWork2* work, const int* pair_most, SolvePair2* pair) {
  constexpr int kPairs = (W + 1) / 2;
  double lane_value[7][2 * kPairs];
  for (int l = 0; l < 2 * kPairs; ++l) {
    const int m = std::min(l, W - 1);
    const Model& model = *models[m];
    const State2& st = *states[m];
    for (int ci = l < W ? work[l].count : 0; ci < pair_most[l / 2]; ++ci)
      PadContact(&work[m].contacts[ci], l % 2);
    const double v[7] = {st.v.x,
                         st.v.y,
                         st.L,
                         work[m].w,
                         model.inv_mass,
                         model.max_normal_impulse,
                         model.settings.friction};
    for (int f = 0; f < 7; ++f) lane_value[f][l] = v[f];
  }
  for (int p = 0; p < kPairs; ++p) {
    __m128d* fields[7] = {&pair[p].vx,       &pair[p].vy,
                          &pair[p].L,        &pair[p].w,
                          &pair[p].inv_mass, &pair[p].max_normal_impulse,
                          &pair[p].friction};
    for (int f = 0; f < 7; ++f)
      *fields[f] = _mm_loadu_pd(&lane_value[f][2 * p]);
  }
}

// The impulse solve for W lanes, two per SSE2 register, the pairs interleaved
// so that the CPU overlaps their serial chains. Padding fills each pair up to
// the more contacts of its two lanes (a lane beyond W is all padding). A
// lane's result is its state after its own iteration count; iterations that
// other lanes go on with leave it untouched.
template <int W>
void SolveLanes(const Model* const* models, State2* const* states,
                StepWork2* work) {
  if constexpr (W == 1) return SolveLone(*models[0], states[0], work[0]);
  constexpr int kPairs = (W + 1) / 2;
  int most = 0, total = 0, pair_most[kPairs];
  for (int p = 0; p < kPairs; ++p) {
    const int second = 2 * p + 1 < W ? work[2 * p + 1].count : 0;
    pair_most[p] = std::max(work[2 * p].count, second);
    most = std::max(most, pair_most[p]);
  }
  for (int l = 0; l < W; ++l)
    total = std::max(total, models[l]->settings.impulse_iterations);
  SolvePair2 pair[kPairs];
  StartPairs<W>(models, states, work, pair_most, pair);
  // Accumulated impulses, from +0 (set in the first iteration: a loop of its
  // own would become a memset call).
  __m128d jn[kPairs][kMaxNodes], jt[kPairs][kMaxNodes];
  bool uniform = true;  // every lane iterates `total` times
  for (int l = 0; l < W; ++l)
    uniform = uniform && models[l]->settings.impulse_iterations == total;
  for (int iter = 0; iter < total; ++iter) {
    for (int ci = 0; ci < most; ++ci) {
      for (int p = 0; p < kPairs; ++p) {
        if (ci < pair_most[p]) {
          if (iter == 0) jn[p][ci] = jt[p][ci] = _mm_setzero_pd();
          ApplyContactImpulses(work[2 * p].contacts[ci], &jn[p][ci], &jt[p][ci],
                               &pair[p]);
        }
      }
    }
    if (uniform && iter + 1 < total) continue;
    for (int l = 0; l < W; ++l) {
      if (iter + 1 != models[l]->settings.impulse_iterations) continue;
      double vx[2], vy[2], L[2];
      _mm_storeu_pd(vx, pair[l / 2].vx);
      _mm_storeu_pd(vy, pair[l / 2].vy);
      _mm_storeu_pd(L, pair[l / 2].L);
      states[l]->v = {vx[l % 2], vy[l % 2]};
      states[l]->L = L[l % 2];
    }
  }
}

// The lift of step 5 (positions only, by the deepest penetration measured
// before the impulses) and the clock.
inline void FinishStep(const StepWork2& work, State2* s) {
  if (work.count > 0) s->c.y += work.deepest;
  s->step += 1;
}

template <int W>
void StepLanes(const Model* const* models, State2* const* states) {
  // 1. Shapes at t_{k+1}.
  double t[W], l_int[W];
  const Shape2* prev[W];
  Shape2* next[W];
  for (int l = 0; l < W; ++l) {
    t[l] = NextTime(*models[l], *states[l]);
    prev[l] = &CurrentShape(*states[l]);
    next[l] = NextShape(states[l]);
  }
  ComputeShapeLanes<W>(models, t, prev, next, l_int);
  // 2-4, then 5: each phase across all lanes before the next, so the lanes'
  // chains (w -> a -> sin a -> node heights) overlap.
  ContactPair2 pairs[(W + 1) / 2];
  StepWork2 work[W];
  for (int l = 0; l < W; ++l) {
    work[l].contacts = pairs[l / 2].slot.data();
    work[l].lane = l % 2;
    Integrate(*models[l], l_int[l], states[l], &work[l]);
  }
  double angle[W], rot_sin[W], rot_cos[W];
  for (int l = 0; l < W; ++l) angle[l] = states[l]->a;
  SinCosLanes<W>(angle, rot_sin, rot_cos);
  for (int l = 0; l < W; ++l)
    DetectContacts(*models[l], {rot_sin[l], rot_cos[l]}, states[l], &work[l]);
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
    case 4:
      return StepLanes<4>(models, states);
    case 5:
      return StepLanes<5>(models, states);
    case 6:
      return StepLanes<6>(models, states);
    case 7:
      return StepLanes<7>(models, states);
    default:
      return StepLanes<8>(models, states);
  }
}

bool IsFinite(const State2& s) {
  return std::isfinite(s.c.x) && std::isfinite(s.c.y) && std::isfinite(s.v.x) &&
         std::isfinite(s.v.y) && std::isfinite(s.a) && std::isfinite(s.L);
}

}  // namespace evo::sim

#include "server/sim/physics3d.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "server/sim/simd2.h"
#include "server/sim/simd_pack.h"

namespace evo::sim {

// Independent sines and arctangents of one figure a pack at a time: each
// result has SinCos's and Atan2's bits (sincos_lanes.inc).
namespace packs3 {
using P = Pack2;
#include "server/sim/sincos_lanes.inc"
}  // namespace packs3

namespace {

// Room for one value per limb (or two), rounded up to whole packs.
inline constexpr int kLimbSlots = kMaxLimbs + packs3::P::kWidth;
inline constexpr int kAxisSlots = 2 * kMaxLimbs + packs3::P::kWidth;

// The shape a step computes: at t_{k+1} (the other of the state's two).
inline const Shape3& NextShape(const State3& s) {
  return s.shapes[static_cast<size_t>((s.step + 1) & 1)];
}

// Rz(yaw) Rp(pitch) with
//   Rz(a) = [[cos a, -sin a, 0], [sin a, cos a, 0], [0, 0, 1]]
//   Rp(a) = [[cos a, 0, -sin a], [0, 1, 0], [sin a, 0, cos a]]
Mat3 YawPitch(SinCosResult yaw, SinCosResult pitch) {
  Mat3 r;
  r.m[0][0] = yaw.cos * pitch.cos;
  r.m[0][1] = -yaw.sin;
  r.m[0][2] = -yaw.cos * pitch.sin;
  r.m[1][0] = yaw.sin * pitch.cos;
  r.m[1][1] = yaw.cos;
  r.m[1][2] = -yaw.sin * pitch.sin;
  r.m[2][0] = pitch.sin;
  r.m[2][1] = 0.0;
  r.m[2][2] = pitch.cos;
  return r;
}

// The angle of one motor axis at the motor clock. A switched-off axis rests,
// and SinCos(rest) is exactly its precomputed rest_sin and rest_cos
// (model.cc), so both kinds share one pack of sines.
double MotorAngle(const CompiledMotor& m, SinCosResult clock) {
  return m.on ? JointAngle(m, clock) : m.rest;
}

// The rotation vectors taking each unit vector a[k] to b[k], k < count:
//   angle * unit(a x b), angle = atan2(|a x b|, a . b); zero when parallel.
// The square roots, arctangents and divisions go a pack at a time.
void RotationsBetween(const Vec3* a, const Vec3* b, int count, Vec3* out) {
  using packs3::P;
  alignas(16) double length_squared[kLimbSlots], cosine[kLimbSlots];
  alignas(16) double sine[kLimbSlots], factor[kLimbSlots];
  for (int k = 0; k < count; ++k) {
    out[k] = Cross(a[k], b[k]);
    length_squared[k] = Dot(out[k], out[k]);
    cosine[k] = Dot(a[k], b[k]);
  }
  for (int k = count; k % P::kWidth != 0; ++k) {
    length_squared[k] = 0.0;  // padding: computed, never read
    cosine[k] = 1.0;
  }
  for (int k = 0; k < count; k += P::kWidth) {
    const P::V sin_angle = P::Sqrt(P::LoadU(length_squared + k));  // |a x b|
    P::StoreU(sine + k, sin_angle);
    P::StoreU(
        factor + k,
        P::Div(packs3::Atan2Pack(sin_angle, P::LoadU(cosine + k)), sin_angle));
  }
  for (int k = 0; k < count; ++k) {
    out[k] = sine[k] == 0.0 ? Vec3{0.0, 0.0, 0.0} : factor[k] * out[k];
  }
}

// Adds s * (x x^T), element by element m_rc += (s x_r) x_c, to a matrix held
// as rows of (column 0, column 1) pairs and a column 2 (ComputeShape3).
inline void AddOuterRows(double s, Vec3 x, simd::F64x2* row01, double* col2) {
  const double v[3] = {x.x, x.y, x.z};
  const simd::F64x2 xy = simd::Set(x.y, x.x);
  for (int r = 0; r < 3; ++r) {
    const double t = s * v[r];
    row01[r] = simd::Add(row01[r], simd::Mul(simd::Set1(t), xy));
    col2[r] += t * x.z;
  }
}

}  // namespace

// Forward kinematics (docs/model.md 3.3):
//   R_0 = I;  R_k = R_ref Rz(yaw_k) Rp(pitch_k), R_ref = R_{ref_limb(k)}, times
//   diag(-1, 1, -1) when reversed (start node 0);  e_k = R_k (1, 0, 0);
//   b_{k+1} = b_{p_k} + L_k e_k.
// Inertia about b_c, rods of radius rho:
//   I = sum (m L^2/12)(1 - e e^T) + (m rho^2 / 2) e e^T + m (|d|^2 1 - d d^T).
void ComputeShape3(const Model& model, double t, Shape3* shape) {
  const int n = model.limb_count;
  std::array<Mat3, kMaxLimbs> frame;
  std::array<Vec3, kMaxNodes> node;
  std::array<Vec3, kMaxLimbs> mid;
  frame[0] = Mat3::Identity();
  shape->axis[0] = {1.0, 0.0, 0.0};
  node[0] = {0.0, 0.0, 0.0};
  node[1] = {model.length[0], 0.0, 0.0};
  const SinCosResult clock = MotorClock(model, t);
  // Limb k's yaw at 2 (k - 1), its pitch after it.
  alignas(16) double angle[kAxisSlots], sine[kAxisSlots], cosine[kAxisSlots];
  const int axes = 2 * (n - 1);
  for (int k = 1; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    angle[2 * k - 2] = MotorAngle(model.yaw[i], clock);
    angle[2 * k - 1] = MotorAngle(model.pitch[i], clock);
  }
  for (int j = axes; j % packs3::P::kWidth != 0; ++j) angle[j] = 0.0;
  packs3::SinCosMany(angle, axes, sine, cosine);
  for (int k = 1; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    Mat3 ref = frame[static_cast<size_t>(model.ref_limb[i])];
    if (model.reversed[i]) {
      for (int row = 0; row < 3; ++row) {
        ref.m[row][0] = -ref.m[row][0];
        ref.m[row][2] = -ref.m[row][2];
      }
    }
    frame[i] = ref * YawPitch({sine[2 * k - 2], cosine[2 * k - 2]},
                              {sine[2 * k - 1], cosine[2 * k - 1]});
    const Vec3 e{frame[i].m[0][0], frame[i].m[1][0], frame[i].m[2][0]};
    shape->axis[i] = e;
    node[i + 1] =
        node[static_cast<size_t>(model.start_node[i])] + model.length[i] * e;
  }
  Vec3 weighted{0.0, 0.0, 0.0};
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    mid[i] =
        0.5 * (node[static_cast<size_t>(model.start_node[i])] + node[i + 1]);
    weighted = weighted + model.mass[i] * mid[i];
  }
  const Vec3 com = model.inv_mass * weighted;
  // The inertia's rows, columns 0 and 1 of each in one SSE2 register and
  // column 2 beside it; each element gets exactly the scalar sums
  //   m_rc += diag (r = c);  m_rc += (s e_r) e_c;  m_rc += (-m d_r) d_c,
  // limb by limb. A diagonal term also adds +0 to its pair's other element,
  // which changes nothing: a sum that starts at +0 is never -0.
  simd::F64x2 row01[3] = {simd::Zero(), simd::Zero(), simd::Zero()};
  double col2[3] = {0.0, 0.0, 0.0};
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const Vec3 d = mid[i] - com;
    const Vec3 e = shape->axis[i];
    const double spin = 0.5 * model.mass[i] * kRodRadius * kRodRadius;
    // Field by field: a struct copy here was two 8-byte stores read back as
    // one 16-byte load, which stalls store forwarding.
    shape->rod[i].x = d.x;
    shape->rod[i].y = d.y;
    shape->rod[i].z = d.z;
    const double diag = model.rod_inertia[i] + model.mass[i] * Dot(d, d);
    row01[0] = simd::Add(row01[0], simd::Set(0.0, diag));
    row01[1] = simd::Add(row01[1], simd::Set(diag, 0.0));
    col2[2] += diag;
    AddOuterRows(spin - model.rod_inertia[i], e, row01, col2);
    AddOuterRows(-model.mass[i], d, row01, col2);
  }
  Mat3 inertia;
  for (int r = 0; r < 3; ++r) {
    double pair[2];
    simd::StoreU(pair, row01[r]);
    inertia.m[r][0] = pair[0];
    inertia.m[r][1] = pair[1];
    inertia.m[r][2] = col2[r];
  }
  for (int i = 0; i <= n; ++i) {
    shape->node[static_cast<size_t>(i)] = node[static_cast<size_t>(i)] - com;
  }
  shape->com = com;
  shape->inertia = inertia;
  shape->inv_inertia = InverseSymmetric(inertia);
}

State3 InitialState3(const Model& model, Quat initial_orientation) {
  State3 s{};
  s.step = 0;
  s.motor_advance = kMotorTicksPerStep;
  s.q = initial_orientation;
  ComputeShape3(model, 0.0, &s.shapes[0]);
  const Mat3 rot = ToMatrix(s.q);
  double lowest = 0.0;
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    s.offset[j] = rot * s.shapes[0].node[j];
    lowest = i == 0 ? s.offset[j].z : std::min(lowest, s.offset[j].z);
  }
  s.c = {0.0, 0.0, -lowest};
  return s;
}

namespace {

struct Contact3 {
  Vec3 r;              // world offset from c
  Vec3 u;              // node velocity from the shape change alone
  double normal_mass;  // 1 / (1/M + (r x n) . I^-1 (r x n))
  double kinv[2][2];  // inverse of the tangential block of the effective-mass K
  double target_vn;   // normal velocity the normal impulse aims for
  double jn;          // accumulated normal impulse
  double jx, jy;      // accumulated friction impulse (x, y)
};

// w = I_world^-1 (L - L_int).
inline Vec3 AngularVelocity(const Mat3& inv_inertia_world, Vec3 L, Vec3 l_int) {
  return inv_inertia_world * (L - l_int);
}

// The effective-mass matrix of an impulse at r is K = (1/M) 1 - [r]x I^-1 [r]x,
// whose entries along unit axes a, b are K_ab = (1/M) a.b + (r x a) . I^-1 (r x
// b).
Contact3 MakeContact(const Model& model, const Mat3& inv_inertia_world, Vec3 r,
                     Vec3 u) {
  Contact3 c;
  c.r = r;
  c.u = u;
  c.jn = c.jx = c.jy = 0.0;
  const Vec3 rx{0.0, r.z, -r.y};  // r x (1, 0, 0)
  const Vec3 ry{-r.z, 0.0, r.x};  // r x (0, 1, 0)
  const Vec3 rz{r.y, -r.x, 0.0};  // r x (0, 0, 1)
  const Vec3 a_rx = inv_inertia_world * rx;
  const Vec3 a_ry = inv_inertia_world * ry;
  const Vec3 a_rz = inv_inertia_world * rz;
  c.normal_mass = 1.0 / (model.inv_mass + Dot(rz, a_rz));
  const double kxx = model.inv_mass + Dot(rx, a_rx);
  const double kxy = Dot(rx, a_ry);
  const double kyy = model.inv_mass + Dot(ry, a_ry);
  const double inv_det = 1.0 / (kxx * kyy - kxy * kxy);
  c.kinv[0][0] = kyy * inv_det;
  c.kinv[0][1] = -kxy * inv_det;
  c.kinv[1][0] = -kxy * inv_det;
  c.kinv[1][1] = kxx * inv_det;
  return c;
}

// Step 5's sequential impulses at one contact, as in 2D (physics2d.cc), with
// friction a 2-vector:
//   jn' = clamp(jn + m_n (target - v_p,n), 0, jn_max);
//   j_t' = j_t - K_tt^-1 v_p,t, scaled back onto the disc |j_t'| <= mu jn';
// each change applied to v and L, and w = I_world^-1 (L - L_int) renewed.
inline void SolveOneContact(const Model& model, const Mat3& inv_inertia_world,
                            Vec3 l_int, Contact3& c, State3* s, Vec3* w) {
  const double mu = model.settings.friction;
  const double jn_max = model.max_normal_impulse;
  Vec3 vp = s->v + Cross(*w, c.r) + c.u;
  const double jn =
      std::clamp(c.jn + c.normal_mass * (c.target_vn - vp.z), 0.0, jn_max);
  const double dn = jn - c.jn;
  c.jn = jn;
  s->v.z += dn * model.inv_mass;
  s->L = s->L + Vec3{c.r.y * dn, -c.r.x * dn, 0.0};  // r x (0, 0, dn)
  *w = AngularVelocity(inv_inertia_world, s->L, l_int);

  vp = s->v + Cross(*w, c.r) + c.u;
  double jx = c.jx - (c.kinv[0][0] * vp.x + c.kinv[0][1] * vp.y);
  double jy = c.jy - (c.kinv[1][0] * vp.x + c.kinv[1][1] * vp.y);
  const double limit = mu * jn;
  const double magnitude = Sqrt(jx * jx + jy * jy);
  if (magnitude > limit) {
    const double scale = magnitude > 0.0 ? limit / magnitude : 0.0;
    jx *= scale;
    jy *= scale;
  }
  const Vec3 dj{jx - c.jx, jy - c.jy, 0.0};
  c.jx = jx;
  c.jy = jy;
  s->v = s->v + model.inv_mass * dj;
  s->L = s->L + Cross(c.r, dj);
  *w = AngularVelocity(inv_inertia_world, s->L, l_int);
}

// One lane's step in progress: what each phase of a step hands on to the
// next. Lanes step in lockstep (StepLanes3): every phase runs for all of them
// before the next, so that the CPU overlaps their serial chains, while each
// lane's arithmetic stays its own, in Step3's order.
struct Lane3 {
  const Model* model;
  State3* s;
  Vec3 l_int_body;  // step 2's L_int, body axes
  std::array<Contact3, kMaxNodes> contacts;
  int count = 0;  // contacts in use
  Mat3 inv_inertia_world;
  Vec3 l_int;      // R L_int,body
  double deepest;  // the deepest contact's depth
  // Version 2: the attempt's kinetic energy before and after the impulses
  // (with reports), and -I_world^-1 L_int at the contacts' pose.
  double kinetic_before = 0, kinetic_after = 0;
  Vec3 w_int{0.0, 0.0, 0.0};
};

// SolveOneContact over every contact of each active lane,
// impulse_iterations rounds each, the lanes interleaved contact by contact.
void SolveContactsLanes(Lane3* lanes, const int* active, int n) {
  Vec3 w[kMaxLanes3];
  int rounds = 0, most = 0;
  for (int j = 0; j < n; ++j) {
    const Lane3& lane = lanes[active[j]];
    w[j] = AngularVelocity(lane.inv_inertia_world, lane.s->L, lane.l_int);
    rounds = std::max(rounds, lane.model->settings.impulse_iterations);
    most = std::max(most, lane.count);
  }
  for (int iter = 0; iter < rounds; ++iter) {
    for (int ci = 0; ci < most; ++ci) {
      for (int j = 0; j < n; ++j) {
        Lane3& lane = lanes[active[j]];
        if (ci >= lane.count ||
            iter >= lane.model->settings.impulse_iterations) {
          continue;
        }
        SolveOneContact(*lane.model, lane.inv_inertia_world, lane.l_int,
                        lane.contacts[static_cast<size_t>(ci)], lane.s, &w[j]);
      }
    }
  }
}

// w = R I_body^-1 (R^T L - L_int,body), the same as I_world^-1 (L - R
// L_int,body).
Vec3 BodyAngularVelocity(const Mat3& rot, const Mat3& inv_inertia_body, Vec3 L,
                         Vec3 l_int_body) {
  return rot * (inv_inertia_body * (TransposeTimes(rot, L) - l_int_body));
}

// Steps 1-2: the shape at motor time t into the state's spare buffer, and the
// internal angular momentum of the change, in body axes:
//   L_int,body = sum m_k d_k x d_k' + (m_k L_k^2/12) rot(e_k(t_k) ->
//   e_k(t_{k+1})) / dt
Vec3 AdvanceShape(const Model& model, double t, State3* s) {
  const Shape3& prev = s->shapes[static_cast<size_t>(s->step & 1)];
  Shape3& next = s->shapes[static_cast<size_t>((s->step + 1) & 1)];
  ComputeShape3(model, t, &next);
  std::array<Vec3, kMaxLimbs> turn;
  RotationsBetween(prev.axis.data(), next.axis.data(), model.limb_count,
                   turn.data());
  Vec3 l_int_body{0.0, 0.0, 0.0};
  for (int k = 0; k < model.limb_count; ++k) {
    const size_t i = static_cast<size_t>(k);
    l_int_body = l_int_body + model.mass[i] * Cross(prev.rod[i], next.rod[i]) +
                 model.rod_inertia[i] * turn[i];
  }
  return model.inv_dt * l_int_body;
}

// The midpoint rotation of step 4 for each active lane j, from q_k[j] with the
// state's L:
//   q_h = normalise(Q(w dt/2) q_k), w = R(q_k) I^-1 (R(q_k)^T L - L_int,body);
//   w_h = I_world(q_h)^-1 (L - R(q_h) L_int,body);
//   q_{k+1} = normalise(Q(w_h dt) q_k).
void MidpointRotationLanes(Lane3* lanes, const int* active, int n,
                           const Quat* q_k) {
  Quat q_half[kMaxLanes3];
  for (int j = 0; j < n; ++j) {
    const Lane3& lane = lanes[active[j]];
    const Vec3 w =
        BodyAngularVelocity(ToMatrix(q_k[j]), NextShape(*lane.s).inv_inertia,
                            lane.s->L, lane.l_int_body);
    q_half[j] =
        Normalize(FromRotationVector((0.5 * lane.model->dt) * w) * q_k[j]);
  }
  for (int j = 0; j < n; ++j) {
    Lane3& lane = lanes[active[j]];
    const Vec3 w_half =
        BodyAngularVelocity(ToMatrix(q_half[j]), NextShape(*lane.s).inv_inertia,
                            lane.s->L, lane.l_int_body);
    lane.s->q = Normalize(FromRotationVector(lane.model->dt * w_half) * q_k[j]);
  }
}

// StepReport's kinetic energy at the state's pose: M |v|^2 / 2 +
// (L - L_int) . w / 2 with w = I_world^-1 (L - L_int), L_int = R L_int,body.
double RigidKinetic(const Model& model, const Shape3& next, const State3& s,
                    Vec3 l_int_body) {
  const Mat3 rot = ToMatrix(s.q);
  const Vec3 spin = s.L - rot * l_int_body;
  const Vec3 w = rot * (next.inv_inertia * TransposeTimes(rot, spin));
  return 0.5 * model.total_mass * Dot(s.v, s.v) + 0.5 * Dot(spin, w);
}

// The muscles' work on the contacts and their push (docs/model.md 7.3), as
// in 2D: m_i = u_i + w_int x r_i with w_int = -I_world^-1 L_int,
//   work = -sum_i j_i . m_i,  push = sum_{i: m_i.z < 0} jn_i.
void MuscleEffort3(const Contact3* contacts, int count, Vec3 w_int,
                   double* push, double* effort) {
  double p = 0.0, e = 0.0;
  for (int ci = 0; ci < count; ++ci) {
    const Contact3& c = contacts[ci];
    const Vec3 m = c.u + Cross(w_int, c.r);
    if (m.z < 0.0) p += c.jn;
    e -= c.jn * m.z + c.jx * m.x + c.jy * m.y;
  }
  *push = p;
  *effort = e;
}

// The audit's work of the limbs on the contacts, -sum_i j_i . u_i (see
// physics2d.cc's LimbWork).
double LimbWork3(const Contact3* contacts, int count) {
  double e = 0.0;
  for (int ci = 0; ci < count; ++ci) {
    const Contact3& c = contacts[ci];
    e -= c.jn * c.u.z + c.jx * c.u.x + c.jy * c.u.y;
  }
  return e;
}

double Deepest3(const Model& model, const State3& s) {
  double deepest = 0.0;
  for (int i = 0; i < model.node_count; ++i) {
    deepest = std::max(deepest, -(s.c.z + s.offset[static_cast<size_t>(i)].z));
  }
  return deepest;
}

// Step 5's contacts at the state's (predicted) pose. Version 1 aims each at
// -e v_n0 or 0 (then lifts); version 2 at the surface, as in 2D
// (physics2d.cc): target = max(v_n0 + (min(0, h_k) - h') / dt, -e v_n0 if
// fast), h_k from `start_height`.
int DetectContacts3(const Model& model, const Shape3& prev, const Shape3& next,
                    Vec3 l_int_body, State3* s,
                    Contact3* contacts, Mat3* inv_inertia_world_out,
                    Vec3* l_int_out, double* deepest_out) {
  const Mat3 rot = ToMatrix(s->q);
  const Mat3 inv_inertia_world = rot * next.inv_inertia * Transpose(rot);
  const Vec3 l_int = rot * l_int_body;
  const Vec3 w_new = AngularVelocity(inv_inertia_world, s->L, l_int);
  int count = 0;
  double deepest = 0.0;
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    const Vec3 r = rot * next.node[j];
    s->offset[j] = r;
    const double height = s->c.z + r.z;
    if (!(height < 0.0)) continue;
    const Vec3 u = model.inv_dt * (rot * (next.node[j] - prev.node[j]));
    Contact3& c = contacts[static_cast<size_t>(count++)];
    c = MakeContact(model, inv_inertia_world, r, u);
    const double vn0 = (s->v + Cross(w_new, r) + u).z;
    const bool fast = -vn0 > model.settings.restitution_threshold;
    if (model.settings.physics_version == 1) {
      c.target_vn = fast ? -model.settings.restitution * vn0 : 0.0;
    } else {
      const double goal = 0.0;
      double target = vn0 + (goal - height) * model.inv_dt;
      if (fast) target = std::max(target, -model.settings.restitution * vn0);
      c.target_vn = std::min(target, std::max(0.0, -vn0));
    }
    deepest = std::max(deepest, -height);
  }
  *inv_inertia_world_out = inv_inertia_world;
  *l_int_out = l_int;
  *deepest_out = deepest;
  return count;
}

// A lane's pose at the start of a step, which version 2 returns to between
// attempts.
struct Pose3 {
  Vec3 c, v;
  Quat q;
  Vec3 L;
};

// Steps 1-4 for each active lane j, from its state's pose: the shape at motor
// time t[j] and L_int,body (steps 1-2), gravity and damping (3), c += v dt and
// the midpoint rotation (4).
void PredictLanes(Lane3* lanes, const int* active, int n, const double* t) {
  Quat q_k[kMaxLanes3];
  for (int j = 0; j < n; ++j) {
    Lane3& lane = lanes[active[j]];
    const Model& model = *lane.model;
    State3* s = lane.s;
    lane.l_int_body = AdvanceShape(model, t[j], s);
    s->v.z -= model.settings.gravity * model.dt;
    s->v = model.linear_keep * s->v;
    s->L = model.angular_keep * s->L;
    s->c = s->c + model.dt * s->v;
    q_k[j] = s->q;
  }
  MidpointRotationLanes(lanes, active, n, q_k);
}

// Step 5's contacts of each active lane at its predicted pose
// (DetectContacts3); returns the lanes that touch the ground in `touching`,
// and their number.
int DetectLanes(Lane3* lanes, const int* active, int n, int* touching) {
  int m = 0;
  for (int j = 0; j < n; ++j) {
    Lane3& lane = lanes[active[j]];
    lane.count =
        DetectContacts3(*lane.model, CurrentShape(*lane.s), NextShape(*lane.s),
                        lane.l_int_body, lane.s, lane.contacts.data(),
                        &lane.inv_inertia_world, &lane.l_int, &lane.deepest);
    if (lane.count > 0) touching[m++] = active[j];
  }
  return m;
}

// Version 1 (docs/model.md 4) for every lane: steps 1-4, then the contacts
// at R = R(q_{k+1}) with I_world^-1 = R I_body^-1 R^T, L_int = R L_int,body,
// r_i = R (b_i - b_c), u_i = R [delta (b_i - b_c)] / dt; the impulses; and
// the lift (positions only).
void StepV1Lanes(Lane3* lanes, int n, StepReport* const* reports) {
  // Zero-filled: GCC cannot see that only the first n are read.
  int all[kMaxLanes3] = {};
  double t[kMaxLanes3] = {}, before[kMaxLanes3] = {};
  for (int j = 0; j < n; ++j) {
    all[j] = j;
    t[j] = static_cast<double>(lanes[j].s->step + 1) * lanes[j].model->dt;
  }
  PredictLanes(lanes, all, n, t);
  for (int j = 0; j < n; ++j) {
    const Lane3& lane = lanes[j];
    before[j] = reports[j] != nullptr
                    ? RigidKinetic(*lane.model, NextShape(*lane.s), *lane.s,
                                   lane.l_int_body)
                    : 0.0;
  }
  int touching[kMaxLanes3] = {};
  const int m = DetectLanes(lanes, all, n, touching);
  SolveContactsLanes(lanes, touching, m);
  for (int j = 0; j < n; ++j) {
    Lane3& lane = lanes[j];
    const Model& model = *lane.model;
    State3* s = lane.s;
    StepReport* report = reports[j];
    double after = before[j];
    if (lane.count > 0) {
      if (report != nullptr) {
        after = RigidKinetic(model, NextShape(*s), *s, lane.l_int_body);
      }
      s->c.z += lane.deepest;  // Lift: positions only.
    }
    s->step += 1;
    if (report == nullptr) continue;
    report->contacts = lane.count;
    report->motor_ticks = kMotorTicksPerStep;
    const Vec3 w_int = lane.count > 0
                           ? -1.0 * (lane.inv_inertia_world * lane.l_int)
                           : Vec3{0.0, 0.0, 0.0};
    double effort;
    MuscleEffort3(lane.contacts.data(), lane.count, w_int,
                  &report->push_impulse, &effort);
    report->muscle_work = LimbWork3(lane.contacts.data(), lane.count);
    // The impulses' change of K, and the lift's M g d.
    const double lift = lane.count > 0 ? lane.deepest : 0.0;
    report->ground_energy =
        after - before[j] + model.total_mass * model.settings.gravity * lift;
    report->deepest = Deepest3(model, *s);
  }
}

// As in 2D (physics2d.cc, KeepTheGroundPassive): scales the solve's change of
// a touching lane by the largest lambda in [0, 1] with dK(lambda) <= lambda
// max(0, W),
//   A = M v.dv + dL . I_world^-1 (L - L_int),
//   B = M |dv|^2 / 2 + dL . I_world^-1 dL / 2.
void KeepTheGroundPassive3(const Pose3& pre, Lane3* lane) {
  const Model& model = *lane->model;
  State3* s = lane->s;
  const Vec3 dv = s->v - pre.v, dL = s->L - pre.L;
  const double a = model.total_mass * Dot(pre.v, dv) +
                   Dot(dL, lane->inv_inertia_world * (pre.L - lane->l_int));
  const double b = 0.5 * model.total_mass * Dot(dv, dv) +
                   0.5 * Dot(dL, lane->inv_inertia_world * dL);
  const double limb =
      std::max(0.0, LimbWork3(lane->contacts.data(), lane->count));
  if (a + b > limb && b > 0.0) {
    const double lambda = std::clamp((limb - a) / b, 0.0, 1.0);
    s->v = pre.v + lambda * dv;
    s->L = pre.L + lambda * dL;
    for (int ci = 0; ci < lane->count; ++ci) {
      Contact3& c = lane->contacts[static_cast<size_t>(ci)];
      c.jn *= lambda;
      c.jx *= lambda;
      c.jy *= lambda;
    }
  }
}

// One version 2 attempt (docs/model.md 7) of each active lane j, lane
// active[j] at advance[j] ticks from start[j]: steps 1-4 at motor time tau',
// the contacts of the predicted pose, the impulses kept passive, then the pose
// again from t_k with the velocities the ground left (c += v' dt; the midpoint
// rotation with L').
void AttemptV2Lanes(Lane3* lanes, const int* active, int n, const Pose3* start,
                    const int* advance, StepReport* const* reports) {
  double t[kMaxLanes3];
  for (int j = 0; j < n; ++j) {
    const Lane3& lane = lanes[active[j]];
    t[j] = static_cast<double>(lane.s->motor_ticks + advance[active[j]]) *
           lane.model->motor_tick;
  }
  PredictLanes(lanes, active, n, t);
  for (int j = 0; j < n; ++j) {
    Lane3& lane = lanes[active[j]];
    if (reports[active[j]] == nullptr) continue;
    lane.kinetic_before = lane.kinetic_after =
        RigidKinetic(*lane.model, NextShape(*lane.s), *lane.s, lane.l_int_body);
  }
  int touching[kMaxLanes3] = {};
  const int m = DetectLanes(lanes, active, n, touching);
  Pose3 pre[kMaxLanes3];
  for (int j = 0; j < m; ++j) {  // a lane without contacts keeps its pose
    Lane3& lane = lanes[touching[j]];
    lane.w_int = -1.0 * (lane.inv_inertia_world * lane.l_int);
    pre[j].v = lane.s->v;
    pre[j].L = lane.s->L;
  }
  SolveContactsLanes(lanes, touching, m);
  Quat q_k[kMaxLanes3];
  for (int j = 0; j < m; ++j) {
    Lane3& lane = lanes[touching[j]];
    KeepTheGroundPassive3(pre[j], &lane);
    if (reports[touching[j]] != nullptr) {
      lane.kinetic_after = RigidKinetic(*lane.model, NextShape(*lane.s),
                                        *lane.s, lane.l_int_body);
    }
    lane.s->c = start[touching[j]].c + lane.model->dt * lane.s->v;
    q_k[j] = start[touching[j]].q;
  }
  MidpointRotationLanes(lanes, touching, m, q_k);
  for (int j = 0; j < m; ++j) {
    const Lane3& lane = lanes[touching[j]];
    const Mat3 rot = ToMatrix(lane.s->q);
    const Shape3& next = NextShape(*lane.s);
    for (int i = 0; i < lane.model->node_count; ++i) {
      const size_t k = static_cast<size_t>(i);
      lane.s->offset[k] = rot * next.node[k];
    }
  }
}

// Version 2 for every lane: attempts until the muscles hold (strong and
// powerful) or the clock stands still, each lane as Step3 alone would; the
// lanes still retrying make the next attempt together.
void StepV2Lanes(Lane3* lanes, int n, StepReport* const* reports) {
  Pose3 start[kMaxLanes3];
  int advance[kMaxLanes3], pending[kMaxLanes3];
  double headroom[kMaxLanes3];
  for (int j = 0; j < n; ++j) {
    const State3& s = *lanes[j].s;
    start[j] = {s.c, s.v, s.q, s.L};
    advance[j] = s.motor_advance;
    pending[j] = j;
  }
  int retrying = n;
  while (retrying > 0) {
    AttemptV2Lanes(lanes, pending, retrying, start, advance, reports);
    int still = 0;
    for (int j = 0; j < retrying; ++j) {
      const int l = pending[j];
      const Lane3& lane = lanes[l];
      const Model& model = *lane.model;
      double push, effort;
      MuscleEffort3(lane.contacts.data(), lane.count, lane.w_int, &push,
                    &effort);
      const bool strong = !(push > model.max_push_impulse);
      const bool powerful = !(effort > model.max_muscle_work);
      // As in 2D: the headroom, and n' = min(n - 1, floor(n headroom)).
      double fraction = std::numeric_limits<double>::infinity();
      if (push > 0.0) {
        fraction = std::min(fraction, model.max_push_impulse / push);
      }
      if (effort > 0.0) {
        fraction =
            std::min(fraction, std::sqrt(model.max_muscle_work / effort));
      }
      headroom[l] = fraction;
      if (advance[l] == 0 || (strong && powerful)) continue;
      const double scaled =
          std::floor(static_cast<double>(advance[l]) * fraction);
      advance[l] = scaled >= 0.0
                       ? std::min(advance[l] - 1, static_cast<int>(scaled))
                       : 0;
      State3* s = lane.s;
      s->c = start[l].c;
      s->v = start[l].v;
      s->q = start[l].q;
      s->L = start[l].L;
      pending[still++] = l;
    }
    retrying = still;
  }
  for (int j = 0; j < n; ++j) {
    const Lane3& lane = lanes[j];
    State3* s = lane.s;
    s->motor_ticks += advance[j];
    s->motor_advance = NextFirstAdvance(advance[j], headroom[j]);
    s->step += 1;
    StepReport* report = reports[j];
    if (report == nullptr) continue;
    report->contacts = lane.count;
    report->motor_ticks = advance[j];
    double effort;
    MuscleEffort3(lane.contacts.data(), lane.count, lane.w_int,
                  &report->push_impulse, &effort);
    report->muscle_work = LimbWork3(lane.contacts.data(), lane.count);
    report->ground_energy = lane.kinetic_after - lane.kinetic_before;
    report->deepest = Deepest3(*lane.model, *s);
  }
}

// `lanes` holds `count` lanes' scratch (its contents are overwritten).
void StepLanesWithReports(const Model* const* models, State3* const* states,
                          int count, StepReport* const* reports, Lane3* lanes) {
  for (int j = 0; j < count; ++j) {
    lanes[j].model = models[j];
    lanes[j].s = states[j];
  }
  if (models[0]->settings.physics_version == 2) {
    return StepV2Lanes(lanes, count, reports);
  }
  StepV1Lanes(lanes, count, reports);
}

}  // namespace

void Step3(const Model& model, State3* s, StepReport* report) {
  const Model* models[1] = {&model};
  State3* states[1] = {s};
  StepReport* reports[1] = {report};
  Lane3 lane;
  StepLanesWithReports(models, states, 1, reports, &lane);
}

void StepLanes3(const Model* const* models, State3* const* states, int count) {
  StepReport* none[kMaxLanes3] = {};
  Lane3 lanes[kMaxLanes3];
  StepLanesWithReports(models, states, count, none, lanes);
}

bool IsFinite(const State3& s) {
  const double values[] = {s.c.x, s.c.y, s.c.z, s.v.x, s.v.y, s.v.z, s.q.w,
                           s.q.x, s.q.y, s.q.z, s.L.x, s.L.y, s.L.z};
  for (double x : values) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

}  // namespace evo::sim

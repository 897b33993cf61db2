// The lockstep lane code of physics2d.cc (docs/model.md 4 and 7), written
// once against a pack type P (simd_pack.h) and included inside a namespace
// that defines P: physics2d.cc's lanes_baseline (Pack2) and physics2d_avx2.cc's
// lanes_avx2 (Pack4, in its AVX2 region). Each lane's arithmetic is a lone
// figure's whatever the pack width, so every copy gives the same bits. No
// include guard: each namespace gets its own copy.
//
// Provides ComputeShapeLanes<W> and StepLanes<W> for W in [1, kMaxLanes], and
// StepLaneGroup(models, states, count).

// Forward-kinematics scratch of one lane.
struct Kinematics2 {
  std::array<Vec2, kMaxLimbs> dir;
  std::array<Vec2, kMaxNodes> node;
};

// Vec2 arithmetic on (x, y) in one SSE2 register: each element is exactly
// its scalar operation. Rotate's c x - s y is computed as c x + (-s) y (in
// IEEE-754 a - b is a + (-b), and (-s) y is -(s y)), and s x + c y as
// c y + s x.
inline simd::F64x2 LoadVec2(const Vec2& v) { return simd::LoadU(&v.x); }
inline void StoreVec2(simd::F64x2 v, Vec2* out) { simd::StoreU(&out->x, v); }
// Rotate(v, c, s), given sin_pair = (-s, s).
inline simd::F64x2 RotateVec2(simd::F64x2 v, double c, simd::F64x2 sin_pair) {
  return simd::Add(simd::Mul(simd::Set1(c), v),
                    simd::Mul(sin_pair, simd::Swap(v)));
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

// Forward kinematics of limb k >= 1 in the body frame (docs/model.md 3, 4.1), given
// theta_k and its cosine and sine:
//   dir_k = Rot(theta_k) ref_k,  ref_k = dir_{ref_limb(k)}, negated when
//   reversed;  b_{k+1} = b_{p_k} + L_k dir_k
inline void PlaceLimb(const Model& model, int k, double theta, double c,
                      double s, Kinematics2* kin, Shape2* shape) {
  const size_t i = static_cast<size_t>(k);
  const size_t ref = static_cast<size_t>(model.ref_limb[i]);
  simd::F64x2 ref_dir = LoadVec2(kin->dir[ref]);
  if (model.reversed[i]) ref_dir = simd::Xor(ref_dir, simd::Set1(-0.0));
  const simd::F64x2 dir = RotateVec2(ref_dir, c, simd::Set(s, -s));
  StoreVec2(dir, &kin->dir[i]);
  shape->angle[i] = shape->angle[ref] + theta;
  StoreVec2(
      simd::Add(LoadVec2(kin->node[static_cast<size_t>(model.start_node[i])]),
                 simd::Mul(simd::Set1(model.length[i]), dir)),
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
  simd::F64x2 weighted = simd::Zero();
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const simd::F64x2 m = simd::Mul(
        simd::Set1(0.5),
        simd::Add(LoadVec2(kin.node[static_cast<size_t>(model.start_node[i])]),
                   LoadVec2(kin.node[i + 1])));
    StoreVec2(m, &mid[i]);
    weighted = simd::Add(weighted, simd::Mul(simd::Set1(model.mass[i]), m));
  }
  const simd::F64x2 com = simd::Mul(simd::Set1(model.inv_mass), weighted);
  double inertia = 0.0, l_int = 0.0;
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const simd::F64x2 d = simd::Sub(LoadVec2(mid[i]), com);
    StoreVec2(d, &shape->rod[i]);
    if (prev != nullptr) {
      const Vec2 rod{simd::Low(d), simd::Low(simd::High(d, d))};
      l_int += model.mass[i] * Cross(prev->rod[i], rod) +
               model.rod_inertia[i] * (shape->angle[i] - prev->angle[i]);
    }
    const simd::F64x2 dd = simd::Mul(d, d);  // Dot(d, d) = d.x d.x + d.y d.y
    const double dot =
        simd::Low(dd) + simd::Low(simd::High(dd, dd));
    inertia += model.rod_inertia[i] + model.mass[i] * dot;
  }
  for (int i = 0; i <= n; ++i) {
    const size_t j = static_cast<size_t>(i);
    StoreVec2(simd::Sub(LoadVec2(kin.node[j]), com), &shape->node[j]);
  }
  StoreVec2(com, &shape->com);
  shape->inertia = inertia;
  return l_int;
}

// s[l], c[l] = SinCos(theta[l]) for the lanes that have limb k, a pack of
// lanes at a time; a pack (or lone lane) whose joints are all off takes the
// precomputed rest_sin and rest_cos, which are exactly SinCos(rest)
// (model.cc).
template <int W>
void JointSinCos(const Model* const* models, int k, const double* theta,
                 double* s, double* c) {
  constexpr int kW = W == 1 ? 1 : P::kWidth;
  const size_t i = static_cast<size_t>(k);
  for (int l = 0; l < W; l += kW) {
    const int end = std::min(W, l + kW);
    bool on = false;
    for (int m = l; m < end; ++m)
      on = on || (k < models[m]->limb_count && models[m]->pitch[i].on);
    if (!on) {
      for (int m = l; m < end; ++m) {
        s[m] = models[m]->pitch[i].rest_sin;
        c[m] = models[m]->pitch[i].rest_cos;
      }
    } else if (end - l == kW) {
      SinCosLanes<kW>(theta + l, s + l, c + l);
    } else {
      SinCosLanes<W % kW>(theta + l, s + l, c + l);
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


// The contacts of one pack of lanes, structure-of-arrays: field[slot][lane of
// the pack], so that one pack instruction serves all its lanes. A slot at or
// beyond a lane's contact count is padding (active[slot][lane] clear).
constexpr int kPack = P::kWidth;
struct ContactPack2 {
  struct alignas(8 * kPack) Slot {
    double rx[kPack], ry[kPack];      // r: world offset from c
    double ux[kPack], uy[kPack];      // u: node velocity from the shape change alone
    double normal_mass[kPack];    // 1 / (1/M + (r x n)^2 / I), n = (0, 1)
    double tangent_mass[kPack];   // 1 / (1/M + (r x t)^2 / I), t = (1, 0)
    double w_per_normal[kPack];   // r.x / I: spin per unit normal impulse
    double w_per_tangent[kPack];  // r.y / I: spin per unit (negative) tangent
    double target_vn[kPack];      // normal velocity the normal impulse aims for
    // All ones where the slot holds a contact; all zeros for padding.
    uint64_t active[kPack];
    // -0.0 for padding, +0.0 (all zeros) where active: what an impulse change
    // becomes in a padding slot.
    double padding_delta[kPack];
    // The accumulated normal and friction impulses after the solve (written
    // only when the solve is asked to export them: version 2 and reports).
    double jn[kPack], jt[kPack];
  };
  std::array<Slot, kMaxNodes> slot;
};

// Padding whose impulse changes, forced to -0, leave a lane's velocities
// exactly as they are: x + (-0) == x, and 1 * (-0) == -0, -1 * (-0) == +0 and
// x - (+0) == x for every x (including -0). The other fields only keep the
// discarded arithmetic finite.
inline void PadContact(ContactPack2::Slot* c, int lane) {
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
  ContactPack2::Slot* contacts;  // its pack's slots
  int lane;                      // within the pack, [0, kPack)
  int count;                     // contacts in use, in node order
  double deepest;                // deepest penetration before any impulse, m
  double w;                      // body angular velocity (L - L_int) / I, rad/s
  double inv_inertia;            // 1 / I at t_{k+1}
  double l_int;                  // L_int of the step's shape change
  // Version 2: the pose at t_k (docs/model.md 7).
  Vec2 start_c;
  double start_a;
  double kinetic_before;  // K before the impulses (reports only)
  double kinetic_after;   // K after them (reports only)
};

// Step 5, one contact of one iteration (sequential impulses), for the lanes
// of a pack:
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
struct SolvePack2 {
  P::V vx, vy, L, w;
  P::V inv_mass, max_normal_impulse, friction;
};

inline void ApplyContactImpulses(const ContactPack2::Slot& c, P::V* jn_acc,
                                 P::V* jt_acc, SolvePack2* s) {
  const P::V rx = P::Load(c.rx), ry = P::Load(c.ry);
  const P::V active = P::Load(reinterpret_cast<const double*>(c.active));
  const P::V padding = P::Load(c.padding_delta);
  const P::V vpy =
      P::Add(P::Add(s->vy, P::Load(c.uy)), P::Mul(s->w, rx));
  const P::V jn_raw = P::Add(
      *jn_acc, P::Mul(P::Load(c.normal_mass),
                          P::Sub(P::Load(c.target_vn), vpy)));
  const P::V jn =
      P::Max(P::Zero(), P::Min(s->max_normal_impulse, jn_raw));
  const P::V dn =
      P::Or(P::And(active, P::Sub(jn, *jn_acc)), padding);
  *jn_acc = jn;
  s->vy = P::Add(s->vy, P::Mul(dn, s->inv_mass));
  s->L = P::Add(s->L, P::Mul(rx, dn));
  s->w = P::Add(s->w, P::Mul(P::Load(c.w_per_normal), dn));

  const P::V vpx =
      P::Sub(P::Add(s->vx, P::Load(c.ux)), P::Mul(s->w, ry));
  const P::V limit = P::Mul(s->friction, jn);
  const P::V neg_limit = P::Xor(limit, P::Set1(-0.0));
  const P::V jt_raw =
      P::Sub(*jt_acc, P::Mul(P::Load(c.tangent_mass), vpx));
  const P::V jt = P::Max(neg_limit, P::Min(limit, jt_raw));
  const P::V dt =
      P::Or(P::And(active, P::Sub(jt, *jt_acc)), padding);
  *jt_acc = jt;
  s->vx = P::Add(s->vx, P::Mul(dt, s->inv_mass));
  s->L = P::Sub(s->L, P::Mul(ry, dt));
  s->w = P::Sub(s->w, P::Mul(P::Load(c.w_per_tangent), dt));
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
  work->l_int = l_int;
}

// The rigid motion's kinetic energy (StepReport):
//   K = M |v|^2 / 2 + (L - L_int)^2 / (2 I).
inline double RigidKinetic(const Model& model, const State2& s, double l_int,
                           double inv_inertia) {
  const double spin = s.L - l_int;
  return 0.5 * model.total_mass * Dot(s.v, s.v) +
         0.5 * spin * spin * inv_inertia;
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
  const simd::F64x2 sin_pair = simd::Set(rot.sin, -rot.sin);
  const auto rotate = [&](simd::F64x2 v) {
    return RotateVec2(v, rot.cos, sin_pair);
  };
  const simd::F64x2 inv_mass = simd::Set1(model.inv_mass);
  const simd::F64x2 inv_inertia2 = simd::Set1(inv_inertia);
  for (int i = 0; i < model.node_count; ++i) {
    const size_t j = static_cast<size_t>(i);
    const simd::F64x2 r2 = rotate(simd::LoadU(&next.node[j].x));
    simd::StoreU(&s->offset[j].x, r2);
    const Vec2 r = s->offset[j];
    const double height = s->c.y + r.y;
    if (!(height < 0.0)) continue;
    ContactPack2::Slot& c = work->contacts[count++];
    c.rx[lane] = r.x;
    c.ry[lane] = r.y;
    // u = inv_dt * Rotate(next - prev), then 1 / (1/M + r.x^2 / I) and
    // 1 / (1/M + r.y^2 / I) side by side, and r / I.
    const simd::F64x2 u2 =
        simd::Mul(simd::Set1(model.inv_dt),
                   rotate(simd::Sub(simd::LoadU(&next.node[j].x),
                                     simd::LoadU(&prev.node[j].x))));
    const simd::F64x2 masses = simd::Div(
        simd::Set1(1.0),
        simd::Add(inv_mass, simd::Mul(simd::Mul(r2, r2), inv_inertia2)));
    const simd::F64x2 w_per = simd::Mul(r2, inv_inertia2);
    double u[2], mass[2], per[2];
    simd::StoreU(u, u2);
    simd::StoreU(mass, masses);
    simd::StoreU(per, w_per);
    c.ux[lane] = u[0];
    c.uy[lane] = u[1];
    c.normal_mass[lane] = mass[0];
    c.tangent_mass[lane] = mass[1];
    c.w_per_normal[lane] = per[0];
    c.w_per_tangent[lane] = per[1];
    // Approach speed before any impulse: v_n0 = (v + w x r + u).y.
    const double vn0 = s->v.y + w * r.x + u[1];
    if (model.settings.physics_version == 1) {
      c.target_vn[lane] = -vn0 > threshold ? -bounce * vn0 : 0.0;
    } else {
      // Version 2 (docs/model.md 7.2): no lift, so the impulse aims to end
      // the step at the surface, or no deeper than the node already was:
      //   goal = min(0, h_k),  target = v_n0 + (goal - h') / dt,
      // h' = height (the predicted end height, < 0) and h_k the height at t_k;
      // a fast approach bounces: target = max(target, -e v_n0). The target
      // never exceeds the approach speed, min(target, max(0, -v_n0)), so no
      // contact leaves faster than it came and the ground adds no energy.
      const double goal = 0.0;
      double target = vn0 + (goal - height) * model.inv_dt;
      if (-vn0 > threshold) target = std::max(target, -bounce * vn0);
      target = std::min(target, std::max(0.0, -vn0));
      c.target_vn[lane] = target;
    }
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
                      const StepWork2& work, bool export_impulses) {
  double vx = state->v.x, vy = state->v.y, L = state->L, w = work.w;
  const double inv_mass = model.inv_mass;
  const double max_normal_impulse = model.max_normal_impulse;
  const double friction = model.settings.friction;
  // The accumulated impulses start at +0; read only once written.
  double jn_acc[kMaxNodes], jt_acc[kMaxNodes];
  for (int iter = 0; iter < model.settings.impulse_iterations; ++iter) {
    for (int ci = 0; ci < work.count; ++ci) {
      if (iter == 0) jn_acc[ci] = jt_acc[ci] = 0.0;
      const ContactPack2::Slot& c = work.contacts[ci];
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
  if (export_impulses) {
    for (int ci = 0; ci < work.count; ++ci) {
      work.contacts[ci].jn[0] = jn_acc[ci];
      work.contacts[ci].jt[0] = jt_acc[ci];
    }
  }
}

// The solve's start for W lanes in packs: pads each pack up to pack_most[p]
// contacts (a lane beyond W, mirroring the last, is all padding) and loads
// each pack's velocities and constants.
template <int W>
void StartPacks(const Model* const* models, State2* const* states,
                StepWork2* work, const int* pack_most, SolvePack2* pack) {
  constexpr int kPacks = (W + kPack - 1) / kPack;
  double lane_value[7][kPack * kPacks];
  for (int l = 0; l < kPack * kPacks; ++l) {
    const int m = std::min(l, W - 1);
    const Model& model = *models[m];
    const State2& st = *states[m];
    for (int ci = l < W ? work[l].count : 0; ci < pack_most[l / kPack]; ++ci)
      PadContact(&work[m].contacts[ci], l % kPack);
    const double v[7] = {st.v.x,
                         st.v.y,
                         st.L,
                         work[m].w,
                         model.inv_mass,
                         model.max_normal_impulse,
                         model.settings.friction};
    for (int f = 0; f < 7; ++f) lane_value[f][l] = v[f];
  }
  for (int p = 0; p < kPacks; ++p) {
    P::V* fields[7] = {&pack[p].vx,       &pack[p].vy,
                       &pack[p].L,        &pack[p].w,
                       &pack[p].inv_mass, &pack[p].max_normal_impulse,
                       &pack[p].friction};
    for (int f = 0; f < 7; ++f)
      *fields[f] = P::LoadU(&lane_value[f][kPack * p]);
  }
}

// The impulse solve for W lanes, a pack per register, the packs interleaved
// so that the CPU overlaps their serial chains. Padding fills each pack up to
// the most contacts of its lanes (a lane beyond W is all padding). A
// lane's result is its state after its own iteration count; iterations that
// other lanes go on with leave it untouched.
template <int W>
void SolveLanes(const Model* const* models, State2* const* states,
                StepWork2* work, bool export_impulses) {
  if constexpr (W == 1) {
    return SolveLone(*models[0], states[0], work[0], export_impulses);
  }
  constexpr int kPacks = (W + kPack - 1) / kPack;
  int most = 0, total = 0, pack_most[kPacks];
  for (int p = 0; p < kPacks; ++p) {
    pack_most[p] = 0;
    for (int l = kPack * p; l < std::min(W, kPack * (p + 1)); ++l)
      pack_most[p] = std::max(pack_most[p], work[l].count);
    most = std::max(most, pack_most[p]);
  }
  for (int l = 0; l < W; ++l)
    total = std::max(total, models[l]->settings.impulse_iterations);
  SolvePack2 pack[kPacks];
  StartPacks<W>(models, states, work, pack_most, pack);
  // Accumulated impulses, from +0 (set in the first iteration: a loop of its
  // own would become a memset call).
  P::V jn[kPacks][kMaxNodes], jt[kPacks][kMaxNodes];
  bool uniform = true;  // every lane iterates `total` times
  for (int l = 0; l < W; ++l)
    uniform = uniform && models[l]->settings.impulse_iterations == total;
  for (int iter = 0; iter < total; ++iter) {
    for (int ci = 0; ci < most; ++ci) {
      for (int p = 0; p < kPacks; ++p) {
        if (ci < pack_most[p]) {
          if (iter == 0) jn[p][ci] = jt[p][ci] = P::Zero();
          ApplyContactImpulses(work[kPack * p].contacts[ci], &jn[p][ci],
                               &jt[p][ci], &pack[p]);
        }
      }
    }
    if (uniform && iter + 1 < total) continue;
    for (int l = 0; l < W; ++l) {
      if (iter + 1 != models[l]->settings.impulse_iterations) continue;
      double vx[kPack], vy[kPack], L[kPack];
      P::StoreU(vx, pack[l / kPack].vx);
      P::StoreU(vy, pack[l / kPack].vy);
      P::StoreU(L, pack[l / kPack].L);
      states[l]->v = {vx[l % kPack], vy[l % kPack]};
      states[l]->L = L[l % kPack];
      if (!export_impulses) continue;
      for (int ci = 0; ci < work[l].count; ++ci) {
        double jn_pack[kPack], jt_pack[kPack];
        P::StoreU(jn_pack, jn[l / kPack][ci]);
        P::StoreU(jt_pack, jt[l / kPack][ci]);
        work[l].contacts[ci].jn[l % kPack] = jn_pack[l % kPack];
        work[l].contacts[ci].jt[l % kPack] = jt_pack[l % kPack];
      }
    }
  }
}

// The lift of step 5 (positions only, by the deepest penetration measured
// before the impulses) and the clock.
inline void FinishStep(const StepWork2& work, State2* s) {
  if (work.count > 0) s->c.y += work.deepest;
  s->step += 1;
}

// The muscles' work on the contacts and their push, from the exported
// impulses (docs/model.md 7.3). A contact node moves by the muscles both
// directly (u_i) and through the turn the shape change gives the whole body
// (w_int = -L_int / I, the part of w that L_int makes), so
//   m_i = u_i + w_int x r_i,
//   work = -sum_i (jn_i m_i.y + jt_i m_i.x),  push = sum_{i: m_i.y < 0} jn_i.
inline void MuscleEffort(const StepWork2& work, double* push, double* effort) {
  double p = 0.0, e = 0.0;
  const double w_int = -work.l_int * work.inv_inertia;
  for (int ci = 0; ci < work.count; ++ci) {
    const ContactPack2::Slot& c = work.contacts[ci];
    const int l = work.lane;
    const double mx = c.ux[l] - w_int * c.ry[l];
    const double my = c.uy[l] + w_int * c.rx[l];
    if (my < 0.0) p += c.jn[l];
    e -= c.jn[l] * my + c.jt[l] * mx;
  }
  *push = p;
  *effort = e;
}

// The audit's work of the limbs on the contacts (StepReport::muscle_work):
//   -sum_i (jn_i u_i.y + jt_i u_i.x).
// The impulses change the rigid motion's K by sum_i j_i . (v_i- + v_i+) / 2
// at rigid point velocities v_i = v + w x r_i; a contact leaves v_i+ + u_i no
// faster into the ground and no faster sliding than v_i- + u_i, so that change
// is at most this work: the ground gives back no more than the limbs put in.
inline double LimbWork(const StepWork2& work) {
  double e = 0.0;
  for (int ci = 0; ci < work.count; ++ci) {
    const ContactPack2::Slot& c = work.contacts[ci];
    const int l = work.lane;
    e -= c.jn[l] * c.uy[l] + c.jt[l] * c.ux[l];
  }
  return e;
}

inline double Deepest(const Model& model, const State2& s) {
  double deepest = 0.0;
  for (int i = 0; i < model.node_count; ++i) {
    deepest = std::max(deepest, -(s.c.y + s.offset[static_cast<size_t>(i)].y));
  }
  return deepest;
}

// Steps 2-4, then step 5's contact detection, for W lanes: each phase across
// all lanes before the next, so the lanes' chains (w -> a -> sin a -> node
// heights) overlap. Keeps K before the impulses when `report`.
template <int W>
void IntegrateAndDetect(const Model* const* models, const double* l_int,
                        bool report, ContactPack2* packs,
                        State2* const* states, StepWork2* work) {
  for (int l = 0; l < W; ++l) {
    work[l].contacts = packs[l / kPack].slot.data();
    work[l].lane = l % kPack;
    Integrate(*models[l], l_int[l], states[l], &work[l]);
    if (report) {
      work[l].kinetic_before = RigidKinetic(*models[l], *states[l],
                                            work[l].l_int, work[l].inv_inertia);
    }
  }
  double angle[W], rot_sin[W], rot_cos[W];
  for (int l = 0; l < W; ++l) angle[l] = states[l]->a;
  SinCosLanes<W>(angle, rot_sin, rot_cos);
  for (int l = 0; l < W; ++l)
    DetectContacts(*models[l], {rot_sin[l], rot_cos[l]}, states[l], &work[l]);
}

// Version 1's step for W lanes (docs/model.md 4), with optional reports.
template <int W>
void StepLanesV1(const Model* const* models, State2* const* states,
                 StepReport* const* reports) {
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
  // 2-4, then 5.
  ContactPack2 packs[(W + kPack - 1) / kPack];
  StepWork2 work[W];
  IntegrateAndDetect<W>(models, l_int, reports != nullptr, packs, states, work);
  SolveLanes<W>(models, states, work, reports != nullptr);
  if (reports != nullptr) {
    for (int l = 0; l < W; ++l) {
      work[l].kinetic_after = RigidKinetic(*models[l], *states[l],
                                           work[l].l_int, work[l].inv_inertia);
    }
  }
  for (int l = 0; l < W; ++l) FinishStep(work[l], states[l]);
  if (reports == nullptr) return;
  for (int l = 0; l < W; ++l) {
    StepReport& r = *reports[l];
    r.contacts = work[l].count;
    r.motor_ticks = kMotorTicksPerStep;
    double effort;
    MuscleEffort(work[l], &r.push_impulse, &effort);
    r.muscle_work = LimbWork(work[l]);
    // The ground's energy: the impulses' change of K, and the lift's M g d.
    const double lift = work[l].count > 0 ? work[l].deepest : 0.0;
    r.ground_energy =
        work[l].kinetic_after - work[l].kinetic_before +
        models[l]->total_mass * models[l]->settings.gravity * lift;
    r.deepest = Deepest(*models[l], *states[l]);
  }
}

// Sequential impulses converge only approximately: friction's turn can leave
// a contact separating a little faster than it approached, and the ground
// would then give energy. Version 2 scales the solve's change back so that it
// never does (docs/model.md 7.2): with dv, dL the change and
//   dK(lambda) = lambda A + lambda^2 B,
//   A = M v.dv + (L - L_int) dL / I,  B = M |dv|^2 / 2 + dL^2 / (2 I),
// and the limbs' work lambda W (impulses scale with lambda), the largest
// lambda in [0, 1] with dK <= lambda max(0, W) is (max(0, W) - A) / B.
inline void KeepTheGroundPassive(const Model& model, Vec2 pre_v, double pre_L,
                                 StepWork2* work, State2* s) {
  const Vec2 dv = s->v - pre_v;
  const double dL = s->L - pre_L;
  const double spin = pre_L - work->l_int;
  const double a = model.total_mass * Dot(pre_v, dv) +
                   spin * dL * work->inv_inertia;
  const double b = 0.5 * model.total_mass * Dot(dv, dv) +
                   0.5 * dL * dL * work->inv_inertia;
  const double limb = std::max(0.0, LimbWork(*work));
  if (!(a + b > limb) || !(b > 0.0)) return;  // passive already (or NaN)
  const double lambda = std::clamp((limb - a) / b, 0.0, 1.0);
  s->v = pre_v + lambda * dv;
  s->L = pre_L + lambda * dL;
  for (int ci = 0; ci < work->count; ++ci) {
    work->contacts[ci].jn[work->lane] *= lambda;
    work->contacts[ci].jt[work->lane] *= lambda;
  }
}

// The pose and velocities a version 2 attempt starts from (docs/model.md 7).
struct StartPose2 {
  Vec2 c, v;
  double a, L;
};

// One version 2 attempt (docs/model.md 7.1-7.3) for W lanes: the motor clock
// of lane l advances by advance[l] ticks. Steps 1-4 as in version 1 but for
// the motor time tau' = (ticks + advance) * tick, then the contacts of the
// predicted pose, the impulses, and the pose integrated again with the
// velocities the ground left:
//   c_{k+1} = c_k + v' dt,  a_{k+1} = a_k + w' dt,  w' = (L' - L_int) / I.
// Leaves each lane's impulses in its slots (MuscleEffort reads them).
template <int W>
void AttemptV2(const Model* const* models, State2* const* states,
               const int* advance, ContactPack2* packs, StepWork2* work,
               bool report) {
  double t[W], l_int[W];
  const Shape2* prev[W];
  Shape2* next[W];
  for (int l = 0; l < W; ++l) {
    // tau' = (ticks + advance) * (dt / 32): a whole number of ticks, so the
    // clock is never a sum of rounded increments.
    t[l] = static_cast<double>(states[l]->motor_ticks + advance[l]) *
           models[l]->motor_tick;
    prev[l] = &CurrentShape(*states[l]);
    next[l] = NextShape(states[l]);
  }
  ComputeShapeLanes<W>(models, t, prev, next, l_int);
  IntegrateAndDetect<W>(models, l_int, report, packs, states, work);
  double angle[W], rot_sin[W], rot_cos[W];
  Vec2 pre_v[W];
  double pre_L[W];
  for (int l = 0; l < W; ++l) {
    pre_v[l] = states[l]->v;
    pre_L[l] = states[l]->L;
  }
  SolveLanes<W>(models, states, work, true);
  for (int l = 0; l < W; ++l) {
    State2& s = *states[l];
    KeepTheGroundPassive(*models[l], pre_v[l], pre_L[l], &work[l], &s);
    if (report) {
      work[l].kinetic_after = RigidKinetic(*models[l], s, work[l].l_int,
                                           work[l].inv_inertia);
    }
    const double w = (s.L - work[l].l_int) * work[l].inv_inertia;
    s.c = work[l].start_c + models[l]->dt * s.v;
    angle[l] = s.a = work[l].start_a + w * models[l]->dt;
  }
  SinCosLanes<W>(angle, rot_sin, rot_cos);
  for (int l = 0; l < W; ++l) {
    const Shape2& shape = *next[l];
    for (int i = 0; i < models[l]->node_count; ++i) {
      const size_t j = static_cast<size_t>(i);
      states[l]->offset[j] = Rotate(shape.node[j], rot_cos[l], rot_sin[l]);
    }
  }
}

// Whether the muscles could do what an attempt asked (docs/model.md 7.3):
//   push <= S M g dt  and  work <= P M g (1 m/s) dt;
// else the advance to try next, from push ~ advance and work ~ advance^2:
//   n' = min(n - 1, floor(n min(S M g dt / push, sqrt(P M g dt / work)))).
// `headroom` gets min(S M g dt / push, sqrt(P M g dt / work)) (+infinity
// when neither is positive), for NextFirstAdvance.
inline bool MusclesSuffice(const Model& model, const StepWork2& work,
                           int advance, int* next_advance, double* headroom) {
  double push, effort;
  MuscleEffort(work, &push, &effort);
  const bool strong = !(push > model.max_push_impulse);
  const bool powerful = !(effort > model.max_muscle_work);
  double fraction = std::numeric_limits<double>::infinity();
  if (push > 0.0) fraction = std::min(fraction, model.max_push_impulse / push);
  if (effort > 0.0) {
    fraction = std::min(fraction, std::sqrt(model.max_muscle_work / effort));
  }
  *headroom = fraction;
  if (advance == 0 || (strong && powerful)) return true;
  const double scaled = std::floor(static_cast<double>(advance) * fraction);
  // NaN (a non-finite state) stops at 0; the caller detects the state.
  *next_advance = scaled >= 0.0 ? std::min(advance - 1, static_cast<int>(scaled))
                                : 0;
  return false;
}

// Version 2's step for W lanes: every lane first tries the full advance; a
// lane whose muscles fall short is put back and tried alone with smaller
// advances until they suffice (an advance of 0 always stands), so each lane
// does exactly what a lone figure would.
template <int W>
void StepLanesV2(const Model* const* models, State2* const* states,
                 StepReport* const* reports) {
  StartPose2 start[W];
  int advance[W];
  for (int l = 0; l < W; ++l) {
    const State2& s = *states[l];
    start[l] = {s.c, s.v, s.a, s.L};
    advance[l] = s.motor_advance;
  }
  ContactPack2 packs[(W + kPack - 1) / kPack];
  StepWork2 work[W];
  for (int l = 0; l < W; ++l) {
    work[l].start_c = start[l].c;
    work[l].start_a = start[l].a;
  }
  const bool report = reports != nullptr;
  AttemptV2<W>(models, states, advance, packs, work, report);
  for (int l = 0; l < W; ++l) {
    State2* lane = states[l];
    StepWork2* lane_work = &work[l];
    ContactPack2 alone[1];
    StepWork2 alone_work[1];
    int next_advance = 0;
    double headroom = 0.0;
    while (!MusclesSuffice(*models[l], *lane_work, advance[l], &next_advance,
                           &headroom)) {
      lane->c = start[l].c;
      lane->v = start[l].v;
      lane->a = start[l].a;
      lane->L = start[l].L;
      advance[l] = next_advance;
      alone_work[0] = work[l];
      AttemptV2<1>(&models[l], &lane, &advance[l], alone, alone_work, report);
      lane_work = &alone_work[0];
    }
    lane->motor_ticks += advance[l];
    lane->motor_advance = NextFirstAdvance(advance[l], headroom);
    lane->step += 1;
    if (!report) continue;
    StepReport& r = *reports[l];
    r.contacts = lane_work->count;
    r.motor_ticks = advance[l];
    double effort;
    MuscleEffort(*lane_work, &r.push_impulse, &effort);
    r.muscle_work = LimbWork(*lane_work);
    r.ground_energy = lane_work->kinetic_after - lane_work->kinetic_before;
    r.deepest = Deepest(*models[l], *lane);
  }
}

// The lanes of one call share a physics version (StepLanes2's precondition).
template <int W>
void StepLanes(const Model* const* models, State2* const* states,
               StepReport* const* reports) {
  if (models[0]->settings.physics_version == 2) {
    StepLanesV2<W>(models, states, reports);
  } else {
    StepLanesV1<W>(models, states, reports);
  }
}

// StepLanes for `count` (1..kMaxLanes) lanes, without reports.
inline void StepLaneGroup(const Model* const* models, State2* const* states,
                          int count) {
  switch (count) {
    case 1:
      return StepLanes<1>(models, states, nullptr);
    case 2:
      return StepLanes<2>(models, states, nullptr);
    case 3:
      return StepLanes<3>(models, states, nullptr);
    case 4:
      return StepLanes<4>(models, states, nullptr);
    case 5:
      return StepLanes<5>(models, states, nullptr);
    case 6:
      return StepLanes<6>(models, states, nullptr);
    case 7:
      return StepLanes<7>(models, states, nullptr);
    default:
      return StepLanes<8>(models, states, nullptr);
  }
}

// SinCos and Atan2 of several independent arguments at once, one pack
// (simd_pack.h) of P::kWidth arguments per register. Included inside a
// namespace that defines the pack type P (physics2d.cc: Pack2;
// physics2d_avx2.cc: Pack4, in its AVX2 region; physics3d.cc: Pack2), so that
// each instruction set gets its own copy of these functions.
//
// Lockstep lanes (physics2d_lanes.inc) need the sine and cosine of one angle
// per lane at the same point of a step. Each pack operation performs, per
// element, exactly the IEEE-754 operation of its scalar counterpart, and the
// operations below are SinCos's (math.h) in the same order, so every result is
// bit-identical to SinCos's whatever the pack width; only the instruction count
// falls.

// math_internal::Estrin8, one pack of arguments at once.
inline P::V Estrin8Pack(P::V z, double a0, double a1, double a2, double a3,
                        double a4, double a5, double a6, double a7) {
  const P::V z2 = P::Mul(z, z);
  const P::V z4 = P::Mul(z2, z2);
  const P::V p01 = P::Add(P::Set1(a0), P::Mul(P::Set1(a1), z));
  const P::V p23 = P::Add(P::Set1(a2), P::Mul(P::Set1(a3), z));
  const P::V p45 = P::Add(P::Set1(a4), P::Mul(P::Set1(a5), z));
  const P::V p67 = P::Add(P::Set1(a6), P::Mul(P::Set1(a7), z));
  const P::V p03 = P::Add(p01, P::Mul(z2, p23));
  const P::V p47 = P::Add(p45, P::Mul(z2, p67));
  return P::Add(p03, P::Mul(z4, p47));
}

// SinCos (math.h) of every element of x.
inline void SinCosPack(P::V x, P::V* sin_out, P::V* cos_out) {
  using namespace math_internal;
  const P::V magic = P::Set1(0x1.8p52);
  // shifted = x * 2/pi + 1.5 * 2^52 holds q in its low mantissa bits (the
  // 2^51 bit above them is even), so its bits & 3 are q mod 4, as in SinCos.
  const P::V shifted = P::Add(P::Mul(x, P::Set1(kTwoOverPi)), magic);
  const P::V q = P::Sub(shifted, magic);
  const P::V r = P::Sub(P::Sub(P::Sub(x, P::Mul(q, P::Set1(kPio2Hi))),
                               P::Mul(q, P::Set1(kPio2Mid))),
                        P::Mul(q, P::Set1(kPio2Lo)));
  const P::V z = P::Mul(r, r);
  const P::V s = P::Add(
      r, P::Mul(P::Mul(r, z),
                Estrin8Pack(z, kS3, kS5, kS7, kS9, kS11, kS13, kS15, kS17)));
  const P::V c = P::Add(
      P::Set1(1.0),
      P::Mul(z, Estrin8Pack(z, kC2, kC4, kC6, kC8, kC10, kC12, kC14, kC16)));
  // Quadrant q mod 4: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s). Negation
  // flips the sign bit, exactly as unary minus does.
  const P::I quadrant = P::AsInt(shifted);
  const P::I one = P::Set1Int(1);
  const P::I two = P::Set1Int(2);
  const P::V swap =
      P::AsDouble(P::SubInt(P::ZeroInt(), P::AndInt(quadrant, one)));
  const P::V sin_sign =
      P::AsDouble(P::ShiftLeft<62>(P::AndInt(quadrant, two)));
  const P::V cos_sign = P::AsDouble(
      P::ShiftLeft<62>(P::AndInt(P::AddInt(quadrant, one), two)));
  const P::V sin_abs = P::Or(P::And(swap, c), P::AndNot(swap, s));
  const P::V cos_abs = P::Or(P::And(swap, s), P::AndNot(swap, c));
  *sin_out = P::Xor(sin_abs, sin_sign);
  *cos_out = P::Xor(cos_abs, cos_sign);
}

// sin_out[l], cos_out[l] = SinCos(x[l]) for l < W, bit for bit, a pack at a
// time (a last, partial pack repeats its last argument). Preconditions as
// SinCos: every x[l] finite.
template <int W>
inline void SinCosLanes(const double* x, double* sin_out, double* cos_out) {
  if constexpr (W == 1) {  // a lone figure: no partner to share a register
    const SinCosResult r = SinCos(x[0]);
    sin_out[0] = r.sin;
    cos_out[0] = r.cos;
    return;
  }
  constexpr int kW = P::kWidth;
  for (int l = 0; l + kW <= W; l += kW) {
    P::V s, c;
    SinCosPack(P::LoadU(x + l), &s, &c);
    P::StoreU(sin_out + l, s);
    P::StoreU(cos_out + l, c);
  }
  if constexpr (W % kW != 0) {
    constexpr int kFirst = W - W % kW;
    double in[kW], s_out[kW], c_out[kW];
    for (int i = 0; i < kW; ++i) in[i] = x[std::min(kFirst + i, W - 1)];
    P::V s, c;
    SinCosPack(P::LoadU(in), &s, &c);
    P::StoreU(s_out, s);
    P::StoreU(c_out, c);
    for (int l = kFirst; l < W; ++l) {
      sin_out[l] = s_out[l - kFirst];
      cos_out[l] = c_out[l - kFirst];
    }
  }
}

// SinCos of x[0 .. count), a pack at a time. Precondition: the arrays hold
// count rounded up to a whole pack, and x's padding is finite (its results are
// written and meaningless).
inline void SinCosMany(const double* x, int count, double* sin_out,
                       double* cos_out) {
  for (int l = 0; l < count; l += P::kWidth) {
    P::V s, c;
    SinCosPack(P::LoadU(x + l), &s, &c);
    P::StoreU(sin_out + l, s);
    P::StoreU(cos_out + l, c);
  }
}

// mask ? a : b, element by element, for comparison masks.
inline P::V Select(P::V mask, P::V a, P::V b) {
  return P::Or(P::And(mask, a), P::AndNot(mask, b));
}

// Atan2 (math.cc) of every element, bit for bit: the same operations in the
// same order, with each branch's two sides computed and one kept.
inline P::V Atan2Pack(P::V y, P::V x) {
  const P::V sign = P::Set1(-0.0);
  const P::V ax = P::AndNot(sign, x), ay = P::AndNot(sign, y);  // fabs
  const P::V y_smaller = P::CmpLe(ay, ax);
  const P::V t =
      P::Div(Select(y_smaller, ay, ax), Select(y_smaller, ax, ay));
  // AtanUnit(t): above tan(pi/8), pi/4 + atan((t - 1) / (t + 1)).
  const P::V one = P::Set1(1.0);
  const P::V reduce = P::CmpLt(P::Set1(0.41421356237309503), t);
  const P::V base = P::And(reduce, P::Set1(kPi / 4.0));
  const P::V z =
      Select(reduce, P::Div(P::Sub(t, one), P::Add(t, one)), t);
  const P::V half =
      P::Div(z, P::Add(one, P::Sqrt(P::Add(one, P::Mul(z, z)))));
  // AtanKernel(half), by Horner's rule as math.cc evaluates it.
  const P::V z2 = P::Mul(half, half);
  P::V p = P::Set1(-1.0 / 23.0);
  for (double c : {1.0 / 21.0, -1.0 / 19.0, 1.0 / 17.0, -1.0 / 15.0,
                   1.0 / 13.0, -1.0 / 11.0, 1.0 / 9.0, -1.0 / 7.0, 1.0 / 5.0,
                   -1.0 / 3.0}) {
    p = P::Add(P::Set1(c), P::Mul(z2, p));
  }
  const P::V kernel = P::Add(half, P::Mul(P::Mul(half, z2), p));
  const P::V unit = P::Add(base, P::Mul(P::Set1(2.0), kernel));
  P::V a = Select(y_smaller, unit, P::Sub(P::Set1(kPi / 2.0), unit));
  a = Select(P::CmpLt(x, P::Zero()), P::Sub(P::Set1(kPi), a), a);
  a = P::Xor(a, P::And(P::CmpLt(y, P::Zero()), sign));
  const P::V both_zero =
      P::And(P::CmpEq(ax, P::Zero()), P::CmpEq(ay, P::Zero()));
  return P::AndNot(both_zero, a);
}

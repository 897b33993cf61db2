// SinCos of several independent arguments at once, two per SSE2 register.
//
// Lockstep lanes (physics2d.cc) need the sine and cosine of one angle per lane
// at the same point of a step. Each SSE2 instruction used here (mulpd, addpd,
// subpd, and the bitwise and/or/xor) performs, per element, exactly the
// IEEE-754 operation of its scalar counterpart, and the operations below are
// SinCos's (math.h) in the same order, so every result is bit-identical to
// SinCos's; only the instruction count halves. SSE2 is part of the x86-64
// baseline, so no -m flag is needed and no CPU gives other bits.
#ifndef EVO_SERVER_SIM_SINCOS_LANES_H_
#define EVO_SERVER_SIM_SINCOS_LANES_H_

#include "server/sim/simd2.h"

#include "server/sim/math.h"

namespace evo::sim {
namespace sincos_lanes_internal {

inline simd::F64x2 Set(double v) { return simd::Set1(v); }

// math_internal::Estrin8, two arguments at once.
inline simd::F64x2 Estrin8x2(simd::F64x2 z, double a0, double a1, double a2, double a3,
                         double a4, double a5, double a6, double a7) {
  const simd::F64x2 z2 = simd::Mul(z, z);
  const simd::F64x2 z4 = simd::Mul(z2, z2);
  const simd::F64x2 p01 = simd::Add(Set(a0), simd::Mul(Set(a1), z));
  const simd::F64x2 p23 = simd::Add(Set(a2), simd::Mul(Set(a3), z));
  const simd::F64x2 p45 = simd::Add(Set(a4), simd::Mul(Set(a5), z));
  const simd::F64x2 p67 = simd::Add(Set(a6), simd::Mul(Set(a7), z));
  const simd::F64x2 p03 = simd::Add(p01, simd::Mul(z2, p23));
  const simd::F64x2 p47 = simd::Add(p45, simd::Mul(z2, p67));
  return simd::Add(p03, simd::Mul(z4, p47));
}

// SinCos (math.h) of both elements of x.
inline void SinCosx2(simd::F64x2 x, simd::F64x2* sin_out, simd::F64x2* cos_out) {
  using namespace math_internal;
  const simd::F64x2 magic = Set(0x1.8p52);
  // shifted = x * 2/pi + 1.5 * 2^52 holds q in its low mantissa bits (the
  // 2^51 bit above them is even), so its bits & 3 are q mod 4, as in SinCos.
  const simd::F64x2 shifted = simd::Add(simd::Mul(x, Set(kTwoOverPi)), magic);
  const simd::F64x2 q = simd::Sub(shifted, magic);
  const simd::F64x2 r =
      simd::Sub(simd::Sub(simd::Sub(x, simd::Mul(q, Set(kPio2Hi))),
                            simd::Mul(q, Set(kPio2Mid))),
                 simd::Mul(q, Set(kPio2Lo)));
  const simd::F64x2 z = simd::Mul(r, r);
  const simd::F64x2 s = simd::Add(
      r, simd::Mul(simd::Mul(r, z),
                    Estrin8x2(z, kS3, kS5, kS7, kS9, kS11, kS13, kS15, kS17)));
  const simd::F64x2 c = simd::Add(
      Set(1.0),
      simd::Mul(z, Estrin8x2(z, kC2, kC4, kC6, kC8, kC10, kC12, kC14, kC16)));
  // Quadrant q mod 4: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s). Negation
  // flips the sign bit, exactly as unary minus does.
  const simd::I64x2 quadrant = simd::AsInt(shifted);
  const simd::I64x2 one = simd::Set1Int(1);
  const simd::I64x2 two = simd::Set1Int(2);
  const simd::F64x2 swap = simd::AsDouble(
      simd::SubInt(simd::ZeroInt(), simd::AndInt(quadrant, one)));
  const simd::F64x2 sin_sign =
      simd::AsDouble(simd::ShiftLeft<62>(simd::AndInt(quadrant, two)));
  const simd::F64x2 cos_sign = simd::AsDouble(
      simd::ShiftLeft<62>(simd::AndInt(simd::AddInt(quadrant, one), two)));
  const simd::F64x2 sin_abs =
      simd::Or(simd::And(swap, c), simd::AndNot(swap, s));
  const simd::F64x2 cos_abs =
      simd::Or(simd::And(swap, s), simd::AndNot(swap, c));
  *sin_out = simd::Xor(sin_abs, sin_sign);
  *cos_out = simd::Xor(cos_abs, cos_sign);
}

}  // namespace sincos_lanes_internal

// sin_out[l], cos_out[l] = SinCos(x[l]) for l < W, bit for bit. Preconditions
// as SinCos: every x[l] finite.
template <int W>
inline void SinCosLanes(const double* x, double* sin_out, double* cos_out) {
  using sincos_lanes_internal::SinCosx2;
  if constexpr (W == 1) {  // a lone figure: no partner to share a register
    const SinCosResult r = SinCos(x[0]);
    sin_out[0] = r.sin;
    cos_out[0] = r.cos;
    return;
  }
  for (int l = 0; l + 1 < W; l += 2) {
    simd::F64x2 s, c;
    SinCosx2(simd::LoadU(x + l), &s, &c);
    simd::StoreU(sin_out + l, s);
    simd::StoreU(cos_out + l, c);
  }
  if constexpr (W % 2 == 1) {
    simd::F64x2 s, c;
    SinCosx2(simd::Set1(x[W - 1]), &s, &c);
    sin_out[W - 1] = simd::Low(s);
    cos_out[W - 1] = simd::Low(c);
  }
}

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SINCOS_LANES_H_

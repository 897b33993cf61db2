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

#include <emmintrin.h>

#include "server/sim/math.h"

namespace evo::sim {
namespace sincos_lanes_internal {

inline __m128d Set(double v) { return _mm_set1_pd(v); }

// math_internal::Estrin8, two arguments at once.
inline __m128d Estrin8x2(__m128d z, double a0, double a1, double a2, double a3,
                         double a4, double a5, double a6, double a7) {
  const __m128d z2 = _mm_mul_pd(z, z);
  const __m128d z4 = _mm_mul_pd(z2, z2);
  const __m128d p01 = _mm_add_pd(Set(a0), _mm_mul_pd(Set(a1), z));
  const __m128d p23 = _mm_add_pd(Set(a2), _mm_mul_pd(Set(a3), z));
  const __m128d p45 = _mm_add_pd(Set(a4), _mm_mul_pd(Set(a5), z));
  const __m128d p67 = _mm_add_pd(Set(a6), _mm_mul_pd(Set(a7), z));
  const __m128d p03 = _mm_add_pd(p01, _mm_mul_pd(z2, p23));
  const __m128d p47 = _mm_add_pd(p45, _mm_mul_pd(z2, p67));
  return _mm_add_pd(p03, _mm_mul_pd(z4, p47));
}

// SinCos (math.h) of both elements of x.
inline void SinCosx2(__m128d x, __m128d* sin_out, __m128d* cos_out) {
  using namespace math_internal;
  const __m128d magic = Set(0x1.8p52);
  // shifted = x * 2/pi + 1.5 * 2^52 holds q in its low mantissa bits (the
  // 2^51 bit above them is even), so its bits & 3 are q mod 4, as in SinCos.
  const __m128d shifted = _mm_add_pd(_mm_mul_pd(x, Set(kTwoOverPi)), magic);
  const __m128d q = _mm_sub_pd(shifted, magic);
  const __m128d r =
      _mm_sub_pd(_mm_sub_pd(_mm_sub_pd(x, _mm_mul_pd(q, Set(kPio2Hi))),
                            _mm_mul_pd(q, Set(kPio2Mid))),
                 _mm_mul_pd(q, Set(kPio2Lo)));
  const __m128d z = _mm_mul_pd(r, r);
  const __m128d s = _mm_add_pd(
      r, _mm_mul_pd(_mm_mul_pd(r, z),
                    Estrin8x2(z, kS3, kS5, kS7, kS9, kS11, kS13, kS15, kS17)));
  const __m128d c = _mm_add_pd(
      Set(1.0),
      _mm_mul_pd(z, Estrin8x2(z, kC2, kC4, kC6, kC8, kC10, kC12, kC14, kC16)));
  // Quadrant q mod 4: 0 (s, c), 1 (c, -s), 2 (-s, -c), 3 (-c, s). Negation
  // flips the sign bit, exactly as unary minus does.
  const __m128i quadrant = _mm_castpd_si128(shifted);
  const __m128i one = _mm_set1_epi64x(1);
  const __m128i two = _mm_set1_epi64x(2);
  const __m128d swap = _mm_castsi128_pd(
      _mm_sub_epi64(_mm_setzero_si128(), _mm_and_si128(quadrant, one)));
  const __m128d sin_sign =
      _mm_castsi128_pd(_mm_slli_epi64(_mm_and_si128(quadrant, two), 62));
  const __m128d cos_sign = _mm_castsi128_pd(
      _mm_slli_epi64(_mm_and_si128(_mm_add_epi64(quadrant, one), two), 62));
  const __m128d sin_abs =
      _mm_or_pd(_mm_and_pd(swap, c), _mm_andnot_pd(swap, s));
  const __m128d cos_abs =
      _mm_or_pd(_mm_and_pd(swap, s), _mm_andnot_pd(swap, c));
  *sin_out = _mm_xor_pd(sin_abs, sin_sign);
  *cos_out = _mm_xor_pd(cos_abs, cos_sign);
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
    __m128d s, c;
    SinCosx2(_mm_loadu_pd(x + l), &s, &c);
    _mm_storeu_pd(sin_out + l, s);
    _mm_storeu_pd(cos_out + l, c);
  }
  if constexpr (W % 2 == 1) {
    __m128d s, c;
    SinCosx2(_mm_set1_pd(x[W - 1]), &s, &c);
    sin_out[W - 1] = _mm_cvtsd_f64(s);
    cos_out[W - 1] = _mm_cvtsd_f64(c);
  }
}

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SINCOS_LANES_H_

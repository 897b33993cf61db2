// physics2d.cc's lockstep lanes four to a register: the same lane code
// (physics2d_lanes.inc, sincos_lanes.inc) over Pack4, AVX2's four doubles,
// compiled for AVX2 in this file's region only and taken at run time when the
// CPU has AVX2 (LanePath, physics2d.h). The region is its own namespace and
// every header is included before it, so no inline function outside it is
// ever compiled for AVX2: a CPU without AVX2 runs none of this file's code.
//
// The bits are the baseline's: each AVX2 instruction used here is, element by
// element, the IEEE-754 operation of its SSE2 counterpart, and FMA is neither
// enabled nor contracted (-ffp-contract=off, docs/model.md 5.6).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "server/sim/math.h"
#include "server/sim/model.h"
#include "server/sim/physics2d.h"
#include "server/sim/simd2.h"

#if (defined(__x86_64__) || defined(__i386__)) && !defined(EVO_SIM_PORTABLE)
#define EVO_SIM_AVX2_LANES 1
#include <immintrin.h>
#endif

namespace evo::sim::lanes_avx2 {

#ifdef EVO_SIM_AVX2_LANES

bool Available() {
  static const bool avx2 = [] {
    __builtin_cpu_init();  // harmless when already run; needed before main
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return avx2;
}

}  // namespace evo::sim::lanes_avx2

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), \
                             apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2")
#endif

namespace evo::sim::lanes_avx2 {

// Four doubles in one AVX2 register (simd_pack.h's interface).
struct Pack4 {
  static constexpr int kWidth = 4;
  using V = __m256d;
  using I = __m256i;
  static V Load(const double* p) { return _mm256_load_pd(p); }  // 32-aligned
  static V LoadU(const double* p) { return _mm256_loadu_pd(p); }
  static void StoreU(double* p, V v) { _mm256_storeu_pd(p, v); }
  static V Set1(double v) { return _mm256_set1_pd(v); }
  static V Zero() { return _mm256_setzero_pd(); }
  static V Add(V a, V b) { return _mm256_add_pd(a, b); }
  static V Sub(V a, V b) { return _mm256_sub_pd(a, b); }
  static V Mul(V a, V b) { return _mm256_mul_pd(a, b); }
  static V Div(V a, V b) { return _mm256_div_pd(a, b); }
  static V Sqrt(V a) { return _mm256_sqrt_pd(a); }
  // The predicates of SSE2's cmpltpd, cmplepd and cmpeqpd.
  static V CmpLt(V a, V b) { return _mm256_cmp_pd(a, b, _CMP_LT_OS); }
  static V CmpLe(V a, V b) { return _mm256_cmp_pd(a, b, _CMP_LE_OS); }
  static V CmpEq(V a, V b) { return _mm256_cmp_pd(a, b, _CMP_EQ_OQ); }
  // vminpd / vmaxpd: a < b ? a : b and a > b ? a : b, as minpd / maxpd.
  static V Min(V a, V b) { return _mm256_min_pd(a, b); }
  static V Max(V a, V b) { return _mm256_max_pd(a, b); }
  static V And(V a, V b) { return _mm256_and_pd(a, b); }
  static V AndNot(V a, V b) { return _mm256_andnot_pd(a, b); }  // ~a & b
  static V Or(V a, V b) { return _mm256_or_pd(a, b); }
  static V Xor(V a, V b) { return _mm256_xor_pd(a, b); }
  static I AsInt(V v) { return _mm256_castpd_si256(v); }
  static V AsDouble(I v) { return _mm256_castsi256_pd(v); }
  static I Set1Int(int64_t v) { return _mm256_set1_epi64x(v); }
  static I ZeroInt() { return _mm256_setzero_si256(); }
  static I AddInt(I a, I b) { return _mm256_add_epi64(a, b); }
  static I SubInt(I a, I b) { return _mm256_sub_epi64(a, b); }
  static I AndInt(I a, I b) { return _mm256_and_si256(a, b); }
  template <int kBits>
  static I ShiftLeft(I v) {
    return _mm256_slli_epi64(v, kBits);
  }
};

using P = Pack4;
#include "server/sim/sincos_lanes.inc"
#include "server/sim/physics2d_lanes.inc"

void StepSomeLanes(const Model* const* models, State2* const* states,
                   int count) {
  StepLaneGroup(models, states, count);
}

}  // namespace evo::sim::lanes_avx2

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#else  // no AVX2 lanes in this build

bool Available() { return false; }

void StepSomeLanes(const Model* const*, State2* const*, int) {
  std::abort();  // unreachable: LanePathAvailable(kAvx2) is false
}

}  // namespace evo::sim::lanes_avx2

#endif

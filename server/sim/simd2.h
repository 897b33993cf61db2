// Two doubles side by side, for the lockstep lanes (physics2d.cc,
// sincos_lanes.h): SSE2 registers where the compiler targets SSE2 (the x86-64
// baseline), and otherwise, or with EVO_SIM_PORTABLE defined, a plain struct
// of two doubles. Each operation is, element by element, exactly one IEEE-754
// operation (or a bit operation) of its scalar counterpart, in both forms, so
// the two give the same bits: the golden hashes hold on any CPU, and
// tests/sim runs them through the portable form on x86 too
// (sim_portable_test).
//
// The names follow the SSE2 intrinsics they stand for (Add is _mm_add_pd,
// Min is _mm_min_pd, ...), with their exact semantics, including Min's and
// Max's treatment of NaN and signed zeros: Min(a, b) is a < b ? a : b and
// Max(a, b) is a > b ? a : b.
#ifndef EVO_SERVER_SIM_SIMD2_H_
#define EVO_SERVER_SIM_SIMD2_H_

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__SSE2__) && !defined(EVO_SIM_PORTABLE)
#include <emmintrin.h>
#define EVO_SIM_SIMD2_SSE2 1
#endif

namespace evo::sim::simd {

#ifdef EVO_SIM_SIMD2_SSE2

using F64x2 = __m128d;  // two doubles
using I64x2 = __m128i;  // two 64-bit integers

inline constexpr bool kSse2 = true;
inline F64x2 Load(const double* p) { return _mm_load_pd(p); }  // 16-aligned
inline F64x2 LoadU(const double* p) { return _mm_loadu_pd(p); }
inline void StoreU(double* p, F64x2 v) { _mm_storeu_pd(p, v); }
inline F64x2 Set1(double v) { return _mm_set1_pd(v); }
inline F64x2 Set(double hi, double lo) { return _mm_set_pd(hi, lo); }
inline F64x2 Zero() { return _mm_setzero_pd(); }
inline F64x2 Add(F64x2 a, F64x2 b) { return _mm_add_pd(a, b); }
inline F64x2 Sub(F64x2 a, F64x2 b) { return _mm_sub_pd(a, b); }
inline F64x2 Mul(F64x2 a, F64x2 b) { return _mm_mul_pd(a, b); }
inline F64x2 Div(F64x2 a, F64x2 b) { return _mm_div_pd(a, b); }
inline F64x2 Sqrt(F64x2 a) { return _mm_sqrt_pd(a); }
// Comparisons give all ones where true, all zeros where false (or unordered).
inline F64x2 CmpLt(F64x2 a, F64x2 b) { return _mm_cmplt_pd(a, b); }
inline F64x2 CmpLe(F64x2 a, F64x2 b) { return _mm_cmple_pd(a, b); }
inline F64x2 CmpEq(F64x2 a, F64x2 b) { return _mm_cmpeq_pd(a, b); }
inline F64x2 Min(F64x2 a, F64x2 b) { return _mm_min_pd(a, b); }
inline F64x2 Max(F64x2 a, F64x2 b) { return _mm_max_pd(a, b); }
inline F64x2 And(F64x2 a, F64x2 b) { return _mm_and_pd(a, b); }
inline F64x2 AndNot(F64x2 a, F64x2 b) { return _mm_andnot_pd(a, b); }
inline F64x2 Or(F64x2 a, F64x2 b) { return _mm_or_pd(a, b); }
inline F64x2 Xor(F64x2 a, F64x2 b) { return _mm_xor_pd(a, b); }
inline F64x2 Swap(F64x2 v) { return _mm_shuffle_pd(v, v, 1); }  // (v1, v0)
inline F64x2 High(F64x2 a, F64x2 b) { return _mm_unpackhi_pd(a, b); }
inline double Low(F64x2 v) { return _mm_cvtsd_f64(v); }
inline I64x2 AsInt(F64x2 v) { return _mm_castpd_si128(v); }
inline F64x2 AsDouble(I64x2 v) { return _mm_castsi128_pd(v); }
inline I64x2 Set1Int(int64_t v) { return _mm_set1_epi64x(v); }
inline I64x2 ZeroInt() { return _mm_setzero_si128(); }
inline I64x2 AddInt(I64x2 a, I64x2 b) { return _mm_add_epi64(a, b); }
inline I64x2 SubInt(I64x2 a, I64x2 b) { return _mm_sub_epi64(a, b); }
inline I64x2 AndInt(I64x2 a, I64x2 b) { return _mm_and_si128(a, b); }
template <int kBits>
inline I64x2 ShiftLeft(I64x2 v) {
  return _mm_slli_epi64(v, kBits);
}

#else  // the portable form

struct F64x2 {
  double v[2];
};
struct I64x2 {
  uint64_t v[2];
};

inline constexpr bool kSse2 = false;
namespace internal {
inline uint64_t Bits(double d) {
  uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}
inline double Double(uint64_t u) {
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
// A comparison's result: all ones for true, all zeros for false.
inline double Mask(bool b) { return Double(b ? ~uint64_t{0} : 0); }
template <typename Op>
inline F64x2 Each(F64x2 a, F64x2 b, Op op) {
  return {{op(a.v[0], b.v[0]), op(a.v[1], b.v[1])}};
}
template <typename Op>
inline F64x2 EachBits(F64x2 a, F64x2 b, Op op) {
  return {{Double(op(Bits(a.v[0]), Bits(b.v[0]))),
           Double(op(Bits(a.v[1]), Bits(b.v[1])))}};
}
}  // namespace internal

// Loads read the 16 bytes as they are (the lanes load bit masks too).
inline F64x2 LoadU(const double* p) {
  F64x2 r;
  std::memcpy(r.v, p, sizeof r.v);
  return r;
}
inline F64x2 Load(const double* p) { return LoadU(p); }
inline void StoreU(double* p, F64x2 v) { std::memcpy(p, v.v, sizeof v.v); }
inline F64x2 Set1(double v) { return {{v, v}}; }
inline F64x2 Set(double hi, double lo) { return {{lo, hi}}; }
inline F64x2 Zero() { return {{0.0, 0.0}}; }
inline F64x2 Add(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x + y; });
}
inline F64x2 Sub(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x - y; });
}
inline F64x2 Mul(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x * y; });
}
inline F64x2 Div(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x / y; });
}
inline F64x2 Sqrt(F64x2 a) { return {{std::sqrt(a.v[0]), std::sqrt(a.v[1])}}; }
inline F64x2 CmpLt(F64x2 a, F64x2 b) {
  return internal::Each(
      a, b, [](double x, double y) { return internal::Mask(x < y); });
}
inline F64x2 CmpLe(F64x2 a, F64x2 b) {
  return internal::Each(
      a, b, [](double x, double y) { return internal::Mask(x <= y); });
}
inline F64x2 CmpEq(F64x2 a, F64x2 b) {
  return internal::Each(
      a, b, [](double x, double y) { return internal::Mask(x == y); });
}
inline F64x2 Min(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x < y ? x : y; });
}
inline F64x2 Max(F64x2 a, F64x2 b) {
  return internal::Each(a, b, [](double x, double y) { return x > y ? x : y; });
}
inline F64x2 And(F64x2 a, F64x2 b) {
  return internal::EachBits(a, b, [](uint64_t x, uint64_t y) { return x & y; });
}
inline F64x2 AndNot(F64x2 a, F64x2 b) {
  return internal::EachBits(a, b,
                            [](uint64_t x, uint64_t y) { return ~x & y; });
}
inline F64x2 Or(F64x2 a, F64x2 b) {
  return internal::EachBits(a, b, [](uint64_t x, uint64_t y) { return x | y; });
}
inline F64x2 Xor(F64x2 a, F64x2 b) {
  return internal::EachBits(a, b, [](uint64_t x, uint64_t y) { return x ^ y; });
}
inline F64x2 Swap(F64x2 v) { return {{v.v[1], v.v[0]}}; }
inline F64x2 High(F64x2 a, F64x2 b) { return {{a.v[1], b.v[1]}}; }
inline double Low(F64x2 v) { return v.v[0]; }
inline I64x2 AsInt(F64x2 v) {
  return {{internal::Bits(v.v[0]), internal::Bits(v.v[1])}};
}
inline F64x2 AsDouble(I64x2 v) {
  return {{internal::Double(v.v[0]), internal::Double(v.v[1])}};
}
inline I64x2 Set1Int(int64_t v) {
  return {{static_cast<uint64_t>(v), static_cast<uint64_t>(v)}};
}
inline I64x2 ZeroInt() { return {{0, 0}}; }
inline I64x2 AddInt(I64x2 a, I64x2 b) {
  return {{a.v[0] + b.v[0], a.v[1] + b.v[1]}};
}
inline I64x2 SubInt(I64x2 a, I64x2 b) {
  return {{a.v[0] - b.v[0], a.v[1] - b.v[1]}};
}
inline I64x2 AndInt(I64x2 a, I64x2 b) {
  return {{a.v[0] & b.v[0], a.v[1] & b.v[1]}};
}
template <int kBits>
inline I64x2 ShiftLeft(I64x2 v) {
  return {{v.v[0] << kBits, v.v[1] << kBits}};
}

#endif

}  // namespace evo::sim::simd

#endif  // EVO_SERVER_SIM_SIMD2_H_

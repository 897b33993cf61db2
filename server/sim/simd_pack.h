// A pack of lanes: one vector register holding the same quantity of kWidth
// independent figures, for the lane code of physics2d_lanes.inc and
// sincos_lanes.inc, which are written once against this interface and compiled
// once per instruction set:
//   Pack2: two doubles, simd2.h (SSE2, or its portable form), the baseline;
//   Pack4: four doubles, AVX2 (physics2d_avx2.cc, chosen at run time).
// Every operation is, element by element, exactly one IEEE-754 operation (or a
// bit operation) of its scalar counterpart, with simd2.h's semantics (Min(a, b)
// is a < b ? a : b, Max(a, b) is a > b ? a : b), so every pack width gives
// the same bits. No multiply-add is ever fused (-ffp-contract=off, and no FMA
// target).
#ifndef EVO_SERVER_SIM_SIMD_PACK_H_
#define EVO_SERVER_SIM_SIMD_PACK_H_

#include <cstdint>

#include "server/sim/simd2.h"

namespace evo::sim {

struct Pack2 {
  static constexpr int kWidth = 2;
  using V = simd::F64x2;
  using I = simd::I64x2;
  static V Load(const double* p) { return simd::Load(p); }  // aligned
  static V LoadU(const double* p) { return simd::LoadU(p); }
  static void StoreU(double* p, V v) { simd::StoreU(p, v); }
  static V Set1(double v) { return simd::Set1(v); }
  static V Zero() { return simd::Zero(); }
  static V Add(V a, V b) { return simd::Add(a, b); }
  static V Sub(V a, V b) { return simd::Sub(a, b); }
  static V Mul(V a, V b) { return simd::Mul(a, b); }
  static V Div(V a, V b) { return simd::Div(a, b); }
  static V Sqrt(V a) { return simd::Sqrt(a); }
  static V CmpLt(V a, V b) { return simd::CmpLt(a, b); }
  static V CmpLe(V a, V b) { return simd::CmpLe(a, b); }
  static V CmpEq(V a, V b) { return simd::CmpEq(a, b); }
  static V Min(V a, V b) { return simd::Min(a, b); }
  static V Max(V a, V b) { return simd::Max(a, b); }
  static V And(V a, V b) { return simd::And(a, b); }
  static V AndNot(V a, V b) { return simd::AndNot(a, b); }
  static V Or(V a, V b) { return simd::Or(a, b); }
  static V Xor(V a, V b) { return simd::Xor(a, b); }
  static I AsInt(V v) { return simd::AsInt(v); }
  static V AsDouble(I v) { return simd::AsDouble(v); }
  static I Set1Int(int64_t v) { return simd::Set1Int(v); }
  static I ZeroInt() { return simd::ZeroInt(); }
  static I AddInt(I a, I b) { return simd::AddInt(a, b); }
  static I SubInt(I a, I b) { return simd::SubInt(a, b); }
  static I AndInt(I a, I b) { return simd::AndInt(a, b); }
  template <int kBits>
  static I ShiftLeft(I v) {
    return simd::ShiftLeft<kBits>(v);
  }
};

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SIMD_PACK_H_

#include "server/sim/physics2d.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>

#include "server/sim/simd2.h"
#include "server/sim/simd_pack.h"

namespace evo::sim {

// The lanes in the baseline instruction set: SSE2 pairs (or simd2.h's portable
// form).
namespace lanes_baseline {
using P = Pack2;
#include "server/sim/sincos_lanes.inc"
#include "server/sim/physics2d_lanes.inc"
}  // namespace lanes_baseline

// physics2d_avx2.cc: the same lanes four to a register (AVX2), or false when
// this build or CPU has none.
namespace lanes_avx2 {
bool Available();
void StepSomeLanes(const Model* const* models, State2* const* states,
                   int count);
}  // namespace lanes_avx2

namespace {

// The path StepLanes2 takes: the widest the CPU has unless forced.
std::atomic<LanePath>& ChosenLanePath() {
  static std::atomic<LanePath> path{lanes_avx2::Available() ? LanePath::kAvx2
                                                            : LanePath::kBaseline};
  return path;
}

}  // namespace

bool LanePathAvailable(LanePath path) {
  return path == LanePath::kBaseline || lanes_avx2::Available();
}

bool SetLanePath(LanePath path) {
  if (!LanePathAvailable(path)) return false;
  ChosenLanePath().store(path, std::memory_order_relaxed);
  return true;
}

LanePath CurrentLanePath() {
  return ChosenLanePath().load(std::memory_order_relaxed);
}

const char* LanePathName(LanePath path) {
  switch (path) {
    case LanePath::kBaseline:
      return simd::kSse2 ? "sse2" : "portable";
    case LanePath::kAvx2:
      return "avx2";
  }
  return "unknown";
}

void ComputeShape2(const Model& model, double t, Shape2* shape) {
  const Model* models[1] = {&model};
  Shape2* shapes[1] = {shape};
  double unused;
  lanes_baseline::ComputeShapeLanes<1>(models, &t, nullptr, shapes, &unused);
}

State2 InitialState2(const Model& model, double initial_angle) {
  State2 s{};
  s.step = 0;
  s.motor_advance = kMotorTicksPerStep;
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

void Step2(const Model& model, State2* s, StepReport* report) {
  const Model* models[1] = {&model};
  State2* states[1] = {s};
  StepReport* reports[1] = {report};
  lanes_baseline::StepLanes<1>(models, states,
                               report == nullptr ? nullptr : reports);
}

void StepLanes2(const Model* const* models, State2* const* states, int count) {
  if (count > 1 && CurrentLanePath() == LanePath::kAvx2) {
    return lanes_avx2::StepSomeLanes(models, states, count);
  }
  lanes_baseline::StepLaneGroup(models, states, count);
}

bool IsFinite(const State2& s) {
  return std::isfinite(s.c.x) && std::isfinite(s.c.y) && std::isfinite(s.v.x) &&
         std::isfinite(s.v.y) && std::isfinite(s.a) && std::isfinite(s.L);
}

}  // namespace evo::sim

#include "server/sim/evaluate.h"

#include <bit>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "server/sim/physics2d.h"
#include "server/sim/physics3d.h"
#include "server/sim/species.h"

namespace evo::sim {
namespace {

constexpr uint64_t kFnvPrime = 0x100000001b3ULL;

absl::Status NonFiniteError(const Model& model, int64_t step) {
  return absl::InternalError(
      absl::StrCat("the simulation produced a non-finite state at step ", step,
                   " (t = ", static_cast<double>(step) * model.dt, " s)"));
}

// Frame f of a trace is the state at step round(f * steps_per_second /
// frame_rate).
class FrameClock {
 public:
  FrameClock(const Model& model) : model_(model) {}
  int64_t NextFrameStep() const {
    return std::llround(static_cast<double>(frame_) *
                        model_.settings.steps_per_second /
                        model_.settings.frame_rate);
  }
  void Advance() { ++frame_; }

 private:
  const Model& model_;
  int64_t frame_ = 0;
};

MotionTrace StartTrace(const Model& model) {
  MotionTrace trace;
  trace.dims = model.dims;
  trace.node_count = model.node_count;
  trace.frame_rate = model.settings.frame_rate;
  for (int k = 0; k < model.limb_count; ++k) {
    trace.limbs.emplace_back(model.start_node[static_cast<size_t>(k)], k + 1);
  }
  const int64_t frames =
      static_cast<int64_t>(
          std::floor(model.step_count * model.dt * model.settings.frame_rate)) +
      1;
  trace.times.reserve(static_cast<size_t>(frames));
  trace.positions.reserve(
      static_cast<size_t>(frames * (model.node_count + 1) * model.dims));
  return trace;
}

void RecordFrame(const Model& model, const State2& s, MotionTrace* trace) {
  trace->times.push_back(static_cast<double>(s.step) * model.dt);
  for (int i = 0; i < model.node_count; ++i) {
    const Vec2 p = NodePosition(s, i);
    trace->positions.insert(trace->positions.end(), {p.x, p.y});
  }
  trace->positions.insert(trace->positions.end(), {s.c.x, s.c.y});
}

void RecordFrame(const Model& model, const State3& s, MotionTrace* trace) {
  trace->times.push_back(static_cast<double>(s.step) * model.dt);
  for (int i = 0; i < model.node_count; ++i) {
    const Vec3 p = NodePosition(s, i);
    trace->positions.insert(trace->positions.end(), {p.x, p.y, p.z});
  }
  trace->positions.insert(trace->positions.end(), {s.c.x, s.c.y, s.c.z});
}

// Per-dimension pieces of the evaluation loop.
struct Planar {
  using State = State2;
  static State Start(const Model& m) { return InitialState2(m); }
  static void Advance(const Model& m, State* s) { Step2(m, s); }
  static uint64_t Hash(uint64_t h, const State& s) {
    const double v[] = {s.c.x, s.c.y, s.v.x, s.v.y, s.a, s.L};
    return HashDoubles(h, v);
  }
  static double HeadHeight(const State& s) { return NodePosition(s, 0).y; }
  static double Forward(const State& s) { return s.c.x; }
  static double Distance(const State& start, const State& end) {
    return std::fabs(end.c.x - start.c.x);
  }
};

struct Spatial {
  using State = State3;
  static State Start(const Model& m) { return InitialState3(m); }
  static void Advance(const Model& m, State* s) { Step3(m, s); }
  static uint64_t Hash(uint64_t h, const State& s) {
    const double v[] = {s.c.x, s.c.y, s.c.z, s.v.x, s.v.y, s.v.z, s.q.w,
                        s.q.x, s.q.y, s.q.z, s.L.x, s.L.y, s.L.z};
    return HashDoubles(h, v);
  }
  static double HeadHeight(const State& s) { return NodePosition(s, 0).z; }
  static double Forward(const State& s) { return s.c.x; }
  static double Distance(const State& start, const State& end) {
    const double dx = end.c.x - start.c.x, dy = end.c.y - start.c.y;
    return Sqrt(dx * dx + dy * dy);
  }
};

template <typename Dim>
absl::StatusOr<Evaluation> Run(const Model& model,
                               const EvaluationOptions& options) {
  typename Dim::State s = Dim::Start(model);
  const typename Dim::State start = s;
  Evaluation result;
  std::optional<MotionTrace> trace;
  FrameClock clock(model);
  if (options.record_trace) {
    trace = StartTrace(model);
    RecordFrame(model, s, &*trace);
    clock.Advance();
  }
  int64_t next_frame = clock.NextFrameStep();
  uint64_t hash = kFnvOffsetBasis;
  double head_sum = 0.0;
  for (int64_t k = 0; k < model.step_count; ++k) {
    Dim::Advance(model, &s);
    if (!IsFinite(s)) return NonFiniteError(model, s.step);
    hash = Dim::Hash(hash, s);
    head_sum += Dim::HeadHeight(s);
    if (trace.has_value() && s.step == next_frame) {
      RecordFrame(model, s, &*trace);
      clock.Advance();
      next_frame = clock.NextFrameStep();
    }
  }
  result.displacement = Dim::Forward(s) - Dim::Forward(start);
  result.distance = Dim::Distance(start, s);
  result.head_height = head_sum / static_cast<double>(model.step_count);
  result.trace_hash = hash;
  result.steps = model.step_count;
  result.trace = std::move(trace);
  return result;
}

// FNV-1a over the six doubles of W planar states at once, lane-interleaved so
// that the W serial multiply chains overlap. Per lane, the same bytes in the
// same order as HashDoubles.
template <int W>
void HashStates(const State2* const* states, uint64_t* hashes) {
  static_assert(std::endian::native == std::endian::little,
                "the trace hash reads doubles' bytes in memory order");
  uint64_t h[W];
  double values[W][6];
  for (int l = 0; l < W; ++l) {
    const State2& s = *states[l];
    values[l][0] = s.c.x;
    values[l][1] = s.c.y;
    values[l][2] = s.v.x;
    values[l][3] = s.v.y;
    values[l][4] = s.a;
    values[l][5] = s.L;
    h[l] = hashes[l];
  }
  for (size_t byte = 0; byte < sizeof values[0]; ++byte) {
    for (int l = 0; l < W; ++l) {
      h[l] ^= reinterpret_cast<const unsigned char*>(values[l])[byte];
      h[l] *= kFnvPrime;
    }
  }
  for (int l = 0; l < W; ++l) hashes[l] = h[l];
}

// IsFinite(s), cheaper: x - x is +0 for every finite x and NaN for infinities
// and NaN, so the sum is +0 exactly when all six are finite.
inline bool AllFinite(const State2& s) {
  const double zero = (s.c.x - s.c.x) + (s.c.y - s.c.y) + (s.v.x - s.v.x) +
                      (s.v.y - s.v.y) + (s.a - s.a) + (s.L - s.L);
  return zero == 0.0;
}

// Runs W planar models with the same step count in lockstep. A lane that goes
// non-finite gets its error; it is then restarted and its results ignored, so
// the other lanes carry on untouched.
template <int W>
void RunLanes(const Model* const* models,
              std::vector<absl::StatusOr<Evaluation>>::iterator results) {
  State2 states[W];
  State2* lanes[W];
  uint64_t hashes[W];
  double head_sum[W];
  bool failed[W];
  for (int l = 0; l < W; ++l) {
    states[l] = InitialState2(*models[l]);
    lanes[l] = &states[l];
    hashes[l] = kFnvOffsetBasis;
    head_sum[l] = 0.0;
    failed[l] = false;
  }
  const int64_t steps = models[0]->step_count;
  for (int64_t k = 0; k < steps; ++k) {
    StepLanes2(models, lanes, W);
    for (int l = 0; l < W; ++l) {
      if (AllFinite(states[l])) continue;
      if (!failed[l]) results[l] = NonFiniteError(*models[l], states[l].step);
      failed[l] = true;
      states[l] = InitialState2(*models[l]);
    }
    HashStates<W>(lanes, hashes);
    for (int l = 0; l < W; ++l) head_sum[l] += NodePosition(states[l], 0).y;
  }
  for (int l = 0; l < W; ++l) {
    if (failed[l]) continue;
    Evaluation e;
    e.displacement = states[l].c.x;  // c.x starts at 0
    e.distance = std::fabs(states[l].c.x);
    e.head_height = head_sum[l] / static_cast<double>(steps);
    e.trace_hash = hashes[l];
    e.steps = steps;
    results[l] = std::move(e);
  }
}

void RunLaneGroup(const Model* const* models, int count,
                  std::vector<absl::StatusOr<Evaluation>>::iterator results) {
  switch (count) {
    case 1:
      return RunLanes<1>(models, results);
    case 2:
      return RunLanes<2>(models, results);
    case 3:
      return RunLanes<3>(models, results);
    case 4:
      return RunLanes<4>(models, results);
    case 5:
      return RunLanes<5>(models, results);
    case 6:
      return RunLanes<6>(models, results);
    case 7:
      return RunLanes<7>(models, results);
    default:
      return RunLanes<8>(models, results);
  }
}

}  // namespace

std::vector<absl::StatusOr<Evaluation>> EvaluateBatch(
    absl::Span<const Model* const> models, const EvaluationOptions& options) {
  std::vector<absl::StatusOr<Evaluation>> results(
      models.size(), absl::UnknownError("not run"));
  size_t i = 0;
  while (i < models.size()) {
    const Model& first = *models[i];
    if (first.dims != 2 || options.record_trace) {
      results[i] = Evaluate(first, options);
      ++i;
      continue;
    }
    // A lane group: consecutive planar models with the same step count.
    size_t end = i + 1;
    while (end < models.size() && end - i < static_cast<size_t>(kMaxLanes) &&
           models[end]->dims == 2 &&
           models[end]->step_count == first.step_count) {
      ++end;
    }
    RunLaneGroup(&models[i], static_cast<int>(end - i),
                 results.begin() + static_cast<std::ptrdiff_t>(i));
    i = end;
  }
  return results;
}

uint64_t HashDoubles(uint64_t hash, absl::Span<const double> values) {
  for (double value : values) {
    uint64_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    for (int byte = 0; byte < 8; ++byte) {
      hash ^= (bits >> (8 * byte)) & 0xffu;
      hash *= kFnvPrime;
    }
  }
  return hash;
}

absl::StatusOr<Evaluation> Evaluate(const Model& model,
                                    const EvaluationOptions& options) {
  if (model.dims == 3) return Run<Spatial>(model, options);
  if (options.record_trace) return Run<Planar>(model, options);
  // Without a trace, a planar evaluation is a batch of one.
  std::vector<absl::StatusOr<Evaluation>> result(1,
                                                 absl::UnknownError("not run"));
  const Model* models[1] = {&model};
  RunLanes<1>(models, result.begin());
  return std::move(result[0]);
}

absl::StatusOr<Evaluation> Evaluate(absl::string_view species,
                                    absl::Span<const double> genes,
                                    const Settings& settings,
                                    const EvaluationOptions& options) {
  absl::StatusOr<Phenotype> phenotype = Express(species, genes);
  if (!phenotype.ok()) return phenotype.status();
  absl::StatusOr<Model> model = Compile(*phenotype, settings);
  if (!model.ok()) return model.status();
  return Evaluate(*model, options);
}

}  // namespace evo::sim

#include "server/sim/evaluate.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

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

// Version 2's motor time tau = ticks * tick, in seconds (0 in version 1).
template <typename State>
double MotorTime(const Model& m, const State& s) {
  return static_cast<double>(s.motor_ticks) * m.motor_tick;
}

// The trace hash covers the state's physical doubles, and in version 2 the
// motor time after them (docs/model.md 5 and 7.4).
size_t HashedCount(const Model& m, size_t physical) {
  return m.settings.physics_version == 2 ? physical + 1 : physical;
}

// The standing height: the highest node's height at t = 0, m.
template <typename Dim>
double StandingHeight(const Model& m, const typename Dim::State& start) {
  double highest = 0.0;
  for (int i = 0; i < m.node_count; ++i)
    highest = std::max(highest, Dim::Height(start, i));
  return highest;
}

// The UPRIGHT_DISPLACEMENT bar: upright_fraction times the standing height
// (the highest node's height at t = 0); a fraction of 0 counts every step,
// even one whose head ends a hair below the ground.
template <typename Dim>
double UprightBar(const Model& m, const typename Dim::State& start) {
  if (m.settings.upright_fraction == 0.0) {
    return -std::numeric_limits<double>::infinity();
  }
  return m.settings.upright_fraction * StandingHeight<Dim>(m, start);
}

// FOLLOW_PATH's error (docs/model.md 5.8): the mean distance of node 0 from
// its target over the post-step states, in standing heights. With scale
// s = max(standing height, kMinPathScale) and the path's point p(u) at the
// time fraction u = k / N of post-step state k, the target is
//   o + s p(u),  o = (head(0) - s p(0)) horizontally, 0 vertically,
// so the path starts at the head and its heights are above the ground. Inert
// (and the error 0) for a model without a target path.
template <typename Dim>
class PathScore {
 public:
  void Begin(const Model& m, const typename Dim::State& start) {
    path_ = m.target_path.get();
    if (path_ == nullptr) return;
    steps_ = static_cast<double>(m.step_count);
    scale_ = std::max(StandingHeight<Dim>(m, start), kMinPathScale);
    double head[3] = {0.0, 0.0, 0.0};
    Dim::Head(start, head);
    const int up = path_->dims() - 1;
    for (int d = 0; d < up; ++d)
      origin_[d] = head[d] - scale_ * path_->Point(0, d);
    origin_[up] = 0.0;
  }
  void Add(const typename Dim::State& s) {
    if (path_ == nullptr) return;
    double p[3] = {0.0, 0.0, 0.0}, head[3] = {0.0, 0.0, 0.0};
    path_->At(static_cast<double>(s.step) / steps_, &segment_, p);
    Dim::Head(s, head);
    // |head - target|
    double squared = 0.0;
    for (int d = 0; d < path_->dims(); ++d) {
      const double delta = head[d] - (origin_[d] + scale_ * p[d]);
      squared += delta * delta;
    }
    sum_ += Sqrt(squared);
  }
  double Error() const {
    return path_ == nullptr ? 0.0 : sum_ / steps_ / scale_;
  }

 private:
  const CompiledPath* path_ = nullptr;
  double steps_ = 1.0, scale_ = 1.0, sum_ = 0.0;
  double origin_[3] = {0.0, 0.0, 0.0};
  int segment_ = 0;
};

// Per-dimension pieces of the evaluation loop.
// IsFinite(s), cheaper: x - x is +0 for every finite x and NaN for infinities
// and NaN, so the sum is +0 exactly when all six are finite.
inline bool AllFinite(const State2& s) {
  const double zero = (s.c.x - s.c.x) + (s.c.y - s.c.y) + (s.v.x - s.v.x) +
                      (s.v.y - s.v.y) + (s.a - s.a) + (s.L - s.L);
  return zero == 0.0;
}

struct Planar {
  using State = State2;
  static constexpr int kMaxLanes = evo::sim::kMaxLanes;
  // The trace hash's doubles: 6, and the motor time in version 2.
  static constexpr int kPhysical = 6;
  static State Start(const Model& m) { return InitialState2(m); }
  static void Advance(const Model& m, State* s, StepReport* r) {
    Step2(m, s, r);
  }
  static void AdvanceLanes(const Model* const* m, State* const* s, int n) {
    StepLanes2(m, s, n);
  }
  static void HashValues(const Model& m, const State& s, double* v) {
    v[0] = s.c.x;
    v[1] = s.c.y;
    v[2] = s.v.x;
    v[3] = s.v.y;
    v[4] = s.a;
    v[5] = s.L;
    v[6] = MotorTime(m, s);
  }
  static bool Finite(const State& s) { return AllFinite(s); }
  static double HeadHeight(const State& s) { return NodePosition(s, 0).y; }
  static void Head(const State& s, double* out) {
    const Vec2 p = NodePosition(s, 0);
    out[0] = p.x;
    out[1] = p.y;
  }
  static double Height(const State& s, int i) { return NodePosition(s, i).y; }
  static double Forward(const State& s) { return s.c.x; }
  static double Distance(const State& start, const State& end) {
    return std::fabs(end.c.x - start.c.x);
  }
};

struct Spatial {
  using State = State3;
  static constexpr int kMaxLanes = kMaxLanes3;
  static constexpr int kPhysical = 13;
  static State Start(const Model& m) { return InitialState3(m); }
  static void Advance(const Model& m, State* s, StepReport* r) {
    Step3(m, s, r);
  }
  static void AdvanceLanes(const Model* const* m, State* const* s, int n) {
    StepLanes3(m, s, n);
  }
  static void HashValues(const Model& m, const State& s, double* v) {
    const double values[kPhysical + 1] = {
        s.c.x, s.c.y, s.c.z, s.v.x, s.v.y, s.v.z, s.q.w,
        s.q.x, s.q.y, s.q.z, s.L.x, s.L.y, s.L.z, MotorTime(m, s)};
    std::copy(std::begin(values), std::end(values), v);
  }
  static bool Finite(const State& s) { return IsFinite(s); }
  static double HeadHeight(const State& s) { return NodePosition(s, 0).z; }
  static void Head(const State& s, double* out) {
    const Vec3 p = NodePosition(s, 0);
    out[0] = p.x;
    out[1] = p.y;
    out[2] = p.z;
  }
  static double Height(const State& s, int i) { return NodePosition(s, i).z; }
  static double Forward(const State& s) { return s.c.x; }
  static double Distance(const State& start, const State& end) {
    const double dx = end.c.x - start.c.x, dy = end.c.y - start.c.y;
    return Sqrt(dx * dx + dy * dy);
  }
};

// One step of a state's trace hash (docs/model.md 5): Dim's physical
// doubles, and the motor time after them in version 2.
template <typename Dim>
uint64_t HashState(const Model& m, uint64_t h, const typename Dim::State& s) {
  double v[Dim::kPhysical + 1];
  Dim::HashValues(m, s, v);
  return HashDoubles(h, absl::MakeConstSpan(v, HashedCount(m, Dim::kPhysical)));
}

// The motor clock's mean rate over the run: tau / t (1 in version 1).
template <typename State>
double ClockRate(const Model& m, const State& s) {
  if (m.settings.physics_version == 1 || s.step == 0) return 1.0;
  return static_cast<double>(s.motor_ticks) /
         (static_cast<double>(s.step) * kMotorTicksPerStep);
}

// Calls options.pause once every pause_every_steps calls of Tick().
class PauseCounter {
 public:
  explicit PauseCounter(const EvaluationOptions& options)
      : pause_(options.pause),
        every_(std::max(1, options.pause_every_steps)),
        left_(every_) {}
  void Tick() {
    if (pause_ == nullptr || --left_ > 0) return;
    left_ = every_;
    pause_();
  }

 private:
  void (*const pause_)();
  const int every_;
  int left_;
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
  double head_sum = 0.0, upright = 0.0;
  const double bar = UprightBar<Dim>(model, start);
  PathScore<Dim> path;
  path.Begin(model, start);
  PauseCounter pause(options);
  for (int64_t k = 0; k < model.step_count; ++k) {
    pause.Tick();
    const double before = Dim::Forward(s);
    Dim::Advance(model, &s, nullptr);
    if (!IsFinite(s)) return NonFiniteError(model, s.step);
    hash = HashState<Dim>(model, hash, s);
    const double head = Dim::HeadHeight(s);
    head_sum += head;
    path.Add(s);
    // Forward motion counts while the head is up: sum of dx over steps
    // with head >= bar.
    if (head >= bar) upright += Dim::Forward(s) - before;
    if (trace.has_value() && s.step == next_frame) {
      RecordFrame(model, s, &*trace);
      clock.Advance();
      next_frame = clock.NextFrameStep();
    }
  }
  result.displacement = Dim::Forward(s) - Dim::Forward(start);
  result.distance = Dim::Distance(start, s);
  result.head_height = head_sum / static_cast<double>(model.step_count);
  result.upright_displacement = upright;
  result.path_error = path.Error();
  result.motor_clock = ClockRate(model, s);
  result.trace_hash = hash;
  result.steps = model.step_count;
  result.trace = std::move(trace);
  return result;
}

// FNV-1a over the hashed doubles of W states at once (N of them: Dim's
// physical ones, and the motor time in version 2), lane-interleaved so that
// the W serial multiply chains overlap. Per lane, the same bytes in the same
// order as HashDoubles.
template <typename Dim, int W, int N>
void HashStates(const Model* const* models,
                const typename Dim::State* const* states, uint64_t* hashes) {
  static_assert(std::endian::native == std::endian::little,
                "the trace hash reads doubles' bytes in memory order");
  uint64_t h[W];
  double values[W][Dim::kPhysical + 1];
  for (int l = 0; l < W; ++l) {
    Dim::HashValues(*models[l], *states[l], values[l]);
    h[l] = hashes[l];
  }
  for (size_t byte = 0; byte < N * sizeof(double); ++byte) {
    for (int l = 0; l < W; ++l) {
      h[l] ^= reinterpret_cast<const unsigned char*>(values[l])[byte];
      h[l] *= kFnvPrime;
    }
  }
  for (int l = 0; l < W; ++l) hashes[l] = h[l];
}

// Runs W models of one dimension with the same step count and physics
// version in lockstep (Dim::AdvanceLanes). A lane that goes non-finite gets
// its error; it is then restarted and its results ignored, so the other lanes
// carry on untouched. Each lane's results are Run's, bit for bit.
template <typename Dim, int W>
void RunLanes(const Model* const* models, const EvaluationOptions& options,
              std::vector<absl::StatusOr<Evaluation>>::iterator results) {
  using State = typename Dim::State;
  State states[W];
  State* lanes[W];
  State starts[W];
  uint64_t hashes[W];
  double head_sum[W], upright[W], bar[W];
  PathScore<Dim> paths[W];
  bool any_path = false;
  bool failed[W];
  for (int l = 0; l < W; ++l) {
    states[l] = Dim::Start(*models[l]);
    starts[l] = states[l];
    lanes[l] = &states[l];
    hashes[l] = kFnvOffsetBasis;
    head_sum[l] = upright[l] = 0.0;
    bar[l] = UprightBar<Dim>(*models[l], states[l]);
    paths[l].Begin(*models[l], states[l]);
    any_path = any_path || models[l]->target_path != nullptr;
    failed[l] = false;
  }
  const bool v2 = models[0]->settings.physics_version == 2;
  const int64_t steps = models[0]->step_count;
  PauseCounter pause(options);
  for (int64_t k = 0; k < steps; ++k) {
    pause.Tick();
    double before[W];
    for (int l = 0; l < W; ++l) before[l] = Dim::Forward(states[l]);
    Dim::AdvanceLanes(models, lanes, W);
    for (int l = 0; l < W; ++l) {
      if (Dim::Finite(states[l])) continue;
      if (!failed[l]) results[l] = NonFiniteError(*models[l], states[l].step);
      failed[l] = true;
      states[l] = Dim::Start(*models[l]);
    }
    if (v2) {
      HashStates<Dim, W, Dim::kPhysical + 1>(models, lanes, hashes);
    } else {
      HashStates<Dim, W, Dim::kPhysical>(models, lanes, hashes);
    }
    for (int l = 0; l < W; ++l) {
      const double head = Dim::HeadHeight(states[l]);
      head_sum[l] += head;
      if (head >= bar[l]) upright[l] += Dim::Forward(states[l]) - before[l];
    }
    if (any_path) {
      for (int l = 0; l < W; ++l) paths[l].Add(states[l]);
    }
  }
  for (int l = 0; l < W; ++l) {
    if (failed[l]) continue;
    Evaluation e;
    e.displacement = Dim::Forward(states[l]) - Dim::Forward(starts[l]);
    e.distance = Dim::Distance(starts[l], states[l]);
    e.head_height = head_sum[l] / static_cast<double>(steps);
    e.upright_displacement = upright[l];
    e.path_error = paths[l].Error();
    e.motor_clock = ClockRate(*models[l], states[l]);
    e.trace_hash = hashes[l];
    e.steps = steps;
    results[l] = std::move(e);
  }
}

template <typename Dim>
void RunLaneGroup(const Model* const* models, int count,
                  const EvaluationOptions& options,
                  std::vector<absl::StatusOr<Evaluation>>::iterator results) {
  static_assert(Dim::kMaxLanes == 8, "one case per lane count");
  switch (count) {
    case 1:
      return RunLanes<Dim, 1>(models, options, results);
    case 2:
      return RunLanes<Dim, 2>(models, options, results);
    case 3:
      return RunLanes<Dim, 3>(models, options, results);
    case 4:
      return RunLanes<Dim, 4>(models, options, results);
    case 5:
      return RunLanes<Dim, 5>(models, options, results);
    case 6:
      return RunLanes<Dim, 6>(models, options, results);
    case 7:
      return RunLanes<Dim, 7>(models, options, results);
    default:
      return RunLanes<Dim, 8>(models, options, results);
  }
}

// AnalyzeGait's loop: Run's motion (the same steps, so the same hash), with
// every step's report folded into the statistics.
template <typename Dim>
absl::StatusOr<GaitReport> Analyze(const Model& model) {
  typename Dim::State s = Dim::Start(model);
  const typename Dim::State start = s;
  GaitReport g;
  const double bar = UprightBar<Dim>(model, start);
  PathScore<Dim> path;
  path.Begin(model, start);
  g.standing_height = StandingHeight<Dim>(model, start);
  const int64_t window = std::max<int64_t>(1, model.settings.steps_per_second / 2);
  std::vector<double> forward;
  forward.reserve(static_cast<size_t>(model.step_count) + 1);
  forward.push_back(Dim::Forward(s));
  uint64_t hash = kFnvOffsetBasis;
  double head_sum = 0.0, upright = 0.0;
  int64_t airborne = 0, slow = 0;
  // One step may gain this much more than the muscles' work (rounding).
  const double tolerance =
      1e-9 * model.total_mass * model.settings.gravity * 1.0;
  for (int64_t k = 0; k < model.step_count; ++k) {
    StepReport r;
    Dim::Advance(model, &s, &r);
    if (!IsFinite(s)) return NonFiniteError(model, s.step);
    hash = HashState<Dim>(model, hash, s);
    const double head = Dim::HeadHeight(s);
    head_sum += head;
    path.Add(s);
    forward.push_back(Dim::Forward(s));
    if (head >= bar) upright += forward[forward.size() - 1] - forward[forward.size() - 2];
    if (r.contacts == 0) ++airborne;
    if (r.motor_ticks < kMotorTicksPerStep) ++slow;
    g.ground_energy_gain += std::max(0.0, r.ground_energy);
    g.muscle_work += std::max(0.0, r.muscle_work);
    const double excess = r.ground_energy - std::max(0.0, r.muscle_work);
    if (excess > tolerance) {
      ++g.excess_steps;
      g.largest_excess = std::max(g.largest_excess, excess);
    }
    g.deepest = std::max(g.deepest, r.deepest);
  }
  const double steps = static_cast<double>(model.step_count);
  Evaluation& e = g.evaluation;
  e.displacement = Dim::Forward(s) - Dim::Forward(start);
  e.distance = Dim::Distance(start, s);
  e.head_height = head_sum / steps;
  e.upright_displacement = upright;
  e.path_error = path.Error();
  e.motor_clock = ClockRate(model, s);
  e.trace_hash = hash;
  e.steps = model.step_count;
  g.airborne_fraction = static_cast<double>(airborne) / steps;
  g.yielded_fraction = static_cast<double>(slow) / steps;
  const double duration = steps * model.dt;
  g.mean_speed = std::fabs(e.displacement) / duration;
  for (size_t k = static_cast<size_t>(window); k < forward.size(); ++k) {
    const double dx = forward[k] - forward[k - static_cast<size_t>(window)];
    g.peak_speed = std::max(
        g.peak_speed, std::fabs(dx) / (static_cast<double>(window) * model.dt));
  }
  if (g.peak_speed == 0.0) g.peak_speed = g.mean_speed;
  g.froude = g.standing_height > 0.0
                 ? g.mean_speed * g.mean_speed /
                       (model.settings.gravity * g.standing_height)
                 : 0.0;
  return g;
}

}  // namespace

absl::StatusOr<GaitReport> AnalyzeGait(const Model& model) {
  if (model.dims == 3) return Analyze<Spatial>(model);
  return Analyze<Planar>(model);
}

std::vector<absl::StatusOr<Evaluation>> EvaluateBatch(
    absl::Span<const Model* const> models, const EvaluationOptions& options) {
  std::vector<absl::StatusOr<Evaluation>> results(
      models.size(), absl::UnknownError("not run"));
  size_t i = 0;
  while (i < models.size()) {
    const Model& first = *models[i];
    if (options.record_trace) {
      results[i] = Evaluate(first, options);
      ++i;
      continue;
    }
    // A lane group: consecutive models of one dimension with the same step
    // count and physics version.
    const size_t most = static_cast<size_t>(
        first.dims == 2 ? Planar::kMaxLanes : Spatial::kMaxLanes);
    size_t end = i + 1;
    while (end < models.size() && end - i < most &&
           models[end]->dims == first.dims &&
           models[end]->step_count == first.step_count &&
           models[end]->settings.physics_version ==
               first.settings.physics_version) {
      ++end;
    }
    const auto group_results = results.begin() + static_cast<std::ptrdiff_t>(i);
    if (first.dims == 2) {
      RunLaneGroup<Planar>(&models[i], static_cast<int>(end - i), options,
                           group_results);
    } else {
      RunLaneGroup<Spatial>(&models[i], static_cast<int>(end - i), options,
                            group_results);
    }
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
  if (options.record_trace) {
    if (model.dims == 3) return Run<Spatial>(model, options);
    return Run<Planar>(model, options);
  }
  // Without a trace, an evaluation is a batch of one.
  std::vector<absl::StatusOr<Evaluation>> result(1,
                                                 absl::UnknownError("not run"));
  const Model* models[1] = {&model};
  if (model.dims == 3) {
    RunLanes<Spatial, 1>(models, options, result.begin());
  } else {
    RunLanes<Planar, 1>(models, options, result.begin());
  }
  return std::move(result[0]);
}

absl::StatusOr<Evaluation> Evaluate(absl::string_view species,
                                    absl::Span<const double> genes,
                                    const Settings& settings,
                                    const EvaluationOptions& options) {
  return Evaluate(species, genes, settings, TargetPath{}, options);
}

absl::StatusOr<Evaluation> Evaluate(absl::string_view species,
                                    absl::Span<const double> genes,
                                    const Settings& settings,
                                    const TargetPath& path,
                                    const EvaluationOptions& options) {
  absl::StatusOr<Phenotype> phenotype = Express(species, genes);
  if (!phenotype.ok()) return phenotype.status();
  absl::StatusOr<Model> model = Compile(*phenotype, settings);
  if (!model.ok()) return model.status();
  if (!path.empty()) {
    absl::StatusOr<std::shared_ptr<const CompiledPath>> compiled =
        CompiledPath::Compile(path, model->dims);
    if (!compiled.ok()) return compiled.status();
    model->target_path = *std::move(compiled);
  }
  return Evaluate(*model, options);
}

}  // namespace evo::sim

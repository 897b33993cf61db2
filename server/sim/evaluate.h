// One evaluation (docs/model.md section 5): simulate a figure for the settings'
// duration and report its fitness metrics, its trace hash and, optionally, its
// motion trace.
//
// Deterministic: the same build, genome and settings give bit-identical results
// on any thread and after any restart. Thread-safe: concurrent calls share
// nothing.
#ifndef EVO_SERVER_SIM_EVALUATE_H_
#define EVO_SERVER_SIM_EVALUATE_H_

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "server/sim/model.h"
#include "server/sim/settings.h"

namespace evo::sim {

// Positions of a figure sampled over time, enough for a thin client to draw it.
struct MotionTrace {
  int dims = 2;  // coordinates per point: (x, y) with y up, or (x, y, z), z up
  int node_count =
      0;  // points per frame are node_count nodes, then the centre of mass
  std::vector<std::pair<int, int>> limbs;  // node index pairs, one per limb
  double frame_rate = 0;                   // requested frames per second
  std::vector<double> times;               // seconds, one per frame, from 0
  // Frame-major: frame f, point p, coordinate d at
  // positions[(f * (node_count + 1) + p) * dims + d]. Metres.
  std::vector<double> positions;

  int frame_count() const { return static_cast<int>(times.size()); }
};

struct EvaluationOptions {
  bool record_trace = false;
  // A pause point for the caller's scheduling, or null: called between steps,
  // once every `pause_every_steps` steps of a run (of a lane group's lockstep
  // steps in EvaluateBatch). It must not touch the evaluation, which never
  // depends on it: the same results with or without. evod yields the CPU
  // there, so that a long evaluation lets a waiting request run within a
  // fraction of a millisecond rather than at the kernel's next tick.
  void (*pause)() = nullptr;
  int pause_every_steps = 256;  // >= 1
};

struct Evaluation {
  double displacement = 0;  // c.x(end) - c.x(start), m: the default fitness
  double distance = 0;      // horizontal distance of c from its start, m
  double head_height = 0;  // mean height of node 0 over the post-step states, m
  // The sum of c.x's steps taken while node 0 was at least upright_fraction
  // of the standing height above the ground, m (docs/model.md 5).
  double upright_displacement = 0;
  // With the model's target path (FOLLOW_PATH, docs/model.md 5.8): the mean
  // distance of node 0 from where the path puts it, over the post-step
  // states, in standing heights (>= 0; 0 is a perfect follow). 0 without a
  // path. Changes no motion and no trace hash.
  double path_error = 0;
  // Version 2: the motor clock's mean rate, motor time / time, in (0, 1];
  // 1 in version 1 (docs/model.md 7).
  double motor_clock = 1;
  uint64_t trace_hash = 0;  // FNV-1a 64 over every post-step state (docs/model.md 5)
  int64_t steps = 0;        // steps simulated
  std::optional<MotionTrace> trace;  // when EvaluationOptions::record_trace
};

// FNV-1a 64-bit over the 8 little-endian bytes of each double, in order.
inline constexpr uint64_t kFnvOffsetBasis = 0xcbf29ce484222325ULL;
uint64_t HashDoubles(uint64_t hash, absl::Span<const double> values);

// Evaluates a compiled model. INTERNAL if the simulation produced a non-finite
// value (the message says at which step); never returns a non-finite metric.
absl::StatusOr<Evaluation> Evaluate(const Model& model,
                                    const EvaluationOptions& options = {});

// Evaluates many models; element i of the result is exactly what
// Evaluate(*models[i], options) returns, bit for bit. Planar models without a
// trace run kMaxLanes at a time in lockstep, which is faster per model (the CPU
// overlaps the lanes' serial chains). Preconditions: every pointer is non-null.
// Thread-safe like Evaluate.
std::vector<absl::StatusOr<Evaluation>> EvaluateBatch(
    absl::Span<const Model* const> models,
    const EvaluationOptions& options = {});

// A run's gait statistics and energy audit, for judging what a physics
// version lets evolution breed (docs/model.md 7.5; scripts/gaits prints them).
struct GaitReport {
  Evaluation evaluation;           // exactly Evaluate's (without a trace)
  double standing_height = 0;      // h: the highest node at t = 0, m
  double airborne_fraction = 0;    // steps in which no node met the ground
  double mean_speed = 0;           // |displacement| / duration, m/s
  double peak_speed = 0;           // fastest |dx| / 0.5 s over any 0.5 s, m/s
  double froude = 0;               // mean_speed^2 / (g h)
  double ground_energy_gain = 0;   // J: sum of max(0, StepReport::ground_energy)
  double muscle_work = 0;          // J: sum of max(0, StepReport::muscle_work)
  // Steps in which the ground gave more than the muscles' work (beyond 1e-9
  // M g J of rounding), and the largest such excess, J.
  int64_t excess_steps = 0;
  double largest_excess = 0;
  double deepest = 0;           // m: deepest a node ended a step below ground
  double yielded_fraction = 0;  // steps in which the motor clock ran slow
};

// Evaluates with a report from every step (slower than Evaluate). INTERNAL on
// a non-finite state.
absl::StatusOr<GaitReport> AnalyzeGait(const Model& model);

// Validates everything (species, genes, settings), expresses, compiles and
// evaluates. INVALID_ARGUMENT naming the bad field for bad input.
absl::StatusOr<Evaluation> Evaluate(absl::string_view species,
                                    absl::Span<const double> genes,
                                    const Settings& settings,
                                    const EvaluationOptions& options = {});

// The same, scored against `path` too (Evaluation::path_error; an empty path
// is none). INVALID_ARGUMENT naming "points..." or "times..." for a bad path.
absl::StatusOr<Evaluation> Evaluate(absl::string_view species,
                                    absl::Span<const double> genes,
                                    const Settings& settings,
                                    const TargetPath& path,
                                    const EvaluationOptions& options = {});

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_EVALUATE_H_

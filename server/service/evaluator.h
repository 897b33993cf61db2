// Where evaluations run. An interface so that a fleet of stateless remote
// evaluators (BatchEvaluate behind gRPC load balancing) can replace the
// in-process one.
#ifndef EVO_SERVER_SERVICE_EVALUATOR_H_
#define EVO_SERVER_SERVICE_EVALUATOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/sim/evaluate.h"
#include "server/sim/path.h"
#include "server/sim/settings.h"

namespace evo::service {

struct EvaluationRequest {
  std::string species;
  std::vector<double> genes;
  sim::Settings settings;
  // FOLLOW_PATH: the path to score node 0 against (Evaluation::path_error),
  // compiled for the species' dims; null otherwise. Shared by a population's
  // requests.
  std::shared_ptr<const sim::CompiledPath> target_path = nullptr;
};

// What an evaluator that sends its work elsewhere reports of its fleet.
struct FleetStatus {
  bool ready = false;  // some evaluator is connected and serving now
  int64_t batches = 0;
  int64_t retries = 0;
  int64_t failed_attempts = 0;
};

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  // One result per request, in order; a bad request gets its own error.
  // UNAVAILABLE means "not evaluated", not the genome's fault (the evaluator
  // was cancelled): the engine leaves that genome pending. Every other result
  // is the genome's outcome, exactly what sim::Evaluate gives.
  // Thread-safe: the engine calls it from every worker at once.
  virtual std::vector<absl::StatusOr<sim::Evaluation>> EvaluateBatch(
      const std::vector<EvaluationRequest>& requests) = 0;
  // Makes calls in flight, and every later one, return soon, UNAVAILABLE
  // for whatever they have not evaluated (the engine's Stop calls it, so that
  // evaluations waiting on a lost fleet do not hold the shutdown). An
  // evaluator that always returns promptly need not override it.
  virtual void Cancel() {}
  // The fleet's status for an evaluator that has one; nothing for one that
  // evaluates in process. Thread-safe.
  virtual std::optional<FleetStatus> Fleet() const { return std::nullopt; }
};

// The options every evaluation in evod runs with: a pause point that yields
// the CPU (sched_yield) every 256 steps, a fraction of a millisecond. A
// running thread is otherwise preempted for a woken one only at the kernel's
// next tick (up to 4 ms here, whatever the two threads' priorities), and every
// request waiting for a core would wait that long behind an evaluation.
sim::EvaluationOptions YieldingEvaluationOptions(bool record_trace = false);

// Evaluates on the calling thread with sim::EvaluateBatch (planar and spatial
// figures in lockstep lanes), yielding the CPU as YieldingEvaluationOptions
// does.
class LocalEvaluator : public Evaluator {
 public:
  std::vector<absl::StatusOr<sim::Evaluation>> EvaluateBatch(
      const std::vector<EvaluationRequest>& requests) override;
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_EVALUATOR_H_

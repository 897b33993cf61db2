// Where evaluations run. An interface so that a fleet of stateless remote
// evaluators (BatchEvaluate behind gRPC load balancing) can replace the
// in-process one.
#ifndef EVO_SERVER_SERVICE_EVALUATOR_H_
#define EVO_SERVER_SERVICE_EVALUATOR_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/sim/evaluate.h"
#include "server/sim/settings.h"

namespace evo::service {

struct EvaluationRequest {
  std::string species;
  std::vector<double> genes;
  sim::Settings settings;
};

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  // One result per request, in order; a bad request gets its own error.
  // Thread-safe: the engine calls it from every worker at once.
  virtual std::vector<absl::StatusOr<sim::Evaluation>> EvaluateBatch(
      const std::vector<EvaluationRequest>& requests) = 0;
};

// Evaluates on the calling thread with sim::EvaluateBatch (planar figures in
// lockstep lanes).
class LocalEvaluator : public Evaluator {
 public:
  std::vector<absl::StatusOr<sim::Evaluation>> EvaluateBatch(
      const std::vector<EvaluationRequest>& requests) override;
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_EVALUATOR_H_

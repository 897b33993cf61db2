#include "server/service/evaluator.h"

#include <sched.h>

#include <optional>

#include "server/sim/model.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

void YieldCpu() { sched_yield(); }

}  // namespace

sim::EvaluationOptions YieldingEvaluationOptions(bool record_trace) {
  sim::EvaluationOptions options;
  options.record_trace = record_trace;
  options.pause = &YieldCpu;
  options.pause_every_steps = 256;
  return options;
}

std::vector<absl::StatusOr<sim::Evaluation>> LocalEvaluator::EvaluateBatch(
    const std::vector<EvaluationRequest>& requests) {
  std::vector<absl::StatusOr<sim::Evaluation>> results(
      requests.size(), absl::UnknownError("not evaluated"));
  std::vector<sim::Model> models;
  std::vector<size_t> slots;  // models[j] answers requests[slots[j]]
  models.reserve(requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    absl::StatusOr<sim::Phenotype> phenotype =
        sim::Express(requests[i].species, requests[i].genes);
    absl::StatusOr<sim::Model> model =
        phenotype.ok() ? sim::Compile(*phenotype, requests[i].settings)
                       : absl::StatusOr<sim::Model>(phenotype.status());
    if (!model.ok()) {
      results[i] = model.status();
      continue;
    }
    model->target_path = requests[i].target_path;
    models.push_back(*std::move(model));
    slots.push_back(i);
  }
  std::vector<const sim::Model*> pointers;
  for (const sim::Model& m : models) pointers.push_back(&m);
  std::vector<absl::StatusOr<sim::Evaluation>> evaluated =
      sim::EvaluateBatch(pointers, YieldingEvaluationOptions());
  for (size_t j = 0; j < evaluated.size(); ++j)
    results[slots[j]] = std::move(evaluated[j]);
  return results;
}

}  // namespace evo::service

// evod --evaluators TARGET: the engine's batches evaluated by a fleet of
// stateless `evod evaluator`s (evaluator_service.h) through BatchEvaluate,
// instead of on the coordinator's own cores.
//
// - One gRPC channel to TARGET, any gRPC name
// ("ipv4:127.0.0.1:P1,127.0.0.1:P2",
//   "dns:///evaluators.evo.svc:50052"), with gRPC's round_robin policy and
//   client-side health checking: each batch goes to the next evaluator that is
//   connected and reports SERVING.
// - A hung evaluator (its connection open, nothing answered) is found by
//   HTTP/2 keepalive pings within a few seconds and left out likewise.
// - Each batch is one BatchEvaluate stream with a deadline that grows with the
//   steps it simulates. A failed attempt (an evaluator killed, slow past the
//   deadline, refusing, or answering something implausible) is retried at
//   once, and then with a growing pause, for the requests not yet answered;
//   round_robin sends each attempt to the next evaluator. It is retried until
//   it succeeds or Cancel() is called: a lost fleet stalls the run, it never
//   turns into failed genomes. Cancel() answers what is left UNAVAILABLE,
//   which the engine leaves pending (evaluator.h).
// - Evaluation is deterministic, so an answer is the same whichever evaluator
//   gives it and however often a batch is retried; an outcome is recorded
//   once, by the engine, after EvaluateBatch returns. A per-request
//   INTERNAL (the simulation diverged) is the genome's outcome, as locally;
//   any other per-request error (a refusal, a settings error of a mismatched
//   build) is the fleet's and is retried.
//
// Thread-safe: the engine's workers call EvaluateBatch at once, each keeping
// one batch in flight.
#ifndef EVO_SERVER_SERVICE_REMOTE_EVALUATOR_H_
#define EVO_SERVER_SERVICE_REMOTE_EVALUATOR_H_

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "evo/v1/evo.grpc.pb.h"
#include "server/service/evaluator.h"

namespace evo::service {

struct RemoteEvaluatorOptions {
  std::string target;  // a gRPC target naming the evaluators
  std::string token;   // sent as "authorization: Bearer TOKEN"; "" for none
  // PEM roots to check the evaluators' TLS certificates against; "" means
  // plaintext.
  std::string root_certificates;
  // An attempt's deadline: base_deadline, plus deadline_per_step for each
  // step the batch simulates (walker2d takes about 0.1 us a step per core,
  // morph3d about 1.5 us).
  absl::Duration base_deadline = absl::Seconds(5);
  absl::Duration deadline_per_step = absl::Microseconds(20);
  // The pause before the third attempt, doubled up to max_backoff (the second
  // is sent at once, to another evaluator).
  absl::Duration first_backoff = absl::Milliseconds(50);
  absl::Duration max_backoff = absl::Seconds(2);
};

struct RemoteEvaluatorStats {
  int64_t batches = 0;      // EvaluateBatch calls answered in full
  int64_t evaluations = 0;  // requests answered by an evaluator
  int64_t retries = 0;      // attempts after a failed one
  // Failed attempts, by the gRPC status code they failed with.
  std::map<grpc::StatusCode, int64_t> failures;
};

class RemoteEvaluator : public Evaluator {
 public:
  // INVALID_ARGUMENT when the target is empty. The channel connects lazily:
  // evaluators may start after the coordinator.
  static absl::StatusOr<std::unique_ptr<RemoteEvaluator>> Create(
      RemoteEvaluatorOptions options);

  std::vector<absl::StatusOr<sim::Evaluation>> EvaluateBatch(
      const std::vector<EvaluationRequest>& requests) override;
  void Cancel() override;
  std::optional<FleetStatus> Fleet() const override;

  // Waits up to `timeout` for some evaluator to be ready; whether one is.
  bool WaitForEvaluator(absl::Duration timeout);
  RemoteEvaluatorStats Stats() const;

 private:
  explicit RemoteEvaluator(RemoteEvaluatorOptions options);
  struct Batch;
  // One BatchEvaluate stream for the batch's unanswered requests; answers
  // what it can. OK when every one is answered.
  grpc::Status Attempt(Batch* batch);
  // Sleeps `pause` unless cancelled first; false when cancelled.
  bool PauseUnlessCancelled(absl::Duration pause);
  void NoteAttempt(const grpc::Status& status);

  const RemoteEvaluatorOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Evo::Stub> stub_;

  mutable absl::Mutex mu_;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  std::set<grpc::ClientContext*> in_flight_ ABSL_GUARDED_BY(mu_);
  RemoteEvaluatorStats stats_ ABSL_GUARDED_BY(mu_);
  // Failed attempts not yet logged, and when the last line was.
  int64_t unlogged_failures_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_log_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_REMOTE_EVALUATOR_H_

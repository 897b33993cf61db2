// The service of `evod evaluator`: a stateless member of an evaluator fleet
// that coordinators (evod --evaluators TARGET) send their batches to.
//
// It serves evo.v1.Evo's BatchEvaluate only; every other method is
// UNIMPLEMENTED. BatchEvaluate is EvoService's own (the same validation,
// lanes, per-request errors and stream re-checks), over no store and no
// engine, so an evaluator answers exactly what the coordinator's own workers
// would. Callers are checked against one shared token
// (ServiceOptions::shared_token_sha256) unless require_auth is off.
//
// Thread-safe.
#ifndef EVO_SERVER_SERVICE_EVALUATOR_SERVICE_H_
#define EVO_SERVER_SERVICE_EVALUATOR_SERVICE_H_

#include <utility>

#include "evo/v1/evo.grpc.pb.h"
#include "server/service/evo_service.h"

namespace evo::service {

class EvaluatorService final : public v1::Evo::Service {
 public:
  // `options.shared_token_sha256` must be set unless `options.require_auth`
  // is off.
  // (Without either, every call is refused with INTERNAL: there is no store
  // of users to check tokens against.)
  explicit EvaluatorService(ServiceOptions options)
      : checkable_(!options.require_auth ||
                   !options.shared_token_sha256.empty()),
        inner_(/*store=*/nullptr, /*engine=*/nullptr, std::move(options)) {}

  grpc::Status BatchEvaluate(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
          stream) override {
    if (!checkable_) {
      return grpc::Status(grpc::StatusCode::INTERNAL,
                          "this evaluator has no token to check callers "
                          "against");
    }
    return inner_.BatchEvaluate(context, stream);
  }

 private:
  const bool checkable_;
  EvoService inner_;  // only its BatchEvaluate is called
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_EVALUATOR_SERVICE_H_

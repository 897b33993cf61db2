// evod's Prometheus metrics (evod --metrics HOST:PORT), served as text at
// http://HOST:PORT/metrics for a Prometheus server to scrape:
//
//   evod_rpc_requests_total{method, code}    counter: calls ended, by status
//   evod_rpc_duration_seconds{method}        histogram: call durations
//   evod_queue_depth                         gauge: genomes pending or running
//   evod_workers, evod_busy_workers          gauges
//   evod_evaluations_total{species}          counter: population genomes
//                                            evaluated (rate() gives them a
//                                            second)
//   evod_store_transactions_total            counter: write transactions
//   evod_store_transaction_seconds           histogram: BEGIN to COMMIT
//   evod_store_wal_frames                    gauge: WAL frames after the last
//                                            commit (checkpoint lag)
//   evod_database_bytes                      gauge
//   evod_evaluator_batches_total             counter: batches the evaluator
//                                            fleet answered (--evaluators)
//   evod_evaluator_retries_total             counter: attempts sent again
//   evod_evaluator_failures_total{code}      counter: failed attempts
//
// Each group appears when its source is given (MetricsSources): `evod
// evaluator` has no engine, store or fleet, only the RPC figures.
// The RPC figures are counted as calls end (Observe, from CallLog's
// observer); the rest is read from the engine, the store and the fleet at
// each scrape.
// `method` is a method of the services evod serves ("/evo.v1.Evo/Mutate"),
// or "unknown": a client cannot add label values by calling made-up names.
//
// The endpoint has no authentication and shows no user data: bind it to
// loopback or to the network the scraper is on.
//
// Thread-safe. The sources must outlive the server.
#ifndef EVO_SERVER_SERVICE_METRICS_H_
#define EVO_SERVER_SERVICE_METRICS_H_

#include <grpcpp/support/status.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/service/engine.h"
#include "server/service/remote_evaluator.h"
#include "server/storage/store.h"

namespace evo::service {

// What a scrape reads, each may be null.
struct MetricsSources {
  Engine* engine = nullptr;
  storage::Store* store = nullptr;
  const RemoteEvaluator* fleet = nullptr;
};

class MetricsServer {
 public:
  // Serves on `host_port` ("127.0.0.1:9464"; port 0 picks a free one).
  // INVALID_ARGUMENT for a malformed address, UNAVAILABLE when it cannot be
  // bound.
  static absl::StatusOr<std::unique_ptr<MetricsServer>> Start(
      const std::string& host_port, MetricsSources sources);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  int port() const;

  // Counts one ended call.
  void Observe(absl::string_view method, grpc::StatusCode code,
               double seconds);

 private:
  struct Impl;
  explicit MetricsServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_METRICS_H_

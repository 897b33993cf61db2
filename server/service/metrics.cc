#include "server/service/metrics.h"

#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>

#include <exception>
#include <functional>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "evo/v1/evo.grpc.pb.h"
#include "google/protobuf/descriptor.h"
#include "server/service/call_log.h"
#include "server/storage/open_store.h"

namespace evo::service {
namespace {

// The methods evod serves, which alone may be labels: evo.v1.Evo's from its
// descriptor, and the health and reflection services gRPC adds.
std::set<std::string, std::less<>> KnownMethods() {
  std::set<std::string, std::less<>> methods = {
      "/grpc.health.v1.Health/Check",
      "/grpc.health.v1.Health/Watch",
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
  };
  const google::protobuf::ServiceDescriptor* evo =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          v1::Evo::service_full_name());
  for (int i = 0; evo != nullptr && i < evo->method_count(); ++i) {
    methods.insert(absl::StrCat("/", evo->full_name(), "/",
                                evo->method(i)->name()));
  }
  return methods;
}

// Call durations, from the quick unary calls to streams that last minutes.
const prometheus::Histogram::BucketBoundaries& RpcBuckets() {
  static const auto* bounds = new prometheus::Histogram::BucketBoundaries{
      0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
      0.05,   0.1,     0.25,   0.5,   1,      2.5,   10,    60};
  return *bounds;
}

prometheus::MetricFamily Family(std::string name, std::string help,
                                prometheus::MetricType type) {
  prometheus::MetricFamily family;
  family.name = std::move(name);
  family.help = std::move(help);
  family.type = type;
  return family;
}

prometheus::ClientMetric Gauge(double value) {
  prometheus::ClientMetric metric;
  metric.gauge.value = value;
  return metric;
}

prometheus::MetricFamily SingleCounter(std::string name, std::string help,
                                       double value) {
  prometheus::MetricFamily family =
      Family(std::move(name), std::move(help), prometheus::MetricType::Counter);
  prometheus::ClientMetric metric;
  metric.counter.value = value;
  family.metric.push_back(std::move(metric));
  return family;
}

// What the engine, the store and the evaluator fleet say at the moment of a
// scrape.
class SampledMetrics final : public prometheus::Collectable {
 public:
  explicit SampledMetrics(MetricsSources sources) : sources_(sources) {}

  std::vector<prometheus::MetricFamily> Collect() const override {
    std::vector<prometheus::MetricFamily> families;
    if (sources_.engine != nullptr) AddEngine(&families);
    if (sources_.store != nullptr) AddStore(&families);
    if (sources_.fleet != nullptr) AddFleet(&families);
    return families;
  }

 private:
  static prometheus::MetricFamily Single(std::string name, std::string help,
                                         double value) {
    prometheus::MetricFamily family =
        Family(std::move(name), std::move(help), prometheus::MetricType::Gauge);
    family.metric.push_back(Gauge(value));
    return family;
  }

  void AddEngine(std::vector<prometheus::MetricFamily>* out) const {
    std::vector<prometheus::MetricFamily>& families = *out;
    const EngineStats engine = sources_.engine->Stats();
    families.push_back(Single("evod_queue_depth",
                              "Genomes pending or being evaluated.",
                              static_cast<double>(engine.queued)));
    families.push_back(Single("evod_workers", "Evaluation threads.",
                              engine.workers));
    families.push_back(Single("evod_busy_workers",
                              "Evaluation threads evaluating now.",
                              engine.busy_workers));
    if (engine.shared.has_value()) {
      families.push_back(
          Single("evod_leases_held",
                 "Populations this coordinator drives (evod --shared-db).",
                 static_cast<double>(engine.shared->second)));
    }
    prometheus::MetricFamily evaluations =
        Family("evod_evaluations_total",
               "Genomes of populations evaluated, by species.",
               prometheus::MetricType::Counter);
    for (const auto& [species, count] : engine.evaluations_by_species) {
      prometheus::ClientMetric metric;
      metric.label.push_back({"species", species});
      metric.counter.value = static_cast<double>(count);
      evaluations.metric.push_back(std::move(metric));
    }
    families.push_back(std::move(evaluations));
  }

  void AddFleet(std::vector<prometheus::MetricFamily>* families) const {
    const RemoteEvaluatorStats stats = sources_.fleet->Stats();
    families->push_back(SingleCounter(
        "evod_evaluator_batches_total",
        "Batches the evaluator fleet answered (evod --evaluators).",
        static_cast<double>(stats.batches)));
    families->push_back(
        SingleCounter("evod_evaluator_retries_total",
                      "Batch attempts sent again after one failed.",
                      static_cast<double>(stats.retries)));
    prometheus::MetricFamily failures =
        Family("evod_evaluator_failures_total",
               "Batch attempts that failed, by gRPC status code.",
               prometheus::MetricType::Counter);
    for (const auto& [code, count] : stats.failures) {
      prometheus::ClientMetric metric;
      metric.label.push_back({"code", StatusCodeName(code)});
      metric.counter.value = static_cast<double>(count);
      failures.metric.push_back(std::move(metric));
    }
    families->push_back(std::move(failures));
  }

  void AddStore(std::vector<prometheus::MetricFamily>* families) const {
    const storage::StoreWriteStats stats =
        storage::GetStoreWriteStats(*sources_.store);
    prometheus::MetricFamily transactions =
        Family("evod_store_transactions_total",
               "Write transactions begun (each holds a batch of requests).",
               prometheus::MetricType::Counter);
    prometheus::ClientMetric total;
    total.counter.value = static_cast<double>(stats.transactions);
    transactions.metric.push_back(total);
    families->push_back(std::move(transactions));

    prometheus::MetricFamily durations =
        Family("evod_store_transaction_seconds",
               "Write transactions by how long they took, BEGIN to COMMIT.",
               prometheus::MetricType::Histogram);
    prometheus::ClientMetric histogram;
    uint64_t cumulative = 0;
    const auto& bounds = storage::SqliteStoreStats::kTransactionBucketsMs;
    for (size_t i = 0; i < bounds.size(); ++i) {
      cumulative += static_cast<uint64_t>(stats.transaction_buckets[i]);
      histogram.histogram.bucket.push_back({cumulative, bounds[i] / 1e3});
    }
    cumulative +=
        static_cast<uint64_t>(stats.transaction_buckets[bounds.size()]);
    histogram.histogram.bucket.push_back(
        {cumulative, std::numeric_limits<double>::infinity()});
    histogram.histogram.sample_count = cumulative;
    histogram.histogram.sample_sum = stats.transaction_seconds;
    durations.metric.push_back(std::move(histogram));
    families->push_back(std::move(durations));

    if (stats.postgres) {
      families->push_back(SingleCounter(
          "evod_store_retries_total",
          "PostgreSQL write transactions run again (deadlock, lost "
          "connection, unique key taken concurrently).",
          static_cast<double>(stats.retries)));
    } else {
      families->push_back(Single(
          "evod_store_wal_frames",
          "Frames in the SQLite WAL after the last commit (checkpoint lag).",
          static_cast<double>(stats.wal_frames)));
    }
    absl::StatusOr<int64_t> bytes = sources_.store->DatabaseSizeBytes();
    if (bytes.ok()) {
      families->push_back(Single("evod_database_bytes",
                                 "Size of the database file.",
                                 static_cast<double>(*bytes)));
    }
  }

  const MetricsSources sources_;
};

}  // namespace

struct MetricsServer::Impl {
  std::unique_ptr<prometheus::Exposer> exposer;
  std::shared_ptr<prometheus::Registry> registry;
  std::shared_ptr<SampledMetrics> sampled;
  prometheus::Family<prometheus::Counter>* requests = nullptr;
  prometheus::Family<prometheus::Histogram>* durations = nullptr;
  std::set<std::string, std::less<>> known_methods;
};

absl::StatusOr<std::unique_ptr<MetricsServer>> MetricsServer::Start(
    const std::string& host_port, MetricsSources sources) {
  const size_t colon = host_port.rfind(':');
  int port = 0;
  if (colon == std::string::npos || colon == 0 ||
      !absl::SimpleAtoi(host_port.substr(colon + 1), &port) || port < 0 ||
      port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--metrics is \"", host_port, "\"; it must be HOST:PORT"));
  }
  auto impl = std::make_unique<Impl>();
  try {
    // Two threads: scrapes are rare and quick.
    impl->exposer = std::make_unique<prometheus::Exposer>(host_port, 2);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat(
        "cannot serve metrics on ", host_port, ": ", e.what()));
  }
  if (impl->exposer->GetListeningPorts().empty()) {
    return absl::UnavailableError(
        absl::StrCat("cannot serve metrics on ", host_port));
  }
  impl->registry = std::make_shared<prometheus::Registry>();
  impl->requests = &prometheus::BuildCounter()
                        .Name("evod_rpc_requests_total")
                        .Help("RPCs ended, by method and status code.")
                        .Register(*impl->registry);
  impl->durations = &prometheus::BuildHistogram()
                         .Name("evod_rpc_duration_seconds")
                         .Help("RPC durations, by method (streams included).")
                         .Register(*impl->registry);
  impl->sampled = std::make_shared<SampledMetrics>(sources);
  impl->known_methods = KnownMethods();
  impl->exposer->RegisterCollectable(impl->registry);
  impl->exposer->RegisterCollectable(impl->sampled);
  return std::unique_ptr<MetricsServer>(new MetricsServer(std::move(impl)));
}

MetricsServer::MetricsServer(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}

MetricsServer::~MetricsServer() = default;

int MetricsServer::port() const {
  return impl_->exposer->GetListeningPorts().front();
}

void MetricsServer::Observe(absl::string_view method, grpc::StatusCode code,
                            double seconds) {
  const std::string label = impl_->known_methods.count(method) > 0
                                ? std::string(method)
                                : std::string("unknown");
  impl_->requests->Add({{"method", label}, {"code", StatusCodeName(code)}})
      .Increment();
  impl_->durations->Add({{"method", label}}, RpcBuckets()).Observe(seconds);
}

}  // namespace evo::service

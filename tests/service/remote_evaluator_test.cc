// RemoteEvaluator against a real in-process gRPC server on a loopback port:
// the real EvaluatorService, behind a wrapper that makes its first streams
// fail in the ways a fleet fails (a dropped stream, a refusal, implausible
// answers, half a batch answered). What must hold: every result is exactly
// the local evaluator's, whatever failed first, and Cancel ends a wait on a
// lost fleet.
#include "server/service/remote_evaluator.h"

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "server/service/convert.h"
#include "server/service/evaluator.h"
#include "server/service/evaluator_service.h"
#include "server/sim/settings.h"

namespace evo::service {
namespace {

// How the wrapper fails its first `failures` streams.
enum class Failure {
  kNone,
  kDropStream,    // UNAVAILABLE before answering anything
  kRefuseEach,    // a per-request RESOURCE_EXHAUSTED for every request
  kImplausible,   // answers with the wrong step count
  kHalfThenDrop,  // answers the first half, then UNAVAILABLE
};

class FlakyEvaluator final : public v1::Evo::Service {
 public:
  FlakyEvaluator(Failure failure, int failures)
      : failure_(failure), failures_left_(failures), real_(Options()) {}

  grpc::Status BatchEvaluate(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
          stream) override {
    ++streams_;
    if (failures_left_.fetch_sub(1) <= 0 || failure_ == Failure::kNone) {
      return real_.BatchEvaluate(context, stream);
    }
    std::vector<v1::EvaluateRequest> requests;
    v1::EvaluateRequest request;
    while (stream->Read(&request)) requests.push_back(request);
    requests_seen_ += static_cast<int>(requests.size());
    for (size_t i = 0; i < requests.size(); ++i) {
      v1::EvaluateResponse response;
      response.set_tag(requests[i].tag());
      switch (failure_) {
        case Failure::kDropStream:
          return grpc::Status(grpc::StatusCode::UNAVAILABLE, "dropped");
        case Failure::kRefuseEach:
          response.set_error_code(
              static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED));
          response.set_error_message("busy");
          break;
        case Failure::kImplausible:
          response.mutable_metrics()->set_steps(1);
          break;
        case Failure::kHalfThenDrop:
          if (i >= requests.size() / 2) {
            return grpc::Status(grpc::StatusCode::UNAVAILABLE, "half");
          }
          *response.mutable_metrics() = Evaluated(requests[i]);
          break;
        case Failure::kNone:
          break;
      }
      stream->Write(response);
    }
    return grpc::Status::OK;
  }

  int streams() const { return streams_.load(); }
  int requests_seen() const { return requests_seen_.load(); }

 private:
  static ServiceOptions Options() {
    ServiceOptions options;
    options.require_auth = false;
    options.evaluations.max_per_user = 1000;
    return options;
  }
  static v1::Metrics Evaluated(const v1::EvaluateRequest& request) {
    absl::StatusOr<sim::Settings> settings =
        SettingsFromProto(request.settings());
    absl::StatusOr<sim::Evaluation> e = sim::Evaluate(
        request.species(), GenesFromProto(request.genes()), *settings);
    v1::Metrics metrics;
    MetricsToProto(*e, &metrics);
    return metrics;
  }

  const Failure failure_;
  std::atomic<int> failures_left_;
  std::atomic<int> streams_{0};
  std::atomic<int> requests_seen_{0};
  EvaluatorService real_;
};

// A real gRPC server for `service` on 127.0.0.1, on a port of its own.
class LoopbackServer {
 public:
  explicit LoopbackServer(grpc::Service* service) {
    grpc::EnableDefaultHealthCheckService(true);
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                             &port_);
    builder.RegisterService(service);
    server_ = builder.BuildAndStart();
  }
  ~LoopbackServer() {
    server_->Shutdown(std::chrono::system_clock::now());
    server_->Wait();
  }
  std::string target() const { return absl::StrCat("ipv4:127.0.0.1:", port_); }

 private:
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

// Genomes of every species, under both physics versions.
std::vector<EvaluationRequest> MixedRequests() {
  std::vector<EvaluationRequest> requests;
  const struct {
    const char* species;
    int genes;
  } kinds[] = {{"walker2d", 17}, {"morph2d", 32}, {"morph3d", 52}};
  for (int i = 0; i < 12; ++i) {
    EvaluationRequest& r = requests.emplace_back();
    r.species = kinds[i % 3].species;
    for (int g = 0; g < kinds[i % 3].genes; ++g) {
      r.genes.push_back(((i * 31 + g * 7) % 97) / 96.0);
    }
    r.settings = sim::DefaultSettings(1 + i % 2);
    r.settings.duration_s = 3;
  }
  return requests;
}

std::unique_ptr<RemoteEvaluator> Connect(const std::string& target) {
  RemoteEvaluatorOptions options;
  options.target = target;
  options.base_deadline = absl::Seconds(10);
  options.first_backoff = absl::Milliseconds(5);
  absl::StatusOr<std::unique_ptr<RemoteEvaluator>> remote =
      RemoteEvaluator::Create(options);
  EXPECT_TRUE(remote.ok()) << remote.status();
  return remote.ok() ? *std::move(remote) : nullptr;
}

void ExpectLocalResults(
    const std::vector<EvaluationRequest>& requests,
    const std::vector<absl::StatusOr<sim::Evaluation>>& results) {
  LocalEvaluator local;
  const std::vector<absl::StatusOr<sim::Evaluation>> expected =
      local.EvaluateBatch(requests);
  ASSERT_EQ(results.size(), expected.size());
  for (size_t i = 0; i < results.size(); ++i) {
    ASSERT_TRUE(results[i].ok()) << i << ": " << results[i].status();
    EXPECT_EQ(results[i]->trace_hash, expected[i]->trace_hash) << i;
    EXPECT_EQ(results[i]->displacement, expected[i]->displacement) << i;
    EXPECT_EQ(results[i]->distance, expected[i]->distance) << i;
    EXPECT_EQ(results[i]->head_height, expected[i]->head_height) << i;
    EXPECT_EQ(results[i]->upright_displacement,
              expected[i]->upright_displacement)
        << i;
    EXPECT_EQ(results[i]->motor_clock, expected[i]->motor_clock) << i;
    EXPECT_EQ(results[i]->steps, expected[i]->steps) << i;
    EXPECT_FALSE(results[i]->trace.has_value());
  }
}

TEST(RemoteEvaluatorTest, AnswersExactlyWhatTheLocalEvaluatorDoes) {
  FlakyEvaluator service(Failure::kNone, 0);
  LoopbackServer server(&service);
  std::unique_ptr<RemoteEvaluator> remote = Connect(server.target());
  const std::vector<EvaluationRequest> requests = MixedRequests();
  ExpectLocalResults(requests, remote->EvaluateBatch(requests));
  const RemoteEvaluatorStats stats = remote->Stats();
  EXPECT_EQ(stats.batches, 1);
  EXPECT_EQ(stats.evaluations, static_cast<int64_t>(requests.size()));
  EXPECT_EQ(stats.retries, 0);
  EXPECT_TRUE(stats.failures.empty());
}

TEST(RemoteEvaluatorTest, EveryKindOfFailedAttemptIsRetriedToTheSameResults) {
  const struct {
    Failure failure;
    grpc::StatusCode counted_as;
  } cases[] = {
      {Failure::kDropStream, grpc::StatusCode::UNAVAILABLE},
      {Failure::kRefuseEach, grpc::StatusCode::RESOURCE_EXHAUSTED},
      {Failure::kImplausible, grpc::StatusCode::INTERNAL},
      {Failure::kHalfThenDrop, grpc::StatusCode::UNAVAILABLE},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(static_cast<int>(c.failure));
    FlakyEvaluator service(c.failure, 3);
    LoopbackServer server(&service);
    std::unique_ptr<RemoteEvaluator> remote = Connect(server.target());
    const std::vector<EvaluationRequest> requests = MixedRequests();
    ExpectLocalResults(requests, remote->EvaluateBatch(requests));
    const RemoteEvaluatorStats stats = remote->Stats();
    EXPECT_EQ(service.streams(), 4);
    EXPECT_EQ(stats.retries, 3);
    EXPECT_EQ(stats.failures.size(), 1u);
    EXPECT_EQ(stats.failures.count(c.counted_as) > 0
                  ? stats.failures.at(c.counted_as)
                  : 0,
              3);
  }
}

TEST(RemoteEvaluatorTest, ARetrySendsOnlyWhatWasNotAnswered) {
  FlakyEvaluator service(Failure::kHalfThenDrop, 2);
  LoopbackServer server(&service);
  std::unique_ptr<RemoteEvaluator> remote = Connect(server.target());
  const std::vector<EvaluationRequest> requests = MixedRequests();
  ExpectLocalResults(requests, remote->EvaluateBatch(requests));
  // 12 requests, then the 6 left, then the 3 left (answered by the real one).
  EXPECT_EQ(service.requests_seen(), 12 + 6);
  EXPECT_EQ(remote->Stats().evaluations, 12);
}

TEST(RemoteEvaluatorTest, ADivergedSimulationIsTheGenomesOutcomeNotRetried) {
  // An INTERNAL per-request error is what sim::Evaluate gives a genome whose
  // motion became non-finite: recorded as its failure, as locally.
  class Diverging final : public v1::Evo::Service {
   public:
    grpc::Status BatchEvaluate(
        grpc::ServerContext*,
        grpc::ServerReaderWriter<v1::EvaluateResponse, v1::EvaluateRequest>*
            stream) override {
      ++streams;
      v1::EvaluateRequest request;
      while (stream->Read(&request)) {
        v1::EvaluateResponse response;
        response.set_tag(request.tag());
        response.set_error_code(static_cast<int>(grpc::StatusCode::INTERNAL));
        response.set_error_message("non-finite state at step 7");
        stream->Write(response);
      }
      return grpc::Status::OK;
    }
    std::atomic<int> streams{0};
  } service;
  LoopbackServer server(&service);
  std::unique_ptr<RemoteEvaluator> remote = Connect(server.target());
  const std::vector<absl::StatusOr<sim::Evaluation>> results =
      remote->EvaluateBatch(MixedRequests());
  for (const absl::StatusOr<sim::Evaluation>& r : results) {
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInternal);
    EXPECT_EQ(r.status().message(), "non-finite state at step 7");
  }
  EXPECT_EQ(service.streams.load(), 1);
  EXPECT_EQ(remote->Stats().retries, 0);
}

TEST(RemoteEvaluatorTest, CancelEndsTheWaitOnALostFleetAsUnavailable) {
  // Nothing listens on the target: attempts wait for a ready evaluator until
  // their deadline, again and again, until Cancel.
  std::unique_ptr<RemoteEvaluator> remote = Connect("ipv4:127.0.0.1:1");
  const std::vector<EvaluationRequest> requests = MixedRequests();
  std::future<std::vector<absl::StatusOr<sim::Evaluation>>> pending =
      std::async(std::launch::async,
                 [&] { return remote->EvaluateBatch(requests); });
  EXPECT_EQ(pending.wait_for(std::chrono::milliseconds(300)),
            std::future_status::timeout);
  const absl::Time cancelled = absl::Now();
  remote->Cancel();
  ASSERT_EQ(pending.wait_for(std::chrono::seconds(5)),
            std::future_status::ready);
  EXPECT_LT(absl::Now() - cancelled, absl::Seconds(1));
  for (const absl::StatusOr<sim::Evaluation>& r : pending.get()) {
    EXPECT_TRUE(absl::IsUnavailable(r.status())) << r.status();
  }
  // And every later call returns at once.
  for (const absl::StatusOr<sim::Evaluation>& r :
       remote->EvaluateBatch(requests)) {
    EXPECT_TRUE(absl::IsUnavailable(r.status())) << r.status();
  }
  // Neither counts as a batch answered.
  EXPECT_EQ(remote->Stats().batches, 0);
  EXPECT_EQ(remote->Stats().evaluations, 0);
}

TEST(RemoteEvaluatorTest, AnEmptyTargetIsRefused) {
  RemoteEvaluatorOptions options;
  EXPECT_EQ(RemoteEvaluator::Create(options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace evo::service

// EvoClient against an in-process fake of the Evo service on a loopback port:
// status conversion, deadlines, stream callbacks and cancellation, paging,
// trace assembly. (Tests against the real evod are the service's.)
#include "client/evo_client.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "client/status_conversion.h"
#include "gmock/gmock.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server.h"
#include "grpcpp/server_builder.h"
#include "gtest/gtest.h"
#include "tests/client/fake_evo.h"

namespace evo::client {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class EvoClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(server_.ok());
    ChannelOptions options;
    options.connect_timeout = absl::Seconds(10);
    options.bearer_token = "secret";
    absl::StatusOr<std::unique_ptr<EvoClient>> client =
        EvoClient::Connect(server_.address(), options);
    ASSERT_TRUE(client.ok()) << client.status();
    client_ = std::move(*client);
  }

  FakeServer server_;
  FakeEvo& service_ = server_.service();
  std::unique_ptr<EvoClient> client_;
};

TEST_F(EvoClientTest, UnaryCallReturnsTheResponse) {
  v1::EvaluateRequest request;
  request.set_species("walker2d");
  request.add_genes(0.25);
  request.add_genes(0.5);
  request.set_tag(7);
  absl::StatusOr<v1::EvaluateResponse> response = client_->Evaluate(request);
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_EQ(response->tag(), 7u);
  EXPECT_DOUBLE_EQ(response->metrics().displacement(), 0.75);
  EXPECT_EQ(service_.last_authorization, "Bearer secret");
}

TEST_F(EvoClientTest, ErrorsKeepCodeAndMessage) {
  absl::StatusOr<v1::EvaluateResponse> bad =
      client_->Evaluate(v1::EvaluateRequest());
  EXPECT_EQ(bad.status(), absl::InvalidArgumentError("species: empty"));
  v1::GetPopulationRequest get;
  get.set_name("populations/9");
  EXPECT_EQ(client_->GetPopulation(get).status(),
            absl::NotFoundError("name: no population populations/9"));
  // Not implemented by the fake: gRPC's own UNIMPLEMENTED.
  EXPECT_EQ(client_->GetLineage(v1::GetLineageRequest()).status().code(),
            absl::StatusCode::kUnimplemented);
}

TEST_F(EvoClientTest, StreamCallsTheCallbackPerMessage) {
  v1::EvolveRequest request;
  request.set_population("populations/1");
  request.set_generations(5);
  std::vector<int64_t> generations;
  absl::Status status =
      client_->Evolve(request, [&](const v1::EvolutionProgress& progress) {
        generations.push_back(progress.generation());
        return true;
      });
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_THAT(generations, ElementsAre(1, 2, 3, 4, 5));
}

TEST_F(EvoClientTest, CallbackReturningFalseStopsTheStreamWithOk) {
  v1::WatchEvolutionRequest request;
  request.set_population("populations/1");
  int seen = 0;
  absl::Status status = client_->WatchEvolution(
      request, [&](const v1::EvolutionProgress&) { return ++seen < 3; });
  EXPECT_TRUE(status.ok()) << status;
  EXPECT_EQ(seen, 3);
}

TEST_F(EvoClientTest, DeadlineEndsAStream) {
  CallOptions options;
  options.timeout = absl::Milliseconds(200);
  absl::Status status = client_->WatchEvolution(
      v1::WatchEvolutionRequest(),
      [](const v1::EvolutionProgress&) { return true; }, options);
  EXPECT_EQ(status.code(), absl::StatusCode::kDeadlineExceeded) << status;
}

TEST_F(EvoClientTest, CancellerStopsAStreamFromAnotherThread) {
  CallCanceller canceller;
  CallOptions options;
  options.canceller = &canceller;
  std::thread cancel([&] {
    while (service_.watch_writes < 3) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    canceller.Cancel();
  });
  absl::Status status = client_->WatchEvolution(
      v1::WatchEvolutionRequest(),
      [](const v1::EvolutionProgress&) { return true; }, options);
  cancel.join();
  EXPECT_EQ(status.code(), absl::StatusCode::kCancelled) << status;
  EXPECT_THAT(std::string(status.message()), HasSubstr("by the client"));
  // Later calls with a fired canceller fail at once.
  EXPECT_EQ(client_->Evaluate(v1::EvaluateRequest(), options).status().code(),
            absl::StatusCode::kCancelled);
}

TEST_F(EvoClientTest, ListAllGenomesReadsTheStream) {
  service_.serve_stream_genomes = true;
  v1::ListGenomesRequest request;
  request.set_population("populations/1");
  absl::StatusOr<std::vector<v1::Genome>> genomes =
      client_->ListAllGenomes(request);
  ASSERT_TRUE(genomes.ok()) << genomes.status();
  ASSERT_EQ(genomes->size(), 10u);
  for (size_t i = 0; i < genomes->size(); ++i) {
    EXPECT_EQ((*genomes)[i].name(), GenomeName(static_cast<int64_t>(i) + 1));
  }
  EXPECT_EQ(service_.stream_genomes_calls, 1);
}

TEST_F(EvoClientTest, ListAllGenomesFollowsPageTokensWithoutTheStream) {
  v1::ListGenomesRequest request;
  request.set_population("populations/1");
  absl::StatusOr<std::vector<v1::Genome>> genomes =
      client_->ListAllGenomes(request);
  ASSERT_TRUE(genomes.ok()) << genomes.status();
  EXPECT_EQ(service_.stream_genomes_calls, 1);  // tried, UNIMPLEMENTED
  ASSERT_EQ(genomes->size(), 10u);
  EXPECT_EQ(genomes->front().name(), "genomes/1");
  EXPECT_EQ(genomes->back().name(), "genomes/10");
  absl::StatusOr<std::vector<v1::Genome>> by_page =
      client_->ListAllGenomesByPage(request);
  ASSERT_TRUE(by_page.ok()) << by_page.status();
  EXPECT_EQ(by_page->size(), 10u);
  EXPECT_EQ(service_.stream_genomes_calls, 1);
}

TEST_F(EvoClientTest, StreamGenomesHandsOverEachPage) {
  service_.serve_stream_genomes = true;
  std::vector<int> sizes;
  std::vector<int64_t> totals;
  absl::Status status = client_->StreamGenomes(
      v1::ListGenomesRequest(), [&](const v1::ListGenomesResponse& page) {
        sizes.push_back(page.genomes_size());
        totals.push_back(page.has_total_size() ? page.total_size() : -1);
        return true;
      });
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(sizes, (std::vector<int>{4, 4, 2}));
  EXPECT_EQ(totals, (std::vector<int64_t>{10, -1, -1}));
}

TEST_F(EvoClientTest, FetchTraceAssemblesTheChunks) {
  v1::GetTraceRequest request;
  request.set_genome("genomes/3");
  absl::StatusOr<Trace> trace = client_->FetchTrace(request);
  ASSERT_TRUE(trace.ok()) << trace.status();
  EXPECT_EQ(trace->header.genome(), "genomes/3");
  EXPECT_EQ(trace->motion.dims(), 2);
  EXPECT_EQ(trace->motion.node_count(), 2);
  EXPECT_EQ(trace->motion.limbs_size(), 1);
  EXPECT_EQ(trace->motion.times_size(), 25);
  EXPECT_EQ(trace->motion.positions_size(), 25 * 6);
  EXPECT_EQ(trace->motion.positions(24 * 6), 24);
}

TEST_F(EvoClientTest, FetchTraceRejectsAGap) {
  v1::GetTraceRequest request;
  request.set_genome("bad");
  absl::StatusOr<Trace> trace = client_->FetchTrace(request);
  EXPECT_EQ(trace.status().code(), absl::StatusCode::kInternal);
  EXPECT_THAT(std::string(trace.status().message()),
              HasSubstr("malformed trace stream"));
}

// Both against an evod that takes many genomes to a message and against one
// from before (one a message): every answer in order, each its own, without
// a deadlock on flow control.
TEST_F(EvoClientTest, BatchEvaluateAnswersInOrderWithoutDeadlock) {
  for (bool modern : {false, true}) {
    service_.modern = modern;
    service_.batch_messages_read = 0;
    // A new client: each asks once what the server takes.
    ChannelOptions options;
    options.connect_timeout = absl::Seconds(10);
    absl::StatusOr<std::unique_ptr<EvoClient>> client =
        EvoClient::Connect(server_.address(), options);
    ASSERT_TRUE(client.ok()) << client.status();
    // Enough traffic that writing everything before reading would fill the
    // flow-control windows.
    std::vector<v1::EvaluateRequest> requests(3000);
    for (size_t i = 0; i < requests.size(); ++i) {
      requests[i].set_species(i == 5 ? "" : "walker2d");
      requests[i].set_tag(i);
      for (int g = 0; g < 52; ++g) requests[i].add_genes(0.5);
    }
    absl::StatusOr<std::vector<v1::EvaluateResponse>> responses =
        (*client)->BatchEvaluateAll(requests);
    ASSERT_TRUE(responses.ok()) << responses.status();
    ASSERT_EQ(responses->size(), requests.size());
    for (size_t i = 0; i < requests.size(); ++i) {
      const v1::EvaluateResponse& r = (*responses)[i];
      EXPECT_EQ(r.tag(), i) << modern;
      EXPECT_EQ(r.error_code(), i == 5 ? 3 : 0) << modern << " " << i;
      if (i != 5) {
        EXPECT_EQ(r.metrics().displacement(), 26.0) << i;
      }
    }
    // 3000 messages one by one; with carriers, 12 of up to 256.
    EXPECT_EQ(service_.batch_messages_read.load(), modern ? 12 : 3000);
  }
}

TEST_F(EvoClientTest, BatchEvaluateCanStopEarly) {
  std::vector<v1::EvaluateRequest> requests(100);
  for (v1::EvaluateRequest& request : requests) request.set_species("walker2d");
  int seen = 0;
  absl::Status status = client_->BatchEvaluate(
      requests, [&](const v1::EvaluateResponse&) { return ++seen < 10; });
  EXPECT_TRUE(status.ok()) << status;
  EXPECT_EQ(seen, 10);
}

TEST(EvoClientConnectTest, RejectsAnEmptyAddress) {
  EXPECT_EQ(EvoClient::Connect("").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(EvoClientConnectTest, UnreachableServerIsUnavailable) {
  // Port 1 on loopback: nothing listens there.
  ChannelOptions options;
  options.connect_timeout = absl::Milliseconds(300);
  EXPECT_EQ(EvoClient::Connect("127.0.0.1:1", options).status().code(),
            absl::StatusCode::kUnavailable);
  absl::StatusOr<std::unique_ptr<EvoClient>> lazy =
      EvoClient::Connect("127.0.0.1:1");
  ASSERT_TRUE(lazy.ok());
  EXPECT_EQ((*lazy)->GetServerStatus().status().code(),
            absl::StatusCode::kUnavailable);
}

TEST(StatusConversionTest, KeepsEveryCanonicalCode) {
  for (int code = 0; code <= 16; ++code) {
    const grpc::Status grpc_status(static_cast<grpc::StatusCode>(code), "m");
    const absl::Status status = ToAbslStatus(grpc_status);
    EXPECT_EQ(static_cast<int>(status.code()), code);
    if (code != 0) {
      EXPECT_EQ(status.message(), "m");
    }
    EXPECT_EQ(ToGrpcStatus(status).error_code(), grpc_status.error_code());
  }
  EXPECT_EQ(
      ToAbslStatus(grpc::Status(static_cast<grpc::StatusCode>(99), "x")).code(),
      absl::StatusCode::kUnknown);
}

}  // namespace
}  // namespace evo::client

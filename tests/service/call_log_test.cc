// The call log's interceptor (server/service/call_log.h) in a real gRPC server
// on a loopback port, in front of a stand-in evo.v1 service whose answers the
// test chooses.
#include "server/service/call_log.h"

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "evo/v1/evo.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;
using ::testing::MatchesRegex;
using ::testing::Not;

// GetServerStatus answers with `answer`, having noted the user "alice".
class StandIn final : public v1::Evo::Service {
 public:
  explicit StandIn(CallLog* log) : log_(log) {}
  grpc::Status answer = grpc::Status::OK;

  grpc::Status GetServerStatus(grpc::ServerContext* context,
                               const v1::GetServerStatusRequest*,
                               v1::ServerStatus*) override {
    log_->NoteUser(context, "alice");
    return answer;
  }

 private:
  CallLog* log_;
};

class CallLogTest : public ::testing::Test {
 protected:
  void Start(bool every_call) {
    log_ = std::make_unique<CallLog>(every_call, [this](absl::string_view l) {
      absl::MutexLock lock(&mu_);
      lines_.emplace_back(l);
    });
    service_ = std::make_unique<StandIn>(log_.get());
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(),
                             &port);
    builder.RegisterService(service_.get());
    std::vector<
        std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
        interceptors;
    interceptors.push_back(log_->NewInterceptorFactory());
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = v1::Evo::NewStub(grpc::CreateChannel(
        "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  }

  // One call; returns its status and fills the request id it was given.
  grpc::Status Call(std::string* request_id) {
    grpc::ClientContext context;
    v1::ServerStatus response;
    grpc::Status status =
        stub_->GetServerStatus(&context, v1::GetServerStatusRequest(), &response);
    const auto& trailers = context.GetServerTrailingMetadata();
    const auto found = trailers.find("x-request-id");
    *request_id = found == trailers.end()
                      ? ""
                      : std::string(found->second.data(), found->second.size());
    return status;
  }

  std::vector<std::string> Lines() {
    absl::MutexLock lock(&mu_);
    return lines_;
  }

  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown();
  }

  std::unique_ptr<CallLog> log_;
  std::unique_ptr<StandIn> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::Evo::Stub> stub_;
  absl::Mutex mu_;
  std::vector<std::string> lines_;
};

TEST_F(CallLogTest, EveryCallGetsAnIdAndOneLine) {
  Start(/*every_call=*/true);
  std::string first, second;
  ASSERT_TRUE(Call(&first).ok());
  service_->answer = grpc::Status(grpc::StatusCode::NOT_FOUND, "no such thing");
  EXPECT_EQ(Call(&second).error_message(), "no such thing");
  EXPECT_THAT(first, MatchesRegex("[0-9a-f]{16}"));
  EXPECT_NE(first, second);
  const std::vector<std::string> lines = Lines();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_THAT(lines[0],
              MatchesRegex("evod call " + first +
                           " /evo.v1.Evo/GetServerStatus user=alice status=OK "
                           "ms=[0-9]+\\.[0-9]"));
  EXPECT_THAT(lines[1], HasSubstr("status=NOT_FOUND"));
  EXPECT_THAT(lines[1], Not(HasSubstr("no such thing")));  // not a secret, not logged
}

// The detail of an internal error (SQL, paths) stays in the log.
TEST_F(CallLogTest, InternalErrorsReachTheLogNotTheClient) {
  Start(/*every_call=*/false);
  std::string id;
  ASSERT_TRUE(Call(&id).ok());
  EXPECT_TRUE(Lines().empty());  // only internal errors without every_call
  service_->answer = grpc::Status(
      grpc::StatusCode::INTERNAL,
      "sqlite: INSERT INTO genomes (population_id) VALUES (?1): disk I/O error");
  const grpc::Status status = Call(&id);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INTERNAL);
  EXPECT_EQ(status.error_message(),
            "internal error (request id " + id +
                "); the server's log has the detail");
  const std::vector<std::string> lines = Lines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_THAT(lines[0], HasSubstr("evod call " + id));
  EXPECT_THAT(lines[0], HasSubstr("status=INTERNAL"));
  EXPECT_THAT(lines[0], HasSubstr("detail=sqlite: INSERT INTO genomes"));
}

}  // namespace
}  // namespace evo::service

// Open streams against a real evod lose their caller's access as new calls
// do: Evolve, WatchEvolution, WatchSession and GetTrace end within about a
// second of the token's revocation (`evod user revoke`), the population being
// made private, or the member being removed from the session, with the status
// and message a new call gets.
#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "evo/v1/evo.grpc.pb.h"
#include "gmock/gmock.h"
#include "tests/service/sessions_fixture.h"

namespace evo::testing {
namespace {

// The longest a stream may take to end after its caller lost access: the
// server's one-second bound plus slack for a loaded machine.
constexpr absl::Duration kStopBound = absl::Milliseconds(1500);
// A stream that is not stopped ends at this deadline (the code before the
// fix), so that a failing test still ends.
constexpr absl::Duration kStreamDeadline = absl::Seconds(10);

// How a stream ended, and how long after the loss of access.
struct Ended {
  absl::Status status;
  absl::Duration after_loss;
};

// What GetPopulation says to a stranger about a private population.
std::string NotFound(const v1::Population& p) {
  return absl::StrCat("population ",
                      absl::StripPrefix(p.name(), "populations/"),
                      " does not exist");
}

class EvodStreamAccessTest : public EvodSessionsTest {
 protected:
  using Stream =
      std::function<absl::Status(const std::function<void()>& opened)>;

  void SetUp() override {
    EvodSessionsTest::SetUp();
    StartSecure();
    alice_ = AddUser("alice");
    bob_ = AddUser("bob");
  }

  // Runs `stream` (which calls `opened` once its first message arrives) on a
  // thread, then `lose` once it is open; returns how the stream ended.
  Ended EndAfterLoss(const Stream& stream, const std::function<void()>& lose) {
    absl::Notification open, done;
    absl::Status status;
    absl::Time end;
    std::thread runner([&] {
      status = stream([&] {
        if (!open.HasBeenNotified()) open.Notify();
      });
      end = absl::Now();
      done.Notify();
    });
    EXPECT_TRUE(open.WaitForNotificationWithTimeout(absl::Seconds(30)));
    lose();
    const absl::Time lost = absl::Now();
    EXPECT_TRUE(done.WaitForNotificationWithTimeout(kStreamDeadline * 2));
    runner.join();
    return {status, end - lost};
  }

  void Revoke(const std::string& user) {
    CommandResult revoked =
        RunCommand({EvodPath(), "user", "revoke", user, "--db", db_});
    ASSERT_EQ(revoked.exit_code, 0) << revoked.err;
  }

  void SetVisibility(const std::string& population, v1::Visibility v) {
    v1::UpdatePopulationRequest request;
    request.set_population(population);
    request.set_visibility(v);
    ASSERT_TRUE(alice_->UpdatePopulation(request).ok());
  }

  // A session of a new population of alice's, with bob joined by its code.
  v1::Session SessionWithBob(uint64_t seed) {
    const v1::Population p =
        CreatePopulation(alice_.get(), "walker2d", 4, seed);
    const v1::Session s = NewSession(alice_.get(), p.name(), 1);
    v1::JoinSessionRequest join;
    join.set_join_code(s.join_code());
    EXPECT_TRUE(bob_->JoinSession(join).ok());
    return s;
  }

  // Alice, the owner, removes bob from `s`.
  void RemoveBob(const v1::Session& s) {
    v1::LeaveSessionRequest remove;
    remove.set_session(s.name());
    remove.set_user("bob");
    ASSERT_TRUE(alice_->LeaveSession(remove).ok());
  }

  // A run far longer than any test: the streams stay open and busy.
  void EvolveDetached(const std::string& population) {
    v1::EvolveRequest request;
    request.set_population(population);
    request.set_generations(10000);
    request.set_detach(true);
    ASSERT_TRUE(alice_->Evolve(request, [](const auto&) { return true; }).ok());
  }

  static client::CallOptions Bounded() {
    client::CallOptions options;
    options.timeout = kStreamDeadline;
    return options;
  }

  // The stream `rpc` of `c` for EndAfterLoss: it calls `opened` at each
  // message and reads until the stream ends.
  template <typename Request, typename Message>
  static Stream Open(client::EvoClient* c,
                     absl::Status (client::EvoClient::*rpc)(
                         const Request&,
                         const client::EvoClient::Callback<Message>&,
                         const client::CallOptions&),
                     Request request) {
    return [c, rpc, request](const std::function<void()>& opened) {
      return (c->*rpc)(
          request,
          [&](const Message&) {
            opened();
            return true;
          },
          Bounded());
    };
  }

  // `user`'s reader of a population's genomes, one per message and 1 ms
  // apart, on a channel whose flow-control window stays at 16 KiB (no BDP
  // probing): evod can write only about 50 messages ahead of it, so its
  // stream is still open, and mostly blocked in writes, when access goes.
  Stream SlowGenomeReader(const std::string& user,
                          const std::string& population) {
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
    args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 16 << 10);
    client::ChannelOptions options;
    options.bearer_token = tokens_[user];
    auto reader = std::make_shared<client::EvoClient>(
        grpc::CreateCustomChannel(server_->address(),
                                  grpc::InsecureChannelCredentials(), args),
        options);
    return [reader, population](const std::function<void()>& opened) {
      v1::ListGenomesRequest request;
      request.set_population(population);
      request.set_page_size(1);
      return reader->StreamGenomes(
          request,
          [&](const v1::ListGenomesResponse&) {
            opened();
            absl::SleepFor(absl::Milliseconds(1));
            return true;
          },
          Bounded());
    };
  }

  static Stream WatchEvolution(client::EvoClient* c,
                               const std::string& population) {
    v1::WatchEvolutionRequest request;
    request.set_population(population);
    return Open(c, &client::EvoClient::WatchEvolution, request);
  }

  static void ExpectEnded(const Ended& ended, absl::StatusCode code,
                          const std::string& message) {
    EXPECT_EQ(ended.status.code(), code) << ended.status;
    EXPECT_EQ(ended.status.message(), message);
    EXPECT_LT(ended.after_loss, kStopBound);
    std::printf("stream ended %s after the loss of access\n",
                absl::FormatDuration(ended.after_loss).c_str());
  }

  // Revoking `user`'s token ends `stream` with the status of a new call.
  void ExpectEndsOnRevocation(const std::string& user, const Stream& stream) {
    ExpectEnded(EndAfterLoss(stream, [&] { Revoke(user); }),
                absl::StatusCode::kUnauthenticated,
                "the API token is unknown or revoked");
  }

  // Bob's WatchEvolution of `p`, evolving, ends as for a stranger after
  // `lose`.
  void ExpectWatchEndsAsNotFound(const v1::Population& p,
                                 const std::function<void()>& lose) {
    EvolveDetached(p.name());
    ExpectEnded(EndAfterLoss(WatchEvolution(bob_.get(), p.name()), lose),
                absl::StatusCode::kNotFound, NotFound(p));
  }

  std::unique_ptr<client::EvoClient> alice_, bob_;
};

TEST_F(EvodStreamAccessTest, EvolveEndsWhenTheTokenIsRevoked) {
  const v1::Population p = CreatePopulation(alice_.get(), "walker2d", 4, 1);
  v1::EvolveRequest request;
  request.set_population(p.name());
  request.set_generations(10000);
  ExpectEndsOnRevocation(
      "alice", Open(alice_.get(), &client::EvoClient::Evolve, request));
}

v1::CreatePopulationRequest StreamedPopulation(v1::Visibility visibility) {
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(3000);
  create.set_seed(31);
  create.set_visibility(visibility);
  return create;
}

TEST_F(EvodStreamAccessTest, StreamGenomesEndsWhenTheTokenIsRevoked) {
  ASSERT_OK_AND_ASSIGN(
      p, alice_->CreatePopulation(StreamedPopulation(v1::PRIVATE)));
  ExpectEndsOnRevocation("alice", SlowGenomeReader("alice", p.name()));
}

TEST_F(EvodStreamAccessTest, StreamGenomesEndsWhenThePopulationIsMadePrivate) {
  ASSERT_OK_AND_ASSIGN(
      p, alice_->CreatePopulation(StreamedPopulation(v1::PUBLIC)));
  ExpectEnded(EndAfterLoss(SlowGenomeReader("bob", p.name()),
                           [&] { SetVisibility(p.name(), v1::PRIVATE); }),
              absl::StatusCode::kNotFound, NotFound(p));
  // Private from the start: NOT_FOUND at once, as GetPopulation says.
  v1::ListGenomesRequest request;
  request.set_population(p.name());
  const absl::Status refused = bob_->StreamGenomes(
      request, [](const v1::ListGenomesResponse&) { return true; });
  EXPECT_EQ(refused.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(refused.message(), NotFound(p));
}

TEST_F(EvodStreamAccessTest, WatchEvolutionEndsWhenThePopulationIsMadePrivate) {
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(4);
  create.set_visibility(v1::PUBLIC);
  ASSERT_OK_AND_ASSIGN(p, alice_->CreatePopulation(create));
  ExpectWatchEndsAsNotFound(p, [&] { SetVisibility(p.name(), v1::PRIVATE); });
}

TEST_F(EvodStreamAccessTest, WatchEvolutionEndsWhenTheMemberIsRemoved) {
  const v1::Population p = CreatePopulation(alice_.get(), "walker2d", 4, 2);
  const v1::Session s = NewSession(alice_.get(), p.name(), 1);
  v1::InviteToSessionRequest invite;
  invite.set_session(s.name());
  invite.set_user("bob");
  invite.set_role(v1::BREEDER);
  ASSERT_TRUE(alice_->InviteToSession(invite).ok());
  ExpectWatchEndsAsNotFound(p, [&] { RemoveBob(s); });
}

TEST_F(EvodStreamAccessTest, WatchSessionEndsWhenTheTokenIsRevoked) {
  const v1::Session s = SessionWithBob(3);
  v1::WatchSessionRequest request;
  request.set_session(s.name());
  ExpectEndsOnRevocation(
      "bob", Open(bob_.get(), &client::EvoClient::WatchSession, request));
}

// A removed member's WatchSession still ends as after leaving: the LEFT
// event, then OK (the re-check runs before the events are read).
TEST_F(EvodStreamAccessTest, WatchSessionOfARemovedMemberEndsAfterItsLeft) {
  const v1::Session s = SessionWithBob(4);
  v1::WatchSessionRequest request;
  request.set_session(s.name());
  v1::SessionEvent last;
  const Ended ended = EndAfterLoss(
      [&](const std::function<void()>& opened) {
        return bob_->WatchSession(
            request,
            [&](const v1::SessionEvent& e) {
              if (e.kind() != v1::PROGRESS) last = e;
              opened();
              return true;
            },
            Bounded());
      },
      [&] { RemoveBob(s); });
  EXPECT_TRUE(ended.status.ok()) << ended.status;
  EXPECT_EQ(last.kind(), v1::LEFT);
  EXPECT_EQ(last.subject(), "bob");
  EXPECT_LT(ended.after_loss, kStopBound);
}

// GetTrace streams: a genome of a two-minute walker2d population traced at
// 120 frames a second, sent one frame a chunk (14,400 chunks), over a raw
// channel with a small receive window, so that what the server has sent ahead
// of a slow reader takes a moment to read, not seconds.
class EvodTraceAccessTest : public EvodStreamAccessTest {
 protected:
  void SetUp() override {
    EvodStreamAccessTest::SetUp();
    v1::CreatePopulationRequest create;
    create.set_species("walker2d");
    create.set_size(2);
    create.mutable_settings()->set_duration_s(120);
    create.mutable_settings()->set_frame_rate(120);
    ASSERT_OK_AND_ASSIGN(p, alice_->CreatePopulation(create));
    WaitIdle(alice_.get(), p.name());
    genome_ = AllGenomes(alice_.get(), p.name())[0].name();
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
    args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
    stub_ = v1::Evo::NewStub(grpc::CreateCustomChannel(
        server_->address(), grpc::InsecureChannelCredentials(), args));
  }

  // Alice's GetTrace of the genome, one frame a chunk.
  std::unique_ptr<grpc::ClientReader<v1::TraceChunk>> OpenTrace(
      grpc::ClientContext* context) {
    context->AddMetadata("authorization",
                         absl::StrCat("Bearer ", tokens_["alice"]));
    context->set_deadline(absl::ToChronoTime(absl::Now() + kStreamDeadline));
    v1::GetTraceRequest request;
    request.set_genome(genome_);
    request.set_frames_per_chunk(1);
    return stub_->GetTrace(context, request);
  }

  static absl::Status Finish(grpc::ClientReader<v1::TraceChunk>* reader) {
    const grpc::Status status = reader->Finish();
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                        status.error_message());
  }

  std::string genome_;
  std::unique_ptr<v1::Evo::Stub> stub_;
};

TEST_F(EvodTraceAccessTest, GetTraceEndsWhenTheTokenIsRevoked) {
  // Reads a chunk every 2 ms: the 14,400 chunks would take half a minute.
  ExpectEndsOnRevocation("alice", [&](const std::function<void()>& opened) {
    grpc::ClientContext context;
    auto reader = OpenTrace(&context);
    v1::TraceChunk chunk;
    while (reader->Read(&chunk)) {
      opened();
      absl::SleepFor(absl::Milliseconds(2));
    }
    return Finish(reader.get());
  });
}

// A client that stops reading holds the server's write until it reads again,
// so the stream cannot re-check from its loop: the server's watchdog does, and
// cancels the call while the write is blocked. Before the watchdog, the
// stream went on once the client read again, and only then ended with
// UNAUTHENTICATED.
TEST_F(EvodTraceAccessTest, GetTraceOfAReaderThatStoppedEndsWhileItWaits) {
  grpc::ClientContext context;
  auto reader = OpenTrace(&context);
  v1::TraceChunk chunk;
  ASSERT_TRUE(reader->Read(&chunk));
  // The server fills the window and blocks; then the token goes.
  absl::SleepFor(absl::Milliseconds(500));
  Revoke("alice");
  // Well past the watchdog's bound (under a second), so that a loaded machine
  // still finds the stream ended before the client reads again.
  absl::SleepFor(absl::Seconds(4));
  int after = 0;
  while (reader->Read(&chunk)) ++after;
  const absl::Status status = Finish(reader.get());
  EXPECT_EQ(status.code(), absl::StatusCode::kCancelled) << status;
  EXPECT_LT(after, 1000) << "chunks read after the loss, of 14,400";
  std::printf("%d chunks read after the loss\n", after);
}

// BatchEvaluate answers each request with the caller it started with: a
// revoked token must end it too, at the next request after a check fell due.
TEST_F(EvodStreamAccessTest, BatchEvaluateEndsWhenTheTokenIsRevoked) {
  std::unique_ptr<v1::Evo::Stub> stub = v1::Evo::NewStub(grpc::CreateChannel(
      server_->address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.AddMetadata("authorization",
                      absl::StrCat("Bearer ", tokens_["alice"]));
  context.set_deadline(absl::ToChronoTime(absl::Now() + kStreamDeadline));
  auto stream = stub->BatchEvaluate(&context);
  v1::EvaluateRequest request;
  request.set_species("walker2d");
  for (int i = 0; i < 17; ++i) request.add_genes(0.5);
  v1::EvaluateResponse response;
  ASSERT_TRUE(stream->Write(request));
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_EQ(response.error_code(), 0) << response.error_message();
  Revoke("alice");
  absl::SleepFor(absl::Seconds(1));  // past the next check's due time
  request.set_tag(2);
  stream->Write(request);
  EXPECT_FALSE(stream->Read(&response)) << "answered after the revocation";
  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED)
      << status.error_message();
  EXPECT_EQ(status.error_message(), "the API token is unknown or revoked");
}

}  // namespace
}  // namespace evo::testing

// An evaluator fleet against real processes: `evod evaluator`s on loopback
// ports and coordinators started with --evaluators, on real SQLite files.
// What the fleet must keep: the lineage of a seed is exactly the local
// workers', with one evaluator or three, with one killed or hung mid-run, and
// across a coordinator restart while the whole fleet is down.
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "evo/v1/evo.grpc.pb.h"
#include "gmock/gmock.h"
#include "protos/health.grpc.pb.h"
#include "server/sim/evaluate.h"
#include "server/sim/settings.h"
#include "tests/service/metrics_scrape.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

// The run every lineage test breeds: 13 generations of 60 walker2d.
constexpr char kSpecies[] = "walker2d";
constexpr int kSize = 60;
constexpr uint64_t kSeed = 11;
constexpr int kGenerations = 12;

class EvodFleetTest : public EvodTest {
 protected:
  void TearDown() override {
    for (EvodProcess& e : evaluators_) e.Kill();
  }

  void StartEvaluators(int count, std::vector<std::string> extra = {},
                       Auth auth = Auth::kInsecureNoAuth) {
    for (int i = 0; i < count; ++i) {
      absl::StatusOr<EvodProcess> e =
          EvodProcess::StartEvaluator(1, extra, auth);
      ASSERT_TRUE(e.ok()) << e.status();
      evaluators_.push_back(*std::move(e));
    }
  }

  // The gRPC target naming every evaluator started.
  std::string Target() const {
    std::vector<std::string> addresses;
    for (const EvodProcess& e : evaluators_) addresses.push_back(e.address());
    return absl::StrCat("ipv4:", absl::StrJoin(addresses, ","));
  }

  // (Re)starts the coordinator on the fixture's database with the fleet.
  void StartCoordinator(std::vector<std::string> extra = {}) {
    std::vector<std::string> flags = {"--evaluators", Target()};
    flags.insert(flags.end(), extra.begin(), extra.end());
    absl::StatusOr<EvodProcess> server = EvodProcess::Start(db_, 4, flags);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
    client_ = Connect(server_->address());
  }

  // Breeds the test's run through client_, calling `on_progress` with each
  // progress message; its lineage.
  std::map<Position, Member> Breed(
      const std::function<void(const v1::EvolutionProgress&)>& on_progress =
          nullptr) {
    const v1::Population p =
        CreatePopulation(client_.get(), kSpecies, kSize, kSeed);
    v1::EvolveRequest request;
    request.set_population(p.name());
    request.set_generations(kGenerations);
    absl::Status status =
        client_->Evolve(request, [&](const v1::EvolutionProgress& progress) {
          if (on_progress) on_progress(progress);
          return true;
        });
    EXPECT_TRUE(status.ok()) << status;
    return Finished(p.name());
  }

  // The lineage of a population whose run has ended, checked to be whole:
  // every generation, every member evaluated, none failed.
  std::map<Position, Member> Finished(const std::string& population) {
    const std::vector<v1::Genome> genomes =
        AllGenomes(client_.get(), population);
    EXPECT_EQ(genomes.size(), static_cast<size_t>(kSize * (kGenerations + 1)));
    for (const v1::Genome& g : genomes) {
      EXPECT_EQ(g.state(), v1::DONE) << g.name() << " " << g.error();
    }
    return Lineage(genomes);
  }

  // The lineage the local workers breed (on a database of its own).
  std::map<Position, Member> LocalLineage() {
    const std::string db = MakeTempDir() + "/local.db";
    absl::StatusOr<EvodProcess> local = EvodProcess::Start(db, 2);
    EXPECT_TRUE(local.ok()) << local.status();
    if (!local.ok()) return {};
    std::unique_ptr<client::EvoClient> keep = std::move(client_);
    client_ = Connect(local->address());
    std::map<Position, Member> lineage = Breed();
    client_ = std::move(keep);
    return lineage;
  }

  std::vector<EvodProcess> evaluators_;
};

// A raw BatchEvaluate of `requests` against one evaluator.
grpc::Status BatchEvaluate(const std::string& address, const std::string& token,
                           const std::vector<v1::EvaluateRequest>& requests,
                           std::vector<v1::EvaluateResponse>* responses) {
  auto stub = v1::Evo::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(30));
  if (!token.empty()) context.AddMetadata("authorization", "Bearer " + token);
  auto stream = stub->BatchEvaluate(&context);
  for (const v1::EvaluateRequest& r : requests) stream->Write(r);
  stream->WritesDone();
  v1::EvaluateResponse response;
  while (stream->Read(&response)) responses->push_back(response);
  return stream->Finish();
}

std::vector<v1::EvaluateRequest> WalkerRequests(int count) {
  std::vector<v1::EvaluateRequest> requests;
  for (int i = 0; i < count; ++i) {
    v1::EvaluateRequest& r = requests.emplace_back();
    r.set_species(kSpecies);
    for (int g = 0; g < 17; ++g) r.add_genes(((i * 17 + g) * 37 % 101) / 100.0);
    r.set_tag(static_cast<uint64_t>(100 + i));
  }
  return requests;
}

std::string WriteFile(const std::string& path, const std::string& contents) {
  std::ofstream(path) << contents;
  return path;
}

TEST_F(EvodFleetTest, AnEvaluatorAnswersBatchEvaluateExactlyAsInProcess) {
  StartEvaluators(1);
  const std::vector<v1::EvaluateRequest> requests = WalkerRequests(40);
  std::vector<v1::EvaluateResponse> responses;
  ASSERT_TRUE(
      BatchEvaluate(evaluators_[0].address(), "", requests, &responses).ok());
  ASSERT_EQ(responses.size(), requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    EXPECT_EQ(responses[i].tag(), requests[i].tag());
    EXPECT_EQ(responses[i].error_code(), 0) << responses[i].error_message();
    const std::vector<double> genes(requests[i].genes().begin(),
                                    requests[i].genes().end());
    absl::StatusOr<sim::Evaluation> local =
        sim::Evaluate(kSpecies, genes, sim::DefaultSettings(2));
    ASSERT_TRUE(local.ok()) << local.status();
    EXPECT_EQ(responses[i].metrics().trace_hash(), local->trace_hash);
    EXPECT_EQ(responses[i].metrics().displacement(), local->displacement);
    EXPECT_EQ(responses[i].metrics().steps(), local->steps);
  }
}

TEST_F(EvodFleetTest, AnEvaluatorServesNothingElseButHealthAndReflection) {
  StartEvaluators(1);
  auto channel = grpc::CreateChannel(evaluators_[0].address(),
                                     grpc::InsecureChannelCredentials());
  auto stub = v1::Evo::NewStub(channel);
  grpc::ClientContext context;
  v1::CreatePopulationRequest request;
  request.set_species(kSpecies);
  request.set_size(10);
  v1::Population population;
  EXPECT_EQ(stub->CreatePopulation(&context, request, &population).error_code(),
            grpc::StatusCode::UNIMPLEMENTED);
  grpc::ClientContext evaluate_context;
  v1::EvaluateRequest one = WalkerRequests(1)[0];
  v1::EvaluateResponse answer;
  EXPECT_EQ(stub->Evaluate(&evaluate_context, one, &answer).error_code(),
            grpc::StatusCode::UNIMPLEMENTED);
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext health_context;
  grpc::health::v1::HealthCheckRequest check;
  grpc::health::v1::HealthCheckResponse serving;
  ASSERT_TRUE(health->Check(&health_context, check, &serving).ok());
  EXPECT_EQ(serving.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(EvodFleetTest, AnEvaluatorWithATokenFileServesOnlyCallsCarryingIt) {
  const std::string token = "fleet-token-0123456789abcdef";
  const std::string file = WriteFile(dir_ + "/token", token + "\n");
  StartEvaluators(1, {"--token-file", file}, Auth::kRequired);
  const std::vector<v1::EvaluateRequest> requests = WalkerRequests(2);
  for (const std::string& wrong : {std::string(), std::string("evo_other"),
                                   token.substr(1), token + "x"}) {
    std::vector<v1::EvaluateResponse> responses;
    const grpc::Status status =
        BatchEvaluate(evaluators_[0].address(), wrong, requests, &responses);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED)
        << "token \"" << wrong << "\": " << status.error_message();
    EXPECT_TRUE(responses.empty());
  }
  std::vector<v1::EvaluateResponse> responses;
  ASSERT_TRUE(
      BatchEvaluate(evaluators_[0].address(), token, requests, &responses)
          .ok());
  EXPECT_EQ(responses.size(), 2u);

  // A coordinator with the token breeds through it.
  StartCoordinator({"--evaluator-token-file", file});
  const std::map<Position, Member> lineage = Breed();
  EXPECT_EQ(lineage, LocalLineage());
}

TEST_F(EvodFleetTest, ACoordinatorTalksTlsToEvaluatorsItCanVerify) {
  const std::string cert = dir_ + "/cert.pem", key = dir_ + "/key.pem";
  const CommandResult made = MakeSelfSignedCertificate(cert, key);
  ASSERT_EQ(made.exit_code, 0) << made.err;
  StartEvaluators(1, {"--tls-cert", cert, "--tls-key", key});
  StartCoordinator({"--evaluator-ca", cert});
  EXPECT_EQ(Breed(), LocalLineage());
}

TEST_F(EvodFleetTest, BadCommandLinesAreRefusedNamingTheFlag) {
  const std::string token_file =
      WriteFile(dir_ + "/token", "0123456789abcdef0123");
  const std::string short_token = WriteFile(dir_ + "/short", "abc\n");
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"evaluator"}, "--token-file"},
      {{"evaluator", "--insecure-no-auth", "--token-file", token_file},
       "exclude each other"},
      {{"evaluator", "--insecure-no-auth", "--listen", "0.0.0.0:0"},
       "--insecure-no-auth is refused on 0.0.0.0:0"},
      {{"evaluator", "--token-file", short_token}, "--token-file"},
      {{"evaluator", "--token-file", dir_ + "/missing"}, "--token-file"},
      {{"evaluator", "--insecure-no-auth", "--workers", "0"}, "--workers"},
      {{"evaluator", "--insecure-no-auth", "--db", "x.db"},
       "unknown flag --db"},
      {{"--db", db_, "--insecure-no-auth", "--evaluator-token-file",
        token_file},
       "--evaluator-token-file goes with --evaluators"},
      {{"--db", db_, "--insecure-no-auth", "--evaluator-batch", "64"},
       "--evaluator-batch goes with --evaluators"},
      {{"--db", db_, "--insecure-no-auth", "--evaluators", "ipv4:127.0.0.1:1",
        "--evaluator-batch", "0"},
       "--evaluator-batch"},
      {{"--db", db_, "--insecure-no-auth", "--evaluators", ""},
       "--evaluators is empty"},
      {{"--db", db_, "--insecure-no-auth", "--evaluators", "ipv4:127.0.0.1:1",
        "--evaluator-deadline-ms", "5"},
       "--evaluator-deadline-ms"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {EvodPath()};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const CommandResult result = RunCommand(argv);
    EXPECT_EQ(result.exit_code, 2)
        << absl::StrJoin(c.args, " ") << ": " << result.err;
    EXPECT_THAT(result.err, HasSubstr(c.says)) << absl::StrJoin(c.args, " ");
  }
}

TEST_F(EvodFleetTest, OneOrThreeEvaluatorsBreedTheLocalWorkersLineage) {
  const std::map<Position, Member> local = LocalLineage();
  ASSERT_EQ(local.size(), static_cast<size_t>(kSize * (kGenerations + 1)));
  StartEvaluators(1);
  StartCoordinator();
  EXPECT_EQ(Breed(), local) << "one evaluator";

  server_->Stop();
  for (EvodProcess& e : evaluators_) e.Kill();
  evaluators_.clear();
  db_ = MakeTempDir() + "/three.db";
  StartEvaluators(3);
  StartCoordinator({"--metrics", "127.0.0.1:0"});
  EXPECT_EQ(Breed(), local) << "three evaluators";
  const Samples samples = Scrape(MetricsHostPort(server_->metrics_url()));
  EXPECT_GT(Get(samples, "evod_evaluator_batches_total"), 0);
  EXPECT_EQ(Get(samples, "evod_evaluator_retries_total"), 0);
  EXPECT_EQ(Get(samples, "evod_evaluations_total{species=\"walker2d\"}"),
            kSize * (kGenerations + 1));
  // GetServerStatus (evo status) shows the fleet too.
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  ASSERT_TRUE(status.has_fleet());
  EXPECT_TRUE(status.fleet().ready());
  EXPECT_EQ(status.fleet().batches_total(),
            Get(samples, "evod_evaluator_batches_total"));
  EXPECT_EQ(status.fleet().retries_total(), 0);
  EXPECT_EQ(status.workers(), 4);  // --workers: the batches in flight
}

TEST_F(EvodFleetTest, LocalWorkersReportNoFleet) {
  StartServer();
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  EXPECT_FALSE(status.has_fleet());
}

TEST_F(EvodFleetTest, AnEvaluatorKilledMidRunChangesNothing) {
  const std::map<Position, Member> local = LocalLineage();
  StartEvaluators(3);
  StartCoordinator({"--metrics", "127.0.0.1:0"});
  bool killed = false;
  const std::map<Position, Member> lineage =
      Breed([&](const v1::EvolutionProgress& p) {
        if (!killed && p.generation() >= 3) {
          evaluators_[1].Kill();
          killed = true;
        }
      });
  EXPECT_TRUE(killed);
  EXPECT_EQ(lineage, local);
}

TEST_F(EvodFleetTest, AHungEvaluatorsBatchesTimeOutAndGoElsewhere) {
  const std::map<Position, Member> local = LocalLineage();
  StartEvaluators(2);
  StartCoordinator(
      {"--metrics", "127.0.0.1:0", "--evaluator-deadline-ms", "100"});
  bool paused = false;
  const std::map<Position, Member> lineage =
      Breed([&](const v1::EvolutionProgress& p) {
        if (!paused && p.generation() >= 2) {
          evaluators_[0].Pause();
          paused = true;
        }
      });
  EXPECT_TRUE(paused);
  EXPECT_EQ(lineage, local);
  // round_robin kept sending batches to the hung one (its connection and
  // health stream stay open); each timed out and was retried on the other.
  const Samples samples = Scrape(MetricsHostPort(server_->metrics_url()));
  EXPECT_GT(GetOrZero(samples, "evod_evaluator_retries_total"), 0);
  EXPECT_GT(GetOrZero(samples,
                      "evod_evaluator_failures_total{code=\"DEADLINE_"
                      "EXCEEDED\"}"),
            0);
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  EXPECT_GT(status.fleet().failed_attempts_total(), 0);
  EXPECT_EQ(status.fleet().retries_total(),
            GetOrZero(samples, "evod_evaluator_retries_total"));
  evaluators_[0].Resume();
}

TEST_F(EvodFleetTest, ALostFleetStallsTheRunAndARestartFinishesIt) {
  const std::map<Position, Member> local = LocalLineage();
  StartEvaluators(1);
  const std::string address = evaluators_[0].address();
  StartCoordinator();
  const v1::Population p =
      CreatePopulation(client_.get(), kSpecies, kSize, kSeed);
  v1::EvolveRequest request;
  request.set_population(p.name());
  request.set_generations(kGenerations);
  request.set_detach(true);
  ASSERT_TRUE(
      client_
          ->Evolve(request, [](const v1::EvolutionProgress&) { return true; })
          .ok());
  // The fleet goes early in the run.
  evaluators_[0].Kill();
  absl::SleepFor(absl::Milliseconds(500));
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(stalled, client_->GetPopulation(get));
  EXPECT_LT(stalled.generation(), kGenerations);
  // Nothing failed for want of an evaluator.
  for (const v1::Genome& g : AllGenomes(client_.get(), p.name())) {
    EXPECT_NE(g.state(), v1::FAILED) << g.name() << " " << g.error();
  }
  // A coordinator waiting on a lost fleet still stops at once and cleanly.
  const absl::Time stop_started = absl::Now();
  EXPECT_EQ(server_->Stop(), 0);
  EXPECT_LT(absl::Now() - stop_started, absl::Seconds(5));

  // The evaluator comes back on its old address, then the coordinator: the
  // run resumes from the store and ends with the local lineage.
  evaluators_.clear();
  absl::StatusOr<EvodProcess> back =
      EvodProcess::StartEvaluator(1, {}, Auth::kInsecureNoAuth, address);
  ASSERT_TRUE(back.ok()) << back.status();
  evaluators_.push_back(*std::move(back));
  StartCoordinator();
  WaitIdle(client_.get(), p.name());
  EXPECT_EQ(Finished(p.name()), local);
}

}  // namespace
}  // namespace evo::testing

// Accounts and access against real evod processes: API tokens from
// `evod user add` (with the server running or not), revocation taking effect at
// the very next call, --insecure-no-auth only on loopback, and TLS with a
// self-signed certificate made here; population ownership and visibility
// (private ones do not exist for others, public ones are read-only for them);
// quotas (queued evaluations per user, population size) and genome creators.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "protos/health.grpc.pb.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

v1::EvaluateRequest WalkerRequest() {
  v1::EvaluateRequest request;
  request.set_species("walker2d");
  for (int i = 0; i < 17; ++i) request.add_genes(0.5);
  return request;
}

class EvodAuthTest : public EvodTest {
 protected:
  // Starts evod requiring tokens (plus `extra` flags).
  void StartSecure(std::vector<std::string> extra = {}) {
    absl::StatusOr<EvodProcess> server =
        EvodProcess::Start(db_, 1, std::move(extra), Auth::kRequired);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
  }

  // `evod user add NAME --db db_ [--create]`: the token it prints.
  std::string AddUser(const std::string& name, bool create = false) {
    std::vector<std::string> command = {EvodPath(), "user", "add", name,
                                        "--db", db_};
    if (create) command.push_back("--create");
    CommandResult added = RunCommand(command);
    EXPECT_EQ(added.exit_code, 0) << added.err;
    EXPECT_THAT(added.err, HasSubstr("shown only this once"));
    std::string token = added.out;
    if (!token.empty() && token.back() == '\n') token.pop_back();
    EXPECT_THAT(token, StartsWith("evo_"));
    return token;
  }

  CommandResult RevokeUser(const std::string& name) {
    return RunCommand({EvodPath(), "user", "revoke", name, "--db", db_});
  }

  std::unique_ptr<client::EvoClient> ConnectWith(
      client::ChannelOptions options) {
    options.default_timeout = absl::Seconds(60);
    absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
        client::EvoClient::Connect(server_->address(), options);
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? *std::move(c) : nullptr;
  }

  std::unique_ptr<client::EvoClient> ConnectWithToken(
      const std::string& token) {
    client::ChannelOptions options;
    options.bearer_token = token;
    return ConnectWith(options);
  }

  // The evo CLI against the server, with `env` ("NAME=value") set.
  CommandResult Evo(std::vector<std::string> args,
                    std::vector<std::string> env = {}) {
    std::vector<std::string> argv = {"/usr/bin/env"};
    argv.insert(argv.end(), env.begin(), env.end());
    argv.insert(argv.end(), {EVO_CLI_PATH, "--server", server_->address()});
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  }
};

void ExpectUnauthenticated(const absl::Status& status) {
  EXPECT_EQ(status.code(), absl::StatusCode::kUnauthenticated) << status;
}

// --token-file keeps the token out of the process list.
TEST_F(EvodAuthTest, TheCliReadsItsTokenFromAFile) {
  StartSecure();
  const std::string token = AddUser("alice");
  const std::string file = dir_ + "/token";
  {
    std::ofstream out(file);
    out << token << "\n";  // as `evod user add NAME > file` writes it
  }
  const CommandResult listed = Evo({"--token-file", file, "population", "list"});
  EXPECT_EQ(listed.exit_code, 0) << listed.err;
  const CommandResult missing =
      Evo({"--token-file", dir_ + "/none", "population", "list"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err,
              HasSubstr("--token-file: cannot read " + dir_ + "/none"));
  const CommandResult help = Evo({"--help"});
  EXPECT_THAT(help.out, HasSubstr("prefer $EVO_TOKEN or --token-file"));
}

TEST_F(EvodAuthTest, ACallWithoutATokenIsUnauthenticated) {
  StartSecure();
  std::unique_ptr<client::EvoClient> anonymous =
      ConnectWith(client::ChannelOptions());
  const absl::Status status = anonymous->Evaluate(WalkerRequest()).status();
  ExpectUnauthenticated(status);
  EXPECT_THAT(status.message(), HasSubstr("authorization: Bearer TOKEN"));
  ExpectUnauthenticated(anonymous->ListPopulations({}).status());
  ExpectUnauthenticated(anonymous->GetServerStatus().status());
  // Health checking stays open.
  auto health = grpc::health::v1::Health::NewStub(anonymous->channel());
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckResponse serving;
  ASSERT_TRUE(health->Check(&context, {}, &serving).ok());
  EXPECT_EQ(serving.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(EvodAuthTest, ABadOrMalformedTokenIsUnauthenticated) {
  StartSecure();
  AddUser("alice");
  const absl::Status bad = ConnectWithToken("evo_not-a-real-token")
                               ->Evaluate(WalkerRequest())
                               .status();
  ExpectUnauthenticated(bad);
  EXPECT_THAT(bad.message(), HasSubstr("unknown or revoked"));
  // Not "Bearer TOKEN".
  auto stub = v1::Evo::NewStub(grpc::CreateChannel(
      server_->address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.AddMetadata("authorization", "Basic YWxpY2U6c2VjcmV0");
  v1::EvaluateResponse response;
  const grpc::Status malformed =
      stub->Evaluate(&context, WalkerRequest(), &response);
  EXPECT_EQ(malformed.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(malformed.error_message(), HasSubstr("malformed"));
}

// `evod user add` while the server runs; the token works at once, for the C++
// client and the CLI (--token and $EVO_TOKEN); revoking it stops the very next
// call.
TEST_F(EvodAuthTest, AUserAddedWhileServingCanCallUntilRevoked) {
  StartSecure();
  const std::string token = AddUser("alice");
  std::unique_ptr<client::EvoClient> alice = ConnectWithToken(token);
  ASSERT_OK_AND_ASSIGN(evaluated, alice->Evaluate(WalkerRequest()));
  EXPECT_TRUE(evaluated.has_metrics());
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 1);
  ASSERT_THAT(p.name(), StartsWith("populations/"));
  ASSERT_OK_AND_ASSIGN(listed, alice->ListPopulations({}));
  ASSERT_EQ(listed.populations_size(), 1);
  EXPECT_EQ(listed.populations(0).name(), p.name());

  CommandResult by_flag = Evo({"--token", token, "population", "list"});
  EXPECT_EQ(by_flag.exit_code, 0) << by_flag.err;
  EXPECT_THAT(by_flag.out, HasSubstr(p.name()));
  CommandResult by_env =
      Evo({"population", "show", p.name()}, {"EVO_TOKEN=" + token});
  EXPECT_EQ(by_env.exit_code, 0) << by_env.err;
  CommandResult without = Evo({"population", "list"});
  EXPECT_EQ(without.exit_code, 1);
  EXPECT_THAT(without.err, StartsWith("evo: UNAUTHENTICATED: "));

  CommandResult revoked = RevokeUser("alice");
  ASSERT_EQ(revoked.exit_code, 0) << revoked.err;
  ExpectUnauthenticated(alice->ListPopulations({}).status());
  ExpectUnauthenticated(alice->Evaluate(WalkerRequest()).status());
  CommandResult after = Evo({"--token", token, "population", "list"});
  EXPECT_EQ(after.exit_code, 1);
  EXPECT_THAT(after.err, StartsWith("evo: UNAUTHENTICATED: "));

  // Re-adding alice gives a new token; the old one stays dead.
  const std::string again = AddUser("alice");
  EXPECT_NE(again, token);
  EXPECT_TRUE(ConnectWithToken(again)->ListPopulations({}).ok());
  ExpectUnauthenticated(alice->ListPopulations({}).status());
}

// Users added while the server is busy writing (an evolution run): the second
// writer waits its turn, and both sides finish. The run is far longer than the
// test and ends only when cancelled after the last user is added, so every add
// overlaps it however slow the machine is.
TEST_F(EvodAuthTest, UsersAreAddedWhileARunWrites) {
  StartSecure();
  std::unique_ptr<client::EvoClient> alice = ConnectWithToken(AddUser("alice"));
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 100, 2);
  std::atomic<int64_t> generation{0};
  std::atomic<bool> done{false};
  v1::EvolutionProgress last;
  absl::Status run_status;
  std::thread run([&] {
    v1::EvolveRequest request;
    request.set_population(p.name());
    request.set_generations(10000);
    run_status = alice->Evolve(request, [&](const v1::EvolutionProgress& m) {
      last = m;
      generation = m.generation();
      return true;
    });
    done = true;
  });
  // Bounded: the run writes its first generation within a minute.
  for (int i = 0; i < 600 && generation < 1 && !done; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_GE(generation.load(), 1) << run_status;
  std::vector<std::string> tokens;
  for (int i = 0; i < 4; ++i) tokens.push_back(AddUser(absl::StrCat("u", i)));
  EXPECT_FALSE(done) << "the run ended before it was cancelled";
  v1::CancelEvolutionRequest cancel;
  cancel.set_population(p.name());
  EXPECT_TRUE(alice->CancelEvolution(cancel).ok());
  run.join();
  EXPECT_TRUE(run_status.ok()) << run_status;
  EXPECT_GE(last.generation(), generation.load());
  EXPECT_LT(last.generation(), 10000);
  for (const std::string& token : tokens) {
    EXPECT_TRUE(ConnectWithToken(token)->ListPopulations({}).ok());
  }
}

// Without a server the admin command opens the database itself, and creates
// it only when told to (--create): a mistyped --db is an error, not a new
// empty database.
TEST_F(EvodAuthTest, AUserAddedBeforeTheServerStartsCanCall) {
  CommandResult uncreated =
      RunCommand({EvodPath(), "user", "add", "bob", "--db", db_});
  EXPECT_EQ(uncreated.exit_code, 1);
  EXPECT_THAT(uncreated.err,
              HasSubstr(absl::StrCat("no database at ", db_,
                                     " (give --db PATH of evod's database, "
                                     "or --create to make a new one)")));
  EXPECT_TRUE(uncreated.out.empty());
  EXPECT_NE(access(db_.c_str(), F_OK), 0) << "created anyway";
  EXPECT_EQ(RevokeUser("bob").exit_code, 1);
  EXPECT_EQ(RunCommand({EvodPath(), "user", "list", "--db", db_}).exit_code, 1);
  const std::string token = AddUser("bob", /*create=*/true);
  CommandResult twice =
      RunCommand({EvodPath(), "user", "add", "bob", "--db", db_});
  EXPECT_EQ(twice.exit_code, 1);
  EXPECT_THAT(twice.err, HasSubstr("ALREADY_EXISTS"));
  EXPECT_TRUE(twice.out.empty());
  CommandResult missing = RevokeUser("carol");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("NOT_FOUND"));
  StartSecure();
  EXPECT_TRUE(ConnectWithToken(token)->Evaluate(WalkerRequest()).ok());
}

// `evod user list` beside a running server: names, creation times and
// revocations, never a token.
TEST_F(EvodAuthTest, UserListShowsEveryUserAndWhetherItIsRevoked) {
  StartSecure();
  const std::string alice = AddUser("alice");
  AddUser("bob");
  ASSERT_EQ(RevokeUser("bob").exit_code, 0);
  CommandResult listed = RunCommand({EvodPath(), "user", "list", "--db", db_});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  const std::vector<std::string> lines =
      absl::StrSplit(absl::StripSuffix(listed.out, "\n"), '\n');
  ASSERT_EQ(lines.size(), 3u) << listed.out;
  EXPECT_THAT(lines[0], StartsWith("NAME "));
  EXPECT_THAT(lines[1], StartsWith("alice "));
  EXPECT_THAT(lines[1], ::testing::EndsWith(" active"));
  EXPECT_THAT(lines[2], StartsWith("bob "));
  EXPECT_THAT(lines[2], HasSubstr(" revoked 20"));
  EXPECT_THAT(listed.out, Not(HasSubstr(alice)));
  EXPECT_THAT(listed.err, HasSubstr("2 users in"));
  // The server still serves alice.
  EXPECT_TRUE(ConnectWithToken(alice)->ListPopulations({}).ok());
}

TEST_F(EvodAuthTest, ThePythonExampleSendsItsToken) {
  StartSecure();
  const std::string token = AddUser("py");
  const std::vector<std::string> example = {
      "/usr/bin/python3", EVO_SOURCE_DIR "/client/python/example.py",
      "--server",         server_->address(),
      "--generations",    "1",
      "--stubs",          EVO_PY_STUBS};
  CommandResult refused = RunCommand(example);
  EXPECT_EQ(refused.exit_code, 1) << refused.out;
  EXPECT_THAT(refused.err, HasSubstr("UNAUTHENTICATED"));
  std::vector<std::string> with_token = example;
  with_token.insert(with_token.end(), {"--token", token});
  CommandResult run = RunCommand(with_token);
  EXPECT_EQ(run.exit_code, 0) << run.err << run.out;
  EXPECT_THAT(run.out, HasSubstr("best genomes/"));
}

TEST_F(EvodAuthTest, InsecureNoAuthIsRefusedOffLoopback) {
  for (const std::string listen : {"0.0.0.0:0", "[::]:0", "10.1.2.3:0"}) {
    CommandResult run = RunCommand(
        {EvodPath(), "--db", db_, "--listen", listen, "--insecure-no-auth"});
    EXPECT_EQ(run.exit_code, 2) << listen << ": " << run.err;
    EXPECT_THAT(run.err,
                HasSubstr("--insecure-no-auth is refused on " + listen));
  }
  for (const std::string listen : {"127.0.0.2:0", "[::1]:0", "localhost:0"}) {
    absl::StatusOr<EvodProcess> server =
        EvodProcess::Start(db_, 1, {"--listen", listen}, Auth::kInsecureNoAuth);
    EXPECT_TRUE(server.ok()) << listen << ": " << server.status();
  }
}

// A self-signed certificate for localhost and 127.0.0.1, made with openssl.
class EvodTlsTest : public EvodAuthTest {
 protected:
  void SetUp() override {
    EvodAuthTest::SetUp();
    cert_ = dir_ + "/cert.pem";
    key_ = dir_ + "/key.pem";
    CommandResult made = MakeSelfSignedCertificate(cert_, key_);
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }

  std::string PemOf(const std::string& path) {
    CommandResult cat = RunCommand({"/bin/cat", path});
    return cat.out;
  }

  std::string cert_, key_;
};

// A key that is not the certificate's, a file that is no key and one that is
// no certificate: each refused at start, naming the file at fault.
TEST_F(EvodTlsTest, AMismatchedOrUnreadableKeyPairSaysWhichFile) {
  const std::string other_cert = dir_ + "/other-cert.pem";
  const std::string other_key = dir_ + "/other-key.pem";
  ASSERT_EQ(MakeSelfSignedCertificate(other_cert, other_key).exit_code, 0);
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--tls-cert", cert_, "--tls-key", other_key},
       "--tls-key " + other_key + " does not match the certificate in "
       "--tls-cert " + cert_},
      {{"--tls-cert", cert_, "--tls-key", cert_},
       "--tls-key " + cert_ + " holds no PEM private key"},
      {{"--tls-cert", key_, "--tls-key", key_},
       "--tls-cert " + key_ + " holds no PEM certificate"},
  };
  for (const auto& [flags, message] : cases) {
    std::vector<std::string> argv = {"/usr/bin/timeout", "20", EvodPath(),
                                     "--db", db_, "--listen", "127.0.0.1:0"};
    argv.insert(argv.end(), flags.begin(), flags.end());
    const CommandResult run = RunCommand(argv);
    EXPECT_EQ(run.exit_code, 1) << run.out;
    EXPECT_THAT(run.err, HasSubstr(message));
    EXPECT_THAT(run.err, Not(HasSubstr("cannot listen")));
  }
}

TEST_F(EvodTlsTest, ATlsRoundTripWorksAndPlaintextFails) {
  StartSecure({"--tls-cert", cert_, "--tls-key", key_});
  const std::string token = AddUser("alice");
  client::ChannelOptions tls;
  tls.use_tls = true;
  tls.tls_root_certificates_pem = PemOf(cert_);
  tls.bearer_token = token;
  std::unique_ptr<client::EvoClient> secure = ConnectWith(tls);
  ASSERT_OK_AND_ASSIGN(evaluated, secure->Evaluate(WalkerRequest()));
  EXPECT_TRUE(evaluated.has_metrics());
  // TLS without a token is still UNAUTHENTICATED.
  tls.bearer_token.clear();
  ExpectUnauthenticated(ConnectWith(tls)->Evaluate(WalkerRequest()).status());

  client::ChannelOptions plaintext;
  plaintext.bearer_token = token;
  plaintext.default_timeout = absl::Seconds(5);
  const absl::Status refused =
      ConnectWith(plaintext)->Evaluate(WalkerRequest()).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kUnavailable) << refused;

  CommandResult cli =
      Evo({"--tls-ca", cert_, "--token", token, "population", "list"});
  EXPECT_EQ(cli.exit_code, 0) << cli.err;
  // No connection is made at all: the CLI's own "cannot reach" exit.
  CommandResult cli_plain = Evo({"--token", token, "population", "list"});
  EXPECT_EQ(cli_plain.exit_code, 3);
  EXPECT_THAT(cli_plain.err,
              StartsWith(absl::StrCat("evo: cannot reach evod at ",
                                      server_->address(), " (is it running?")));
}

TEST_F(EvodTlsTest, TlsWithInsecureNoAuthIsStillLoopbackOnly) {
  CommandResult run = RunCommand({EvodPath(), "--db", db_, "--listen",
                                  "0.0.0.0:0", "--tls-cert", cert_, "--tls-key",
                                  key_, "--insecure-no-auth"});
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_THAT(run.err, HasSubstr("loopback"));
  // On loopback it serves TLS without tokens.
  absl::StatusOr<EvodProcess> server =
      EvodProcess::Start(db_, 1, {"--tls-cert", cert_, "--tls-key", key_});
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = std::make_unique<EvodProcess>(*std::move(server));
  client::ChannelOptions tls;
  tls.use_tls = true;
  tls.tls_root_certificates_pem = PemOf(cert_);
  EXPECT_TRUE(ConnectWith(tls)->Evaluate(WalkerRequest()).ok());
}

// --- Population ownership and visibility -------------------------------------

class EvodAccessTest : public EvodAuthTest {
 protected:
  void SetUp() override {
    EvodAuthTest::SetUp();
    StartSecure();
    alice_token_ = AddUser("alice");
    alice_ = ConnectWithToken(alice_token_);
    bob_ = ConnectWithToken(AddUser("bob"));
  }

  v1::Population Create(client::EvoClient* c, v1::Visibility visibility) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(4);
    request.set_seed(1);
    request.set_visibility(visibility);
    absl::StatusOr<v1::Population> p = c->CreatePopulation(request);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : v1::Population();
  }

  // A genome of alice's public population, of her private one, and of bob's
  // own (private) population.
  struct ThreeGenomes {
    std::string alices, secret, bobs;
    v1::Population own;
  };
  ThreeGenomes MakeThreeGenomes() {
    const v1::Population pub = Create(alice_.get(), v1::PUBLIC);
    const v1::Population priv = Create(alice_.get(), v1::PRIVATE);
    ThreeGenomes g;
    g.own = Create(bob_.get(), v1::PRIVATE);
    g.alices = AllGenomes(alice_.get(), pub.name()).at(0).name();
    g.secret = AllGenomes(alice_.get(), priv.name()).at(0).name();
    g.bobs = AllGenomes(bob_.get(), g.own.name()).at(0).name();
    return g;
  }

  static std::string Id(const std::string& name) {
    return name.substr(name.find('/') + 1);
  }

  std::string alice_token_;
  std::unique_ptr<client::EvoClient> alice_;
  std::unique_ptr<client::EvoClient> bob_;
};

constexpr char kMissingPopulation[] = "populations/999";
constexpr char kMissingGenome[] = "genomes/999999";

// NOT_FOUND with the message a never-existing `missing` gets, but naming
// `name`.
void ExpectLikeMissing(const absl::Status& hidden, const absl::Status& missing,
                       const std::string& name, const std::string& missing_id) {
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound) << missing;
  EXPECT_EQ(hidden.code(), absl::StatusCode::kNotFound) << hidden;
  std::string expected(missing.message());
  const std::string id = name.substr(name.find('/') + 1);
  expected.replace(expected.find(missing_id), missing_id.size(), id);
  EXPECT_EQ(hidden.message(), expected);
}

void ExpectDenied(const absl::Status& status) {
  EXPECT_EQ(status.code(), absl::StatusCode::kPermissionDenied) << status;
  EXPECT_THAT(status.message(), HasSubstr("only its owner (alice) can"));
}

v1::EvolutionProgress Watch(client::EvoClient* c, const std::string& name,
                            absl::Status* status) {
  v1::WatchEvolutionRequest request;
  request.set_population(name);
  v1::EvolutionProgress last;
  *status = c->WatchEvolution(request, [&](const v1::EvolutionProgress& p) {
    last = p;
    return true;
  });
  return last;
}

// Every population-level call of a stranger on alice's private population
// fails exactly as on a population that never existed.
TEST_F(EvodAccessTest, APrivatePopulationDoesNotExistForOthers) {
  const v1::Population p = Create(alice_.get(), v1::VISIBILITY_UNSPECIFIED);
  EXPECT_EQ(p.owner(), "alice");
  EXPECT_EQ(p.visibility(), v1::PRIVATE);
  auto both = [&](auto call) {
    ExpectLikeMissing(call(p.name()), call(kMissingPopulation), p.name(),
                      "999");
  };
  both([&](const std::string& n) {
    v1::GetPopulationRequest r;
    r.set_name(n);
    return bob_->GetPopulation(r).status();
  });
  both([&](const std::string& n) {
    v1::ListGenomesRequest r;
    r.set_population(n);
    return bob_->ListGenomes(r).status();
  });
  both([&](const std::string& n) {
    v1::ListGenerationStatsRequest r;
    r.set_population(n);
    return bob_->ListGenerationStats(r).status();
  });
  both([&](const std::string& n) {
    absl::Status status;
    Watch(bob_.get(), n, &status);
    return status;
  });
  both([&](const std::string& n) {
    v1::EvolveRequest r;
    r.set_population(n);
    r.set_generations(1);
    return bob_->Evolve(r, [](const v1::EvolutionProgress&) { return true; });
  });
  both([&](const std::string& n) {
    v1::SubmitGenomesRequest r;
    r.set_population(n);
    *r.add_genomes()->mutable_genes() = WalkerRequest().genes();
    return bob_->SubmitGenomes(r).status();
  });
  both([&](const std::string& n) {
    v1::CancelEvolutionRequest r;
    r.set_population(n);
    return bob_->CancelEvolution(r).status();
  });
  both([&](const std::string& n) {
    v1::DeletePopulationRequest r;
    r.set_name(n);
    return bob_->DeletePopulation(r).status();
  });
  ASSERT_OK_AND_ASSIGN(bobs, bob_->ListPopulations({}));
  EXPECT_EQ(bobs.populations_size(), 0);
  ASSERT_OK_AND_ASSIGN(alices, alice_->ListPopulations({}));
  EXPECT_EQ(alices.populations_size(), 1);
}

// The same for its genomes: each call fails as on a genome that never existed.
TEST_F(EvodAccessTest, APrivatePopulationsGenomesDoNotExistForOthers) {
  const v1::Population p = Create(alice_.get(), v1::PRIVATE);
  const v1::Population own = Create(bob_.get(), v1::PRIVATE);
  const std::string genome = AllGenomes(alice_.get(), p.name()).at(0).name();
  const std::string bobs = AllGenomes(bob_.get(), own.name()).at(0).name();
  auto both = [&](auto call) {
    ExpectLikeMissing(call(genome), call(kMissingGenome), genome, "999999");
  };
  both([&](const std::string& n) {
    v1::GetGenomeRequest r;
    r.set_name(n);
    return bob_->GetGenome(r).status();
  });
  both([&](const std::string& n) {
    v1::GetTraceRequest r;
    r.set_genome(n);
    return bob_->FetchTrace(r).status();
  });
  both([&](const std::string& n) {
    v1::MutateRequest r;
    r.set_parent(n);
    return bob_->Mutate(r).status();
  });
  both([&](const std::string& n) {
    v1::GetLineageRequest r;
    r.set_genome(n);
    return bob_->GetLineage(r).status();
  });
  both([&](const std::string& n) {
    v1::CrossoverRequest r;
    r.add_parents(bobs);
    r.add_parents(n);
    return bob_->Crossover(r).status();
  });
  // Alice herself may do all of it.
  v1::MutateRequest mutate;
  mutate.set_parent(genome);
  EXPECT_TRUE(alice_->Mutate(mutate).ok());
  v1::GetTraceRequest trace;
  trace.set_genome(genome);
  EXPECT_TRUE(alice_->FetchTrace(trace).ok());
}

// Bob reads alice's public population; every change is PERMISSION_DENIED.
TEST_F(EvodAccessTest, APublicPopulationIsReadOnlyForOthers) {
  const v1::Population p = Create(alice_.get(), v1::PUBLIC);
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(seen, bob_->GetPopulation(get));
  EXPECT_EQ(seen.owner(), "alice");
  EXPECT_EQ(seen.visibility(), v1::PUBLIC);
  ASSERT_OK_AND_ASSIGN(listed, bob_->ListPopulations({}));
  ASSERT_EQ(listed.populations_size(), 1);
  const std::vector<v1::Genome> genomes = AllGenomes(bob_.get(), p.name());
  ASSERT_EQ(genomes.size(), 4u);
  v1::GetTraceRequest trace;
  trace.set_genome(genomes[0].name());
  EXPECT_TRUE(bob_->FetchTrace(trace).ok());
  absl::Status watched;
  Watch(bob_.get(), p.name(), &watched);
  EXPECT_TRUE(watched.ok()) << watched;
  v1::ListGenerationStatsRequest stats;
  stats.set_population(p.name());
  ASSERT_OK_AND_ASSIGN(generations, bob_->ListGenerationStats(stats));
  EXPECT_EQ(generations.generations_size(), 1);

  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(1);
  ExpectDenied(
      bob_->Evolve(evolve, [](const v1::EvolutionProgress&) { return true; }));
  v1::SubmitGenomesRequest submit;
  submit.set_population(p.name());
  *submit.add_genomes()->mutable_genes() = WalkerRequest().genes();
  ExpectDenied(bob_->SubmitGenomes(submit).status());
  v1::CancelEvolutionRequest cancel;
  cancel.set_population(p.name());
  ExpectDenied(bob_->CancelEvolution(cancel).status());
  v1::DeletePopulationRequest del;
  del.set_name(p.name());
  ExpectDenied(bob_->DeletePopulation(del).status());
  v1::MutateRequest mutate;
  mutate.set_parent(genomes[0].name());
  ExpectDenied(bob_->Mutate(mutate).status());

  // Alice may: the denied calls changed nothing.
  EXPECT_EQ(AllGenomes(alice_.get(), p.name()).size(), 4u);
  EXPECT_EQ(Evolve(alice_.get(), p.name(), 1).generation(), 1);
  EXPECT_TRUE(alice_->SubmitGenomes(submit).ok());
  EXPECT_TRUE(alice_->Mutate(mutate).ok());
  EXPECT_TRUE(alice_->CancelEvolution(cancel).ok());
  EXPECT_TRUE(alice_->DeletePopulation(del).ok());
}

// Children go into the first parent's population: bob may cross alice's public
// genome into his own population, not into hers. Lineage leaves out ancestors
// the caller cannot read.
TEST_F(EvodAccessTest, CrossoverWritesTheFirstParentsPopulation) {
  const ThreeGenomes g = MakeThreeGenomes();
  const std::string &alices = g.alices, &secret = g.secret, &bobs = g.bobs;
  const v1::Population& own = g.own;
  v1::CrossoverRequest cross;
  cross.add_parents(bobs);
  cross.add_parents(alices);
  ASSERT_OK_AND_ASSIGN(made, bob_->Crossover(cross));
  ASSERT_EQ(made.children_size(), 1);
  EXPECT_EQ(made.children(0).population(), own.name());
  cross.clear_parents();
  cross.add_parents(alices);
  cross.add_parents(bobs);
  ExpectDenied(bob_->Crossover(cross).status());

  // A public child of a public and a private parent: bob sees one ancestor.
  cross.clear_parents();
  cross.add_parents(alices);
  cross.add_parents(secret);
  ASSERT_OK_AND_ASSIGN(mixed, alice_->Crossover(cross));
  v1::GetLineageRequest lineage;
  lineage.set_genome(mixed.children(0).name());
  lineage.set_depth(1);
  ASSERT_OK_AND_ASSIGN(for_bob, bob_->GetLineage(lineage));
  ASSERT_EQ(for_bob.ancestors_size(), 1);
  EXPECT_EQ(for_bob.ancestors(0).name(), alices);
  ASSERT_OK_AND_ASSIGN(for_alice, alice_->GetLineage(lineage));
  EXPECT_EQ(for_alice.ancestors_size(), 2);
}

// Transplant writes the body's population and reads the motor's: bob may
// clip alice's public genome's behaviour onto his own figure, not onto hers,
// and not from her private one (the same NOT_FOUND as any unreadable genome).
TEST_F(EvodAccessTest, TransplantWritesTheBodysPopulationAndReadsTheMotors) {
  const ThreeGenomes g = MakeThreeGenomes();
  const std::string &alices = g.alices, &secret = g.secret, &bobs = g.bobs;
  const v1::Population& own = g.own;
  v1::TransplantRequest request;
  request.set_body(bobs);
  request.set_motor(alices);
  ASSERT_OK_AND_ASSIGN(made, bob_->Transplant(request));
  EXPECT_EQ(made.child().population(), own.name());
  EXPECT_EQ(made.child().creator(), "bob");
  request.set_body(alices);
  request.set_motor(bobs);
  ExpectDenied(bob_->Transplant(request).status());
  request.set_body(bobs);
  request.set_motor(secret);
  const absl::Status hidden = bob_->Transplant(request).status();
  EXPECT_EQ(hidden.code(), absl::StatusCode::kNotFound) << hidden;
  EXPECT_EQ(AllGenomes(bob_.get(), own.name()).size(), 5u);  // 4 + the one made
}

// The CLI: --visibility, and owner and visibility in its human output.
TEST_F(EvodAccessTest, TheCliCreatesAndShowsVisibility) {
  CommandResult created =
      Evo({"--token", alice_token_, "population", "create", "--species",
           "walker2d", "--size", "4", "--seed", "1", "--visibility", "public"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  EXPECT_THAT(created.out, HasSubstr("owner"));
  EXPECT_THAT(created.out, HasSubstr("alice"));
  EXPECT_THAT(created.out, HasSubstr("public"));
  CommandResult listed = Evo({"--token", alice_token_, "population", "list"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_THAT(listed.out, HasSubstr("VISIBILITY"));
  EXPECT_THAT(listed.out, HasSubstr("public"));
  CommandResult bad =
      Evo({"--token", alice_token_, "population", "create", "--species",
           "walker2d", "--size", "4", "--seed", "1", "--visibility", "secret"});
  EXPECT_NE(bad.exit_code, 0);
}

// --- Quotas ------------------------------------------------------------------

// evod --max-queued-per-user 50 --max-population-size 100
// --max-populations-per-user 8 --max-trace-mb-per-user 2, users alice and bob.
class EvodQuotaTest : public EvodAuthTest {
 protected:
  void SetUp() override {
    EvodAuthTest::SetUp();
    StartSecure({"--max-queued-per-user", "50", "--max-population-size", "100",
                 "--max-populations-per-user", "8", "--max-trace-mb-per-user",
                 "2"});
    alice_ = ConnectWithToken(AddUser("alice"));
    bob_ = ConnectWithToken(AddUser("bob"));
  }

  // Slow evaluations (120 s at 1000 steps/s, about 25 ms each with one
  // worker) keep a population's genomes queued for a second or so.
  static absl::StatusOr<v1::Population> Create(client::EvoClient* c, int size,
                                               bool slow = false) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(size);
    request.set_seed(3);
    if (slow) {
      request.mutable_settings()->set_duration_s(120);
      request.mutable_settings()->set_steps_per_second(1000);
    }
    return c->CreatePopulation(request);
  }

  int PopulationCount(client::EvoClient* c) {
    absl::StatusOr<v1::ListPopulationsResponse> listed = c->ListPopulations({});
    EXPECT_TRUE(listed.ok()) << listed.status();
    return listed.ok() ? listed->populations_size() : -1;
  }

  std::unique_ptr<client::EvoClient> alice_;
  std::unique_ptr<client::EvoClient> bob_;
};

void ExpectQueueFull(const absl::Status& status) {
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted) << status;
  EXPECT_THAT(status.message(), HasSubstr("user alice has"));
  EXPECT_THAT(status.message(),
              HasSubstr("the limit is 50 (evod --max-queued-per-user)"));
}

TEST_F(EvodQuotaTest, CreatingPastTheQueueCapIsRefusedForThatUserOnly) {
  ASSERT_OK_AND_ASSIGN(first, Create(alice_.get(), 40, /*slow=*/true));
  ExpectQueueFull(Create(alice_.get(), 40).status());
  EXPECT_EQ(PopulationCount(alice_.get()), 1);  // nothing was created
  // bob's queue is his own.
  ASSERT_OK_AND_ASSIGN(bobs, Create(bob_.get(), 40));
  EXPECT_EQ(bobs.owner(), "bob");
  // Once alice's first population is evaluated her queue is empty again.
  WaitIdle(alice_.get(), first.name());
  ASSERT_OK_AND_ASSIGN(second, Create(alice_.get(), 40));
  EXPECT_EQ(PopulationCount(alice_.get()), 2);
}

// Runs `call` on `threads` threads released together; returns how many
// succeeded, and checks that every failure is RESOURCE_EXHAUSTED.
int SucceededConcurrently(int threads, const std::function<absl::Status()>& call) {
  std::atomic<int> ready{0}, succeeded{0};
  std::atomic<bool> go{false};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      ++ready;
      while (!go) std::this_thread::yield();
      const absl::Status status = call();
      if (status.ok()) {
        ++succeeded;
      } else {
        EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted)
            << status;
      }
    });
  }
  while (ready < threads) std::this_thread::yield();
  go = true;
  for (std::thread& t : pool) t.join();
  return succeeded;
}

// The quota is checked inside the write transaction: of 20 concurrent
// CreatePopulation calls of 20 slow genomes under a cap of 50, exactly two
// fit, however the calls interleave.
TEST_F(EvodQuotaTest, ConcurrentCreatesPastTheQueueCapAdmitExactlyWhatFits) {
  const int succeeded = SucceededConcurrently(20, [&] {
    return Create(alice_.get(), 20, /*slow=*/true).status();
  });
  EXPECT_EQ(succeeded, 2);
  EXPECT_EQ(PopulationCount(alice_.get()), 2);
}

TEST_F(EvodQuotaTest, ConcurrentCreatesPastThePopulationCapAdmitExactlyWhatFits) {
  const int succeeded = SucceededConcurrently(
      16, [&] { return Create(bob_.get(), 2).status(); });
  EXPECT_EQ(succeeded, 8);
  EXPECT_EQ(PopulationCount(bob_.get()), 8);
  const absl::Status ninth = Create(bob_.get(), 2).status();
  EXPECT_EQ(ninth.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(ninth.message(),
            "user bob has 8 populations; the limit is 8 "
            "(evod --max-populations-per-user)");
  // alice's count is her own.
  EXPECT_TRUE(Create(alice_.get(), 2).ok());
}

TEST_F(EvodQuotaTest, EvolvingPastTheQueueCapIsRefused) {
  ASSERT_OK_AND_ASSIGN(idle, Create(alice_.get(), 20));
  WaitIdle(alice_.get(), idle.name());
  ASSERT_OK_AND_ASSIGN(busy, Create(alice_.get(), 40, /*slow=*/true));
  v1::EvolveRequest evolve;
  evolve.set_population(idle.name());
  evolve.set_generations(1);
  ExpectQueueFull(alice_->Evolve(
      evolve, [](const v1::EvolutionProgress&) { return true; }));
  v1::GetPopulationRequest get;
  get.set_name(idle.name());
  ASSERT_OK_AND_ASSIGN(unchanged, alice_->GetPopulation(get));
  EXPECT_EQ(unchanged.target_generation(), 0);
  WaitIdle(alice_.get(), busy.name());
  EXPECT_EQ(Evolve(alice_.get(), idle.name(), 1).generation(), 1);
}

// Submit and Mutate past the cap are refused and add nothing; within it the
// new genomes name their creator.
// A trace larger than the user's trace budget is refused before any work,
// naming the flag; a display-sized one is not.
TEST_F(EvodQuotaTest, AnEvaluationsTraceIsBoundedByTheFlag) {
  v1::EvaluateRequest huge = WalkerRequest();
  huge.set_include_trace(true);
  huge.mutable_settings()->set_duration_s(120);
  huge.mutable_settings()->set_steps_per_second(1000);
  huge.mutable_settings()->set_frame_rate(1000);
  const absl::Status refused = alice_->Evaluate(huge).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted) << refused;
  EXPECT_THAT(refused.message(), HasSubstr("(evod --max-trace-mb-per-user;"));
  EXPECT_THAT(refused.message(), HasSubstr("the limit is 2.0 MiB"));
  v1::EvaluateRequest small = WalkerRequest();
  small.set_include_trace(true);
  ASSERT_OK_AND_ASSIGN(evaluated, alice_->Evaluate(small));
  EXPECT_GT(evaluated.trace().times_size(), 100);
  huge.set_include_trace(false);  // the same motion without a trace is fine
  EXPECT_TRUE(alice_->Evaluate(huge).ok());
}

TEST_F(EvodQuotaTest, SubmitAndMutateCountAgainstTheCapAndRecordTheCreator) {
  ASSERT_OK_AND_ASSIGN(p, Create(alice_.get(), 10));
  WaitIdle(alice_.get(), p.name());
  v1::SubmitGenomesRequest submit;
  submit.set_population(p.name());
  for (int i = 0; i < 51; ++i) {
    *submit.add_genomes()->mutable_genes() = WalkerRequest().genes();
  }
  ExpectQueueFull(alice_->SubmitGenomes(submit).status());
  EXPECT_EQ(AllGenomes(alice_.get(), p.name()).size(), 10u);
  submit.mutable_genomes()->DeleteSubrange(0, 48);
  ASSERT_OK_AND_ASSIGN(submitted, alice_->SubmitGenomes(submit));
  ASSERT_EQ(submitted.genomes_size(), 3);
  EXPECT_EQ(submitted.genomes(0).creator(), "alice");
  v1::MutateRequest mutate;
  mutate.set_parent(submitted.genomes(0).name());
  mutate.set_count(51);
  ExpectQueueFull(alice_->Mutate(mutate).status());
  EXPECT_EQ(AllGenomes(alice_.get(), p.name()).size(), 13u);
  mutate.set_count(2);
  ASSERT_OK_AND_ASSIGN(mutated, alice_->Mutate(mutate));
  ASSERT_EQ(mutated.children_size(), 2);
  EXPECT_EQ(mutated.children(1).creator(), "alice");
  v1::CrossoverRequest cross;
  cross.add_parents(submitted.genomes(0).name());
  cross.add_parents(submitted.genomes(1).name());
  ASSERT_OK_AND_ASSIGN(crossed, alice_->Crossover(cross));
  EXPECT_EQ(crossed.children(0).creator(), "alice");
  // Random and bred genomes have no creator.
  EXPECT_EQ(AllGenomes(alice_.get(), p.name()).at(0).creator(), "");
}

TEST_F(EvodQuotaTest, APopulationBeyondTheSizeLimitIsResourceExhausted) {
  const absl::Status big = Create(alice_.get(), 101).status();
  EXPECT_EQ(big.code(), absl::StatusCode::kResourceExhausted) << big;
  EXPECT_THAT(big.message(),
              HasSubstr("the limit is 100 (evod --max-population-size)"));
  EXPECT_EQ(Create(alice_.get(), 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(PopulationCount(alice_.get()), 0);
}

}  // namespace
}  // namespace evo::testing

// Accounts and access against real evod processes: API tokens from
// `evod user add` (with the server running or not), revocation taking effect at
// the very next call, --insecure-no-auth only on loopback, and TLS with a
// self-signed certificate made here.
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "protos/health.grpc.pb.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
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

  // `evod user add NAME --db db_`: the token it prints.
  std::string AddUser(const std::string& name) {
    CommandResult added =
        RunCommand({EvodPath(), "user", "add", name, "--db", db_});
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
// writer waits its turn, and both sides finish.
TEST_F(EvodAuthTest, UsersAreAddedWhileARunWrites) {
  StartSecure();
  std::unique_ptr<client::EvoClient> alice = ConnectWithToken(AddUser("alice"));
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 100, 2);
  v1::EvolutionProgress last;
  std::atomic<bool> done{false};
  std::thread run([&] {
    last = Evolve(alice.get(), p.name(), 8);
    done = true;
  });
  std::vector<std::string> tokens;
  while (!done || tokens.size() < 3) {
    tokens.push_back(AddUser(absl::StrCat("u", tokens.size())));
  }
  run.join();
  EXPECT_EQ(last.generation(), 8);
  EXPECT_GT(tokens.size(), 3u);  // some were added during the run
  for (const std::string& token : tokens) {
    EXPECT_TRUE(ConnectWithToken(token)->ListPopulations({}).ok());
  }
}

// Without a server the admin command opens (and creates) the database itself.
TEST_F(EvodAuthTest, AUserAddedBeforeTheServerStartsCanCall) {
  const std::string token = AddUser("bob");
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
    CommandResult made =
        RunCommand({"/usr/bin/openssl", "req", "-x509", "-newkey", "rsa:2048",
                    "-nodes", "-subj", "/CN=localhost", "-addext",
                    "subjectAltName=DNS:localhost,IP:127.0.0.1", "-days", "1",
                    "-keyout", key_, "-out", cert_});
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }

  std::string PemOf(const std::string& path) {
    CommandResult cat = RunCommand({"/bin/cat", path});
    return cat.out;
  }

  std::string cert_, key_;
};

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
  CommandResult cli_plain = Evo({"--token", token, "population", "list"});
  EXPECT_EQ(cli_plain.exit_code, 1);
  EXPECT_THAT(cli_plain.err, StartsWith("evo: UNAVAILABLE: "));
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

}  // namespace
}  // namespace evo::testing

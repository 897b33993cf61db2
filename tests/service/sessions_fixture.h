// Fixture for the breeding-session tests: a real evod with authentication on,
// users made with `evod user add`, each with its own connection, and the evo
// CLI run as a separate process per command.
#ifndef EVO_TESTS_SERVICE_SESSIONS_FIXTURE_H_
#define EVO_TESTS_SERVICE_SESSIONS_FIXTURE_H_

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {

class EvodSessionsTest : public EvodTest {
 protected:
  void StartSecure() {
    absl::StatusOr<EvodProcess> server =
        EvodProcess::Start(db_, 2, {}, Auth::kRequired);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
  }

  // `evod user add NAME` and a connection with its token.
  std::unique_ptr<client::EvoClient> AddUser(const std::string& name) {
    CommandResult added =
        RunCommand({EvodPath(), "user", "add", name, "--db", db_});
    EXPECT_EQ(added.exit_code, 0) << added.err;
    std::string token = added.out;
    if (!token.empty() && token.back() == '\n') token.pop_back();
    tokens_[name] = token;
    return ConnectAs(name);
  }

  std::unique_ptr<client::EvoClient> ConnectAs(const std::string& name) {
    client::ChannelOptions options;
    options.bearer_token = tokens_[name];
    options.default_timeout = absl::Seconds(60);
    absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
        client::EvoClient::Connect(server_->address(), options);
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? *std::move(c) : nullptr;
  }

  v1::Session NewSession(client::EvoClient* c, const std::string& population,
                         double vote_weight) {
    v1::CreateSessionRequest request;
    request.set_population(population);
    request.set_vote_weight(vote_weight);
    absl::StatusOr<v1::Session> s = c->CreateSession(request);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? *s : v1::Session();
  }

  v1::ListBroodResponse Brood(client::EvoClient* c, const v1::Session& s) {
    v1::ListBroodRequest request;
    request.set_session(s.name());
    request.set_page_size(1000);
    absl::StatusOr<v1::ListBroodResponse> brood = c->ListBrood(request);
    EXPECT_TRUE(brood.ok()) << brood.status();
    return brood.ok() ? *brood : v1::ListBroodResponse();
  }

  absl::Status Vote(client::EvoClient* c, const v1::Session& s,
                    const std::string& genome, int value) {
    v1::VoteRequest request;
    request.set_session(s.name());
    request.set_genome(genome);
    request.set_value(value);
    return c->Vote(request).status();
  }

  absl::StatusOr<v1::Session> Advance(client::EvoClient* c,
                                      const v1::Session& s, int64_t expected) {
    v1::AdvanceRequest request;
    request.set_session(s.name());
    request.set_expected_generation(expected);
    return c->Advance(request);
  }

  // The evo CLI (a separate process) as `user`.
  CommandResult Evo(const std::string& user, std::vector<std::string> args) {
    std::vector<std::string> argv = {
        "/usr/bin/env", absl::StrCat("EVO_TOKEN=", tokens_[user]), EVO_CLI_PATH,
        "--server", server_->address()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  }

  std::map<std::string, std::string> tokens_;
};

}  // namespace evo::testing

#endif  // EVO_TESTS_SERVICE_SESSIONS_FIXTURE_H_

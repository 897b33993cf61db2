// The fixture and the case tables' types of evod_bad_input_test (issue 5):
// one real evod with two evaluated populations and a session, a table of bad
// requests, and a snapshot of everything a request could change. The cases are
// in evod_bad_input_test.cc, the resource-name cases in
// evod_bad_input_names.cc.
#ifndef EVO_TESTS_SERVICE_EVOD_BAD_INPUT_TEST_H_
#define EVO_TESTS_SERVICE_EVOD_BAD_INPUT_TEST_H_

#include <chrono>
#include <cmath>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/status_conversion.h"
#include "evo/v1/evo.grpc.pb.h"
#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "tests/service/test_fixture.h"

namespace evo::testing::bad_input {

using ::testing::HasSubstr;
using Code = absl::StatusCode;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxPopulationSize = 500;  // evod --max-population-size
constexpr int kMaxQueued = 10;           // evod --max-queued-per-user
inline const std::string kSql = "'; DROP TABLE genomes; --";

struct BadCase {
  std::string name;
  std::function<absl::Status()> call;
  Code code;
  std::string message;  // must appear in the status message
};

// One name field of one RPC: `call` sends a request with that name.
struct NameTarget {
  std::string rpc, field, collection;
  std::string foreign;  // a valid name of another collection
  std::string missing;  // NOT_FOUND message for an unknown id ("": none)
  std::function<absl::Status(const std::string&)> call;
  bool required = true;  // "" is refused
};

inline std::vector<double> Genes(int count, double value = 0.5) {
  return std::vector<double>(count, value);
}

inline std::vector<double> With(std::vector<double> genes, size_t i,
                                double value) {
  genes[i] = value;
  return genes;
}

inline void AddGenome(const std::vector<double>& genes,
                      v1::SubmitGenomesRequest* request) {
  v1::GenomeInput* genome = request->add_genomes();
  for (double g : genes) genome->add_genes(g);
}

inline v1::EvaluateRequest EvalRequest(
    const std::vector<double>& genes, const std::string& species = "walker2d") {
  v1::EvaluateRequest request;
  request.set_species(species);
  for (double g : genes) request.add_genes(g);
  return request;
}

// A streaming call's final status (the progress or chunks are dropped).
template <typename Message>
std::function<bool(const Message&)> Ignore() {
  return [](const Message&) { return true; };
}

class EvodBadInputTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    absl::StatusOr<EvodProcess> server = EvodProcess::Start(
        db_, 1,
        {"--max-population-size", absl::StrCat(kMaxPopulationSize),
         "--max-queued-per-user", absl::StrCat(kMaxQueued)});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
    client_ = Connect(server_->address());
    ASSERT_NE(client_, nullptr);
    stub_ = v1::Evo::NewStub(client_->channel());
    CommandResult added =
        RunCommand({EvodPath(), "user", "add", "bob", "--db", db_});
    ASSERT_EQ(added.exit_code, 0) << added.err;
    MakeWorld();
  }

  // Two evaluated populations of different species and a session on the
  // first; the names the cases refer to.
  void MakeWorld() {
    walkers_ = CreatePopulation(client_.get(), "walker2d", 6, 1).name();
    morphs_ = CreatePopulation(client_.get(), "morph2d", 4, 2).name();
    WaitIdle(client_.get(), walkers_);
    WaitIdle(client_.get(), morphs_);
    walker_ = AllGenomes(client_.get(), walkers_).at(0).name();
    morph_ = AllGenomes(client_.get(), morphs_).at(0).name();
    v1::CreateSessionRequest request;
    request.set_population(walkers_);
    absl::StatusOr<v1::Session> session = client_->CreateSession(request);
    ASSERT_TRUE(session.ok()) << session.status();
    session_ = session->name();
    v1::ListGenomesRequest page;
    page.set_population(walkers_);
    page.set_page_size(2);
    absl::StatusOr<v1::ListGenomesResponse> first = client_->ListGenomes(page);
    ASSERT_TRUE(first.ok()) << first.status();
    walkers_token_ = first->next_page_token();
    ASSERT_FALSE(walkers_token_.empty());
  }

  // Everything a client can observe that a request could change, as text.
  std::string Snapshot() {
    std::string out;
    absl::StatusOr<std::vector<v1::Population>> populations =
        client_->ListAllPopulations({});
    EXPECT_TRUE(populations.ok()) << populations.status();
    if (!populations.ok()) return out;
    for (const v1::Population& p : *populations) {
      absl::StrAppend(&out, p.ShortDebugString(), "\n");
      for (const v1::Genome& g : AllGenomes(client_.get(), p.name())) {
        absl::StrAppend(&out, "  ", g.ShortDebugString(), "\n");
      }
    }
    v1::GetSessionRequest get;
    get.set_session(session_);
    absl::StatusOr<v1::Session> session = client_->GetSession(get);
    absl::StrAppend(&out,
                    session.ok() ? session->ShortDebugString()
                                 : session.status().ToString(),
                    "\n");
    v1::ListBroodRequest brood;
    brood.set_session(session_);
    absl::StatusOr<v1::ListBroodResponse> members = client_->ListBrood(brood);
    absl::StrAppend(&out,
                    members.ok() ? members->ShortDebugString()
                                 : members.status().ToString(),
                    "\n");
    grpc::ClientContext gallery_context, sessions_context;
    v1::ListGalleryResponse gallery;
    v1::ListSessionsResponse sessions;
    absl::StrAppend(
        &out, stub_->ListGallery(&gallery_context, {}, &gallery).error_code(),
        gallery.ShortDebugString(), "\n",
        stub_->ListSessions(&sessions_context, {}, &sessions).error_code(),
        sessions.ShortDebugString(), "\n");
    absl::StatusOr<v1::ServerStatus> status = client_->GetServerStatus();
    if (status.ok()) {
      absl::StrAppend(&out, "queue ", status->queue_depth(), " total ",
                      status->evaluations_total(), " evolving ",
                      status->evolving_populations(), "\n");
    }
    return out;
  }

  // Runs every case; checks code, message and that nothing changed.
  void RunCases(const std::vector<BadCase>& cases) {
    std::string before = Snapshot();
    for (const BadCase& c : cases) {
      SCOPED_TRACE(c.name);
      const absl::Status status = c.call();
      EXPECT_EQ(status.code(), c.code) << status;
      if (c.message.empty()) {
        EXPECT_EQ(status.message(), "");
      } else {
        EXPECT_THAT(std::string(status.message()), HasSubstr(c.message));
      }
      const std::string after = Snapshot();
      EXPECT_EQ(after, before) << "the request changed the server's state";
      before = after;  // report each change once
    }
  }

  // A unary call of `method` with `request`: its status.
  template <typename Request, typename Response>
  std::function<absl::Status()> Unary(
      absl::StatusOr<Response> (client::EvoClient::*method)(
          const Request&, const client::CallOptions&),
      Request request) {
    client::EvoClient* c = client_.get();
    return [=] { return (c->*method)(request, {}).status(); };
  }

  // A unary call through the generated stub (for RPCs the client library
  // does not wrap yet): its status.
  template <typename Request, typename Response>
  std::function<absl::Status(const std::string&)> StubWithName(
      grpc::Status (v1::Evo::Stub::*method)(grpc::ClientContext*,
                                            const Request&, Response*),
      std::string* (Request::*field)(), Request base = {}) {
    v1::Evo::Stub* stub = stub_.get();
    return [=](const std::string& name) {
      Request request = base;
      *(request.*field)() = name;
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() +
                           std::chrono::seconds(30));
      Response response;
      return client::ToAbslStatus(
          (stub->*method)(&context, request, &response));
    };
  }

  std::vector<BadCase> GeneCases();
  std::vector<BadCase> SettingsCases();
  std::vector<BadCase> PopulationCases();
  std::vector<BadCase> BreedingCases();
  std::vector<BadCase> ListCases();
  std::vector<BadCase> ChildCases();
  std::vector<BadCase> EvolutionAndTraceCases();
  std::vector<BadCase> SessionCases();
  std::vector<NameTarget> PopulationTargets();
  std::vector<NameTarget> GenomeTargets();
  std::vector<NameTarget> SessionTargets();
  std::vector<NameTarget> NewerTargets();
  std::vector<BadCase> NewerCases();
  std::vector<BadCase> NameCases();
  std::vector<BadCase> OversizedCases();
  std::vector<BadCase> Utf8Cases();

  std::string walkers_, morphs_;  // "populations/{id}"
  std::string walker_, morph_;    // a genome of each
  std::string session_;           // on walkers_
  std::string walkers_token_;     // ListGenomes(walkers_, page_size 2)'s
  std::unique_ptr<v1::Evo::Stub> stub_;
};

}  // namespace evo::testing::bad_input

#endif  // EVO_TESTS_SERVICE_EVOD_BAD_INPUT_TEST_H_

// Shared fixture for the integration tests: a real evod on a loopback port with
// a temporary SQLite file, driven through the C++ client library.
#ifndef EVO_TESTS_SERVICE_TEST_FIXTURE_H_
#define EVO_TESTS_SERVICE_TEST_FIXTURE_H_

#include <chrono>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/evo_client.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/service/evod_process.h"

namespace evo::testing {

namespace v1 = ::evo::v1;

#define ASSERT_OK_AND_ASSIGN(lhs, expr)            \
  auto lhs##_or = (expr);                          \
  ASSERT_TRUE(lhs##_or.ok()) << lhs##_or.status(); \
  auto lhs = *std::move(lhs##_or)

class EvodTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir();
    db_ = dir_ + "/evo.db";
  }

  // A unary call of /evo.v1.Evo/`method` (known or not) with the request's
  // bytes exactly as given, through the fixture's client channel.
  grpc::Status RawUnary(const std::string& method, const std::string& bytes) {
    grpc::GenericStub stub(client_->channel());
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(30));
    grpc::Slice slice(bytes);
    grpc::ByteBuffer request(&slice, 1), response;
    std::promise<grpc::Status> done;
    stub.UnaryCall(&context, absl::StrCat("/evo.v1.Evo/", method), {}, &request,
                   &response,
                   [&done](grpc::Status s) { done.set_value(std::move(s)); });
    return done.get_future().get();
  }

  // (Re)starts the server on the fixture's database and connects a client.
  void StartServer(int workers = 2) {
    absl::StatusOr<EvodProcess> server = EvodProcess::Start(db_, workers);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
    client_ = Connect(server_->address());
  }

  static std::unique_ptr<client::EvoClient> Connect(
      const std::string& address) {
    client::ChannelOptions options;
    options.connect_timeout = absl::Seconds(10);
    options.default_timeout = absl::Seconds(120);
    absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
        client::EvoClient::Connect(address, options);
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? *std::move(c) : nullptr;
  }

  v1::Population CreatePopulation(client::EvoClient* c,
                                  const std::string& species, int size,
                                  uint64_t seed) {
    v1::CreatePopulationRequest request;
    request.set_species(species);
    request.set_size(size);
    request.set_seed(seed);
    request.set_display_name("test population");
    absl::StatusOr<v1::Population> p = c->CreatePopulation(request);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : v1::Population();
  }

  // Streams Evolve until the run ends (or `timeout`; unset: the client's
  // default); returns the last progress message.
  v1::EvolutionProgress Evolve(
      client::EvoClient* c, const std::string& population, int generations,
      std::optional<absl::Duration> timeout = std::nullopt) {
    v1::EvolveRequest request;
    request.set_population(population);
    request.set_generations(generations);
    v1::EvolutionProgress last;
    client::CallOptions options;
    options.timeout = timeout;
    absl::Status status = c->Evolve(
        request,
        [&](const v1::EvolutionProgress& p) {
          last = p;
          return true;
        },
        options);
    EXPECT_TRUE(status.ok()) << status;
    return last;
  }

  // Waits (WatchEvolution) until the population is idle and fully evaluated.
  v1::EvolutionProgress WaitIdle(client::EvoClient* c,
                                 const std::string& population) {
    v1::WatchEvolutionRequest request;
    request.set_population(population);
    v1::EvolutionProgress last;
    absl::Status status =
        c->WatchEvolution(request, [&](const v1::EvolutionProgress& p) {
          last = p;
          return true;
        });
    EXPECT_TRUE(status.ok()) << status;
    return last;
  }

  // Every genome of a population, following page tokens.
  std::vector<v1::Genome> AllGenomes(client::EvoClient* c,
                                     const std::string& population) {
    std::vector<v1::Genome> all;
    v1::ListGenomesRequest request;
    request.set_population(population);
    request.set_page_size(1000);
    for (;;) {
      absl::StatusOr<v1::ListGenomesResponse> page = c->ListGenomes(request);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) return all;
      all.insert(all.end(), page->genomes().begin(), page->genomes().end());
      if (page->next_page_token().empty()) return all;
      request.set_page_token(page->next_page_token());
    }
  }

  // A lineage in terms that do not depend on id assignment: per (generation,
  // index), the genes, origin, fitness, parents as (generation, index) and
  // everything else bit-exact.
  using Position = std::pair<int64_t, int>;
  struct Member {
    std::vector<double> genes;
    int origin;
    double fitness;
    std::vector<Position> parents;
    // Every other field, bit-exact (metrics, trace hash, seed, state...): the
    // Genome serialized without the fields that depend on id assignment.
    std::string rest;
    bool operator==(const Member&) const = default;
  };
  std::map<Position, Member> Lineage(const std::vector<v1::Genome>& genomes) {
    std::map<std::string, Position> where;
    for (const v1::Genome& g : genomes)
      where[g.name()] = {g.generation(), g.index()};
    std::map<Position, Member> lineage;
    for (const v1::Genome& g : genomes) {
      Member m{{g.genes().begin(), g.genes().end()},
               g.origin(),
               g.fitness(),
               {},
               {}};
      for (const std::string& parent : g.parents())
        m.parents.push_back(where[parent]);
      v1::Genome rest = g;
      rest.clear_name();
      rest.clear_population();
      rest.clear_parents();
      rest.clear_create_time();
      m.rest = rest.SerializeAsString();
      lineage[{g.generation(), g.index()}] = m;
    }
    return lineage;
  }

  std::string dir_;
  std::string db_;
  std::unique_ptr<EvodProcess> server_;
  std::unique_ptr<client::EvoClient> client_;
};

}  // namespace evo::testing

#endif  // EVO_TESTS_SERVICE_TEST_FIXTURE_H_

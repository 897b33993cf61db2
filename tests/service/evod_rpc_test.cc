// Every RPC of evo.v1 against a real evod process (loopback, temporary SQLite
// file), through the C++ client library: the normal path and the errors that
// name fields.
#include <grpcpp/grpcpp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "protos/health.grpc.pb.h"
#include "protos/reflection.grpc.pb.h"
#include "server/sim/evaluate.h"
#include "server/sim/species.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

std::vector<double> Genes(int count, double value) {
  return std::vector<double>(static_cast<size_t>(count), value);
}

v1::EvaluateRequest WalkerRequest(double value, uint64_t tag = 0) {
  v1::EvaluateRequest r;
  r.set_species("walker2d");
  for (double g : Genes(17, value)) r.add_genes(g);
  r.set_tag(tag);
  return r;
}

class EvodRpcTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
  }
};

TEST_F(EvodRpcTest, EvaluateMatchesTheInProcessSimulation) {
  v1::EvaluateRequest request = WalkerRequest(0.3);
  request.mutable_settings()->set_duration_s(3);
  request.set_include_trace(true);
  ASSERT_OK_AND_ASSIGN(response, client_->Evaluate(request));
  // Unset, the physics version is the latest, 2.
  sim::Settings settings = sim::DefaultSettings(2);
  settings.duration_s = 3;
  const sim::Evaluation local =
      *sim::Evaluate("walker2d", Genes(17, 0.3), settings);
  EXPECT_EQ(response.metrics().trace_hash(), local.trace_hash);
  EXPECT_EQ(response.metrics().displacement(), local.displacement);
  EXPECT_EQ(response.metrics().upright_displacement(),
            local.upright_displacement);
  EXPECT_EQ(response.metrics().motor_clock(), local.motor_clock);
  EXPECT_EQ(response.metrics().steps(), 360);
  // Version 1, asked for, is version 1 bit for bit.
  request.mutable_settings()->set_physics_version(1);
  ASSERT_OK_AND_ASSIGN(v1_response, client_->Evaluate(request));
  sim::Settings v1_settings;
  v1_settings.duration_s = 3;
  const sim::Evaluation v1_local =
      *sim::Evaluate("walker2d", Genes(17, 0.3), v1_settings);
  EXPECT_EQ(v1_response.metrics().trace_hash(), v1_local.trace_hash);
  EXPECT_EQ(v1_response.metrics().motor_clock(), 1.0);
  EXPECT_NE(v1_local.trace_hash, local.trace_hash);
  EXPECT_EQ(response.trace().dims(), 2);
  EXPECT_EQ(response.trace().times_size(), 91);
  EXPECT_EQ(response.trace().positions_size(), 91 * 7 * 2);
}

TEST_F(EvodRpcTest, EvaluateRejectsBadInputNamingTheField) {
  v1::EvaluateRequest request = WalkerRequest(0.5);
  request.set_species("walker9d");
  EXPECT_EQ(client_->Evaluate(request).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(client_->Evaluate(request).status().message(),
              HasSubstr("species"));
  request = WalkerRequest(0.5);
  request.set_genes(3, std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(client_->Evaluate(request).status().message(),
              HasSubstr("genes[3]"));
  request = WalkerRequest(0.5);
  request.add_genes(0.5);
  EXPECT_THAT(client_->Evaluate(request).status().message(),
              HasSubstr("18 values"));
  request = WalkerRequest(0.5);
  request.mutable_settings()->set_duration_s(1e6);
  absl::Status status = client_->Evaluate(request).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("settings.duration_s"));
}

// ListSpecies is the simulation's registry, in its order.
TEST_F(EvodRpcTest, ListSpeciesIsTheRegistry) {
  ASSERT_OK_AND_ASSIGN(listed, client_->ListSpecies());
  ASSERT_EQ(static_cast<size_t>(listed.species_size()),
            sim::AllSpecies().size());
  for (int i = 0; i < listed.species_size(); ++i) {
    const sim::Species& want = *sim::AllSpecies()[static_cast<size_t>(i)];
    const v1::SpeciesInfo& got = listed.species(i);
    EXPECT_EQ(got.name(), want.name);
    EXPECT_EQ(got.gene_count(), want.gene_count);
    EXPECT_EQ(got.dims(), want.dims);
    EXPECT_EQ(got.description(), want.description);
  }
  EXPECT_EQ(listed.species(4).name(), "vertebrate3d");
}

// The vertebrates are species like any other over the API: evaluated as the
// simulation evaluates them, bred in populations, and a wrong gene count is
// named.
TEST_F(EvodRpcTest, VertebratesAreEvaluatedAndBredLikeAnySpecies) {
  for (const sim::Species* species :
       {&sim::Vertebrate2dSpecies(), &sim::Vertebrate3dSpecies()}) {
    const std::string name(species->name);
    v1::EvaluateRequest request;
    request.set_species(name);
    for (double g : Genes(species->gene_count, 0.4)) request.add_genes(g);
    request.mutable_settings()->set_duration_s(2);
    ASSERT_OK_AND_ASSIGN(response, client_->Evaluate(request));
    sim::Settings settings = sim::DefaultSettings(2);
    settings.duration_s = 2;
    const sim::Evaluation local =
        *sim::Evaluate(name, Genes(species->gene_count, 0.4), settings);
    EXPECT_EQ(response.metrics().trace_hash(), local.trace_hash) << name;
    EXPECT_EQ(response.metrics().displacement(), local.displacement) << name;
    request.add_genes(0.5);
    const absl::Status wrong = client_->Evaluate(request).status();
    EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(wrong.message(),
                HasSubstr(absl::StrCat("genes has ", species->gene_count + 1,
                                       " values")));

    const v1::Population p = CreatePopulation(client_.get(), name, 12, 5);
    ASSERT_EQ(p.species(), name);
    const v1::EvolutionProgress last = Evolve(client_.get(), p.name(), 2);
    EXPECT_EQ(last.generation(), 2) << name;
    v1::ListGenomesRequest list;
    list.set_population(p.name());
    ASSERT_OK_AND_ASSIGN(genomes, client_->ListAllGenomes(list));
    ASSERT_EQ(genomes.size(), 36u);
    for (const v1::Genome& g : genomes) {
      EXPECT_EQ(g.genes_size(), species->gene_count);
      EXPECT_EQ(g.state(), v1::DONE) << g.name();
    }
  }
}

TEST_F(EvodRpcTest, BatchEvaluateAnswersEveryRequestInOrder) {
  std::vector<v1::EvaluateRequest> requests;
  for (int i = 0; i < 40; ++i) {
    requests.push_back(
        WalkerRequest(0.025 * i, 100 + static_cast<uint64_t>(i)));
    requests.back().mutable_settings()->set_duration_s(1);
  }
  requests[17].set_genes(0,
                         2.0);  // out of range: its own error, the rest go on
  ASSERT_OK_AND_ASSIGN(responses, client_->BatchEvaluateAll(requests));
  ASSERT_EQ(responses.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(responses[static_cast<size_t>(i)].tag(),
              100u + static_cast<uint64_t>(i));
  }
  EXPECT_EQ(responses[17].error_code(), 3);
  EXPECT_THAT(responses[17].error_message(), HasSubstr("genes[0]"));
  EXPECT_EQ(responses[18].error_code(), 0);
  EXPECT_EQ(responses[18].metrics().steps(), 120);
}

// A stream's waiting requests are evaluated together in lanes, on several
// threads: every response must still be exactly the one a lone Evaluate
// gives, whatever it shares its lanes with (planar and spatial figures of
// both physics versions and durations, beside traces and bad genomes that
// are evaluated alone).
TEST_F(EvodRpcTest, BatchEvaluateInLanesAnswersAsLoneEvaluates) {
  std::vector<v1::EvaluateRequest> requests;
  for (int i = 0; i < 48; ++i) {
    v1::EvaluateRequest r;
    // 3D figures alone between planar ones, and six in a row (one group of
    // spatial lanes).
    const bool spatial = i % 11 == 4 || (i >= 30 && i < 36);
    const char* species = spatial      ? "morph3d"
                          : i % 3 == 1 ? "morph2d"
                                       : "walker2d";
    r.set_species(species);
    const int genes = species[5] == '3' ? 52 : species[0] == 'm' ? 32 : 17;
    for (int g = 0; g < genes; ++g) {
      r.add_genes(std::fmod(0.37 * i + 0.113 * g, 1.0));
    }
    r.set_tag(1000 + static_cast<uint64_t>(i));
    r.mutable_settings()->set_duration_s(i % 5 == 0 ? 2 : 1);
    if (i % 4 == 3) r.mutable_settings()->set_physics_version(1);
    if (i == 9) r.set_include_trace(true);
    if (i == 21) r.set_genes(0, -1.0);  // its own error
    requests.push_back(r);
  }
  ASSERT_OK_AND_ASSIGN(batch, client_->BatchEvaluateAll(requests));
  ASSERT_EQ(batch.size(), requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    const absl::StatusOr<v1::EvaluateResponse> lone =
        client_->Evaluate(requests[i]);
    EXPECT_EQ(batch[i].tag(), requests[i].tag());
    if (!lone.ok()) {
      EXPECT_EQ(batch[i].error_code(), static_cast<int>(lone.status().code()));
      EXPECT_EQ(batch[i].error_message(), lone.status().message());
      continue;
    }
    EXPECT_EQ(batch[i].error_code(), 0) << i << ": " << batch[i].error_message();
    EXPECT_EQ(batch[i].metrics().trace_hash(), lone->metrics().trace_hash())
        << i;
    EXPECT_EQ(batch[i].metrics().displacement(), lone->metrics().displacement())
        << i;
    EXPECT_EQ(batch[i].metrics().head_height(), lone->metrics().head_height())
        << i;
    EXPECT_EQ(batch[i].metrics().motor_clock(), lone->metrics().motor_clock())
        << i;
    EXPECT_EQ(batch[i].metrics().steps(), lone->metrics().steps()) << i;
    EXPECT_EQ(batch[i].has_trace(), lone->has_trace()) << i;
  }
  EXPECT_NE(batch[21].error_code(), 0);
  EXPECT_TRUE(batch[9].has_trace());
}

// Several genomes in one message (EvaluateRequest.batch) are answered in
// one message, each exactly as a lone Evaluate; a carrier that breaks the
// rules gets one INVALID_ARGUMENT response naming the field, and the stream
// goes on. Raw messages, not EvoClient (which packs its own).
TEST_F(EvodRpcTest, BatchEvaluateAnswersACarrierInOneMessage) {
  std::unique_ptr<v1::Evo::Stub> stub = v1::Evo::NewStub(client_->channel());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(60));
  auto stream = stub->BatchEvaluate(&context);
  v1::EvaluateRequest carrier;
  carrier.set_tag(7);
  for (int i = 0; i < 5; ++i) {
    v1::EvaluateRequest* genome = carrier.add_batch();
    *genome = WalkerRequest(0.1 + 0.15 * i, 70 + static_cast<uint64_t>(i));
    genome->mutable_settings()->set_duration_s(1);
  }
  carrier.mutable_batch(3)->set_genes(2, 7.0);  // its own error, in place
  ASSERT_TRUE(stream->Write(carrier));
  v1::EvaluateResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_EQ(response.tag(), 7u);
  EXPECT_EQ(response.error_code(), 0);
  ASSERT_EQ(response.batch_size(), 5);
  for (int i = 0; i < 5; ++i) {
    const v1::EvaluateResponse& one = response.batch(i);
    EXPECT_EQ(one.tag(), 70u + static_cast<uint64_t>(i));
    if (i == 3) {
      EXPECT_EQ(one.error_code(), 3);
      EXPECT_THAT(one.error_message(), HasSubstr("genes[2]"));
      continue;
    }
    ASSERT_OK_AND_ASSIGN(lone, client_->Evaluate(carrier.batch(i)));
    EXPECT_EQ(one.metrics().trace_hash(), lone.metrics().trace_hash()) << i;
    EXPECT_EQ(one.metrics().displacement(), lone.metrics().displacement());
  }

  // Bad carriers, each answered alone with its tag and the field.
  struct Bad {
    const char* field;
    v1::EvaluateRequest message;
  };
  std::vector<Bad> bad(4);
  for (Bad& b : bad) *b.message.add_batch() = WalkerRequest(0.5);
  bad[0].field = "batch: a message with a batch carries no genome";
  bad[0].message.set_species("walker2d");
  bad[1].field = "batch[1].batch: a batch cannot hold batches";
  *bad[1].message.add_batch()->add_batch() = WalkerRequest(0.5);
  bad[2].field = "batch[0].include_trace";
  bad[2].message.mutable_batch(0)->set_include_trace(true);
  bad[3].field = "batch: 1001 genomes in one message; at most 1000";
  for (int i = 0; i < 1000; ++i)
    *bad[3].message.add_batch() = WalkerRequest(0.5);
  for (size_t b = 0; b < bad.size(); ++b) {
    bad[b].message.set_tag(100 + b);
    ASSERT_TRUE(stream->Write(bad[b].message));
    ASSERT_TRUE(stream->Read(&response)) << b;
    EXPECT_EQ(response.tag(), 100 + b);
    EXPECT_EQ(response.error_code(), 3) << b;
    EXPECT_THAT(response.error_message(), HasSubstr(bad[b].field));
    EXPECT_EQ(response.batch_size(), 0);
  }
  // The stream goes on, with a lone genome.
  v1::EvaluateRequest single = WalkerRequest(0.4, 9);
  single.mutable_settings()->set_duration_s(1);
  ASSERT_TRUE(stream->Write(single));
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_EQ(response.tag(), 9u);
  EXPECT_EQ(response.error_code(), 0);
  EXPECT_EQ(response.metrics().steps(), 120);
  stream->WritesDone();
  EXPECT_FALSE(stream->Read(&response));
  EXPECT_TRUE(stream->Finish().ok());
}

// EvoClient packs runs of genomes into carriers and unpacks the answers:
// 600 requests (runs broken by traces and a request that is its own carrier)
// come back one answer each, in order.
TEST_F(EvodRpcTest, BatchEvaluateAllPacksAndUnpacksCarriers) {
  std::vector<v1::EvaluateRequest> requests;
  for (int i = 0; i < 600; ++i) {
    requests.push_back(WalkerRequest(0.001 * i, static_cast<uint64_t>(i)));
    requests.back().mutable_settings()->set_duration_s(0.05);
  }
  requests[300].set_include_trace(true);
  requests[301].set_include_trace(true);
  requests[450].clear_genes();      // its own error
  v1::EvaluateRequest own_carrier;  // sent as it is, answered as one
  own_carrier.set_tag(500);
  own_carrier.add_batch()->Swap(&requests[500]);
  *own_carrier.add_batch() = *own_carrier.mutable_batch(0);
  requests[500] = own_carrier;
  ASSERT_OK_AND_ASSIGN(responses, client_->BatchEvaluateAll(requests));
  ASSERT_EQ(responses.size(), requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    EXPECT_EQ(responses[i].tag(), i);
    EXPECT_EQ(responses[i].error_code() != 0, i == 450) << i;
    EXPECT_EQ(responses[i].has_trace(), i == 300 || i == 301) << i;
    EXPECT_EQ(responses[i].batch_size(), i == 500 ? 2 : 0) << i;
  }
}

TEST_F(EvodRpcTest, PopulationsAreCreatedListedAndDeleted) {
  const v1::Population a = CreatePopulation(client_.get(), "walker2d", 10, 1);
  EXPECT_THAT(a.name(), ::testing::StartsWith("populations/"));
  EXPECT_EQ(a.generation(), 0);
  EXPECT_EQ(a.latest().members(), 10);
  EXPECT_EQ(a.settings().duration_s(), 10.0);  // defaults filled in
  EXPECT_EQ(a.breeding().elitism(), 2);
  const v1::Population b = CreatePopulation(client_.get(), "morph2d", 4, 2);
  const v1::Population c = CreatePopulation(client_.get(), "morph3d", 3, 3);

  v1::GetPopulationRequest get;
  get.set_name(b.name());
  ASSERT_OK_AND_ASSIGN(got, client_->GetPopulation(get));
  EXPECT_EQ(got.species(), "morph2d");
  get.set_name(b.name().substr(strlen("populations/")));  // bare id
  EXPECT_TRUE(client_->GetPopulation(get).ok());

  v1::ListPopulationsRequest list;
  list.set_page_size(1);
  std::vector<std::string> names;
  for (;;) {
    ASSERT_OK_AND_ASSIGN(page, client_->ListPopulations(list));
    for (const v1::Population& p : page.populations())
      names.push_back(p.name());
    if (page.next_page_token().empty()) break;
    list.set_page_token(page.next_page_token());
  }
  EXPECT_THAT(names, ::testing::ElementsAre(a.name(), b.name(), c.name()));
  list.set_page_token("not a token");
  EXPECT_THAT(client_->ListPopulations(list).status().message(),
              HasSubstr("page_token is malformed"));

  v1::DeletePopulationRequest del;
  del.set_name(b.name());
  EXPECT_TRUE(client_->DeletePopulation(del).ok());
  get.set_name(b.name());
  EXPECT_EQ(client_->GetPopulation(get).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->DeletePopulation(del).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(EvodRpcTest, CreatePopulationRejectsBadRequests) {
  v1::CreatePopulationRequest request;
  request.set_species("walker2d");
  request.set_size(1000000000);
  EXPECT_THAT(client_->CreatePopulation(request).status().message(),
              HasSubstr("size is 1000000000"));
  request.set_size(10);
  request.mutable_breeding()->set_mutation_rate(1.5);
  EXPECT_THAT(client_->CreatePopulation(request).status().message(),
              HasSubstr("breeding.mutation_rate"));
  request.clear_breeding();
  request.mutable_breeding()->set_elitism(11);
  EXPECT_THAT(client_->CreatePopulation(request).status().message(),
              HasSubstr("breeding.elitism"));
  request.clear_breeding();
  request.mutable_settings()->set_friction(-1);
  EXPECT_THAT(client_->CreatePopulation(request).status().message(),
              HasSubstr("settings.friction"));
  request.clear_settings();
  request.set_species("");
  EXPECT_EQ(client_->CreatePopulation(request).status().code(),
            absl::StatusCode::kInvalidArgument);
  v1::GetPopulationRequest get;
  get.set_name("populations/abc");
  EXPECT_THAT(client_->GetPopulation(get).status().message(),
              HasSubstr("name"));
  ASSERT_OK_AND_ASSIGN(list, client_->ListPopulations({}));
  EXPECT_EQ(list.populations_size(), 0)
      << "a failed request must change nothing";
}

TEST_F(EvodRpcTest, GenomesAreListedSubmittedMutatedAndCrossed) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 12, 5);
  WaitIdle(client_.get(), p.name());

  v1::ListGenomesRequest top;
  top.set_population(p.name());
  top.set_order(v1::BY_FITNESS);
  top.set_page_size(5);
  ASSERT_OK_AND_ASSIGN(best, client_->ListGenomes(top));
  ASSERT_EQ(best.genomes_size(), 5);
  for (int i = 1; i < 5; ++i) {
    EXPECT_GE(best.genomes(i - 1).fitness(), best.genomes(i).fitness());
  }
  const v1::Genome& champion = best.genomes(0);
  EXPECT_EQ(champion.state(), v1::DONE);
  EXPECT_EQ(champion.origin(), v1::RANDOM);
  EXPECT_EQ(champion.fitness(), champion.metrics().displacement());

  v1::SubmitGenomesRequest submit;
  submit.set_population(p.name());
  for (int i = 0; i < 3; ++i) {
    v1::GenomeInput* input = submit.add_genomes();
    for (double g : Genes(17, 0.2 * (i + 1))) input->add_genes(g);
  }
  ASSERT_OK_AND_ASSIGN(submitted, client_->SubmitGenomes(submit));
  ASSERT_EQ(submitted.genomes_size(), 3);
  EXPECT_EQ(submitted.genomes(0).origin(), v1::SUBMITTED);
  EXPECT_EQ(submitted.genomes(2).index(), 14);
  submit.mutable_genomes(1)->set_genes(4, -0.5);
  EXPECT_THAT(client_->SubmitGenomes(submit).status().message(),
              HasSubstr("genomes[1].genes[4]"));

  v1::MutateRequest mutate;
  mutate.set_parent(champion.name());
  mutate.set_count(3);
  mutate.set_seed(99);
  mutate.mutable_breeding()->set_mutation_rate(1.0);
  ASSERT_OK_AND_ASSIGN(first, client_->Mutate(mutate));
  ASSERT_OK_AND_ASSIGN(again, client_->Mutate(mutate));
  ASSERT_EQ(first.children_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_THAT(first.children(i).genes(),
                ::testing::ElementsAreArray(again.children(i).genes()));
    EXPECT_THAT(first.children(i).parents(),
                ::testing::ElementsAre(champion.name()));
    EXPECT_EQ(first.children(i).seed(), 99u + static_cast<uint64_t>(i));
    EXPECT_EQ(first.children(i).origin(), v1::MUTATION);
  }
  EXPECT_NE(first.children(0).genes(0), champion.genes(0));
  // A child's recorded seed remakes it.
  mutate.set_count(1);
  mutate.set_seed(first.children(2).seed());
  ASSERT_OK_AND_ASSIGN(remade, client_->Mutate(mutate));
  EXPECT_THAT(remade.children(0).genes(),
              ::testing::ElementsAreArray(first.children(2).genes()));

  v1::CrossoverRequest cross;
  cross.add_parents(best.genomes(0).name());
  cross.add_parents(best.genomes(1).name());
  cross.set_seed(5);
  ASSERT_OK_AND_ASSIGN(crossed, client_->Crossover(cross));
  ASSERT_EQ(crossed.children_size(), 1);
  EXPECT_EQ(crossed.children(0).origin(), v1::CROSSOVER);
  EXPECT_EQ(crossed.children(0).parents_size(), 2);
  cross.add_parents(best.genomes(2).name());
  EXPECT_THAT(client_->Crossover(cross).status().message(),
              HasSubstr("exactly 2"));

  v1::GetGenomeRequest get;
  get.set_name("genomes/999999");
  EXPECT_EQ(client_->GetGenome(get).status().code(),
            absl::StatusCode::kNotFound);
  WaitIdle(client_.get(), p.name());
  get.set_name(crossed.children(0).name());
  ASSERT_OK_AND_ASSIGN(child, client_->GetGenome(get));
  EXPECT_EQ(child.state(), v1::DONE);
  EXPECT_EQ(AllGenomes(client_.get(), p.name()).size(),
            12u + 3 + 3 + 3 + 1 + 1);
}

TEST_F(EvodRpcTest, ListGenomesPagesFollowsAndFilters) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 25, 8);
  WaitIdle(client_.get(), p.name());
  for (v1::GenomeOrder order : {v1::BY_ID, v1::BY_FITNESS}) {
    v1::ListGenomesRequest request;
    request.set_population(p.name());
    request.set_order(order);
    request.set_page_size(4);
    std::set<std::string> seen;
    double last_fitness = std::numeric_limits<double>::infinity();
    for (;;) {
      ASSERT_OK_AND_ASSIGN(page, client_->ListGenomes(request));
      for (const v1::Genome& g : page.genomes()) {
        EXPECT_TRUE(seen.insert(g.name()).second) << "duplicate " << g.name();
        if (order == v1::BY_FITNESS) {
          EXPECT_LE(g.fitness(), last_fitness);
          last_fitness = g.fitness();
        }
      }
      if (page.next_page_token().empty()) break;
      request.set_page_token(page.next_page_token());
    }
    EXPECT_EQ(seen.size(), 25u);
    // A token belongs to its query.
    request.set_page_token("");
    ASSERT_OK_AND_ASSIGN(first, client_->ListGenomes(request));
    request.set_page_token(first.next_page_token());
    request.set_generation(0);
    EXPECT_THAT(client_->ListGenomes(request).status().message(),
                HasSubstr("another query"));
  }
  const std::vector<v1::Genome> all = AllGenomes(client_.get(), p.name());
  v1::ListGenomesRequest since;
  since.set_population(p.name());
  since.set_after(all[19].name());
  ASSERT_OK_AND_ASSIGN(tail, client_->ListGenomes(since));
  ASSERT_EQ(tail.genomes_size(), 5);
  EXPECT_EQ(tail.genomes(0).name(), all[20].name());
  since.set_page_size(-1);
  EXPECT_THAT(client_->ListGenomes(since).status().message(),
              HasSubstr("page_size"));
}

// The names of a StreamGenomes listing, and its messages' sizes and tokens.
struct Streamed {
  std::vector<std::string> names;
  std::vector<int> sizes;
  std::vector<std::string> tokens;
  std::optional<int64_t> total;  // the first message's total_size
  absl::Status status;
};

Streamed StreamAll(client::EvoClient* c, const v1::ListGenomesRequest& r) {
  Streamed out;
  out.status = c->StreamGenomes(r, [&](const v1::ListGenomesResponse& page) {
    if (out.sizes.empty() && page.has_total_size()) {
      out.total = page.total_size();
    }
    EXPECT_TRUE(out.sizes.empty() || !page.has_total_size());
    out.sizes.push_back(page.genomes_size());
    out.tokens.push_back(page.next_page_token());
    for (const v1::Genome& g : page.genomes()) out.names.push_back(g.name());
    return true;
  });
  return out;
}

std::vector<std::string> Names(const std::vector<v1::Genome>& genomes) {
  std::vector<std::string> names;
  for (const v1::Genome& g : genomes) names.push_back(g.name());
  return names;
}

TEST_F(EvodRpcTest, StreamGenomesListsWhatListGenomesPagesThrough) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 25, 8);
  WaitIdle(client_.get(), p.name());
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(1);
  ASSERT_TRUE(client_->Evolve(evolve, [](const auto&) { return true; }).ok());
  for (v1::GenomeOrder order : {v1::BY_ID, v1::BY_FITNESS}) {
    for (std::optional<int64_t> generation :
         {std::optional<int64_t>(), std::optional<int64_t>(1)}) {
      v1::ListGenomesRequest request;
      request.set_population(p.name());
      request.set_order(order);
      request.set_page_size(4);
      if (generation.has_value()) request.set_generation(*generation);
      ASSERT_OK_AND_ASSIGN(by_page, client_->ListAllGenomesByPage(request));
      const size_t count = generation.has_value() ? 25u : 50u;
      ASSERT_EQ(by_page.size(), count);
      const Streamed streamed = StreamAll(client_.get(), request);
      ASSERT_TRUE(streamed.status.ok()) << streamed.status;
      EXPECT_EQ(streamed.names, Names(by_page));
      EXPECT_EQ(streamed.total, static_cast<int64_t>(count));
      // Messages of page_size; a token on each but the last.
      ASSERT_EQ(streamed.sizes.size(), (count + 3) / 4);
      for (size_t i = 0; i < streamed.sizes.size(); ++i) {
        const bool last = i + 1 == streamed.sizes.size();
        EXPECT_EQ(streamed.sizes[i],
                  last ? static_cast<int>(count - 4 * i) : 4);
        EXPECT_EQ(streamed.tokens[i].empty(), last) << i;
      }
      // A token resumes the listing, by either RPC.
      request.set_page_token(streamed.tokens[2]);
      const Streamed rest = StreamAll(client_.get(), request);
      ASSERT_TRUE(rest.status.ok()) << rest.status;
      EXPECT_EQ(rest.names,
                std::vector<std::string>(streamed.names.begin() + 12,
                                         streamed.names.end()));
      EXPECT_EQ(rest.total, static_cast<int64_t>(count - 12));
      ASSERT_OK_AND_ASSIGN(next, client_->ListGenomes(request));
      EXPECT_EQ(next.genomes(0).name(), streamed.names[12]);
    }
  }
  // The default message is 1000 genomes; the client library reads the stream.
  v1::ListGenomesRequest all;
  all.set_population(p.name());
  const Streamed whole = StreamAll(client_.get(), all);
  EXPECT_EQ(whole.sizes, std::vector<int>{50});
  ASSERT_OK_AND_ASSIGN(listed, client_->ListAllGenomes(all));
  EXPECT_EQ(Names(listed), whole.names);
  // An empty listing is one empty message.
  all.set_generation(7);
  const Streamed none = StreamAll(client_.get(), all);
  ASSERT_TRUE(none.status.ok()) << none.status;
  EXPECT_EQ(none.sizes, std::vector<int>{0});
  EXPECT_EQ(none.total, 0);
}

TEST_F(EvodRpcTest, StreamGenomesRejectsBadInputNamingTheField) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 4, 8);
  v1::ListGenomesRequest request;
  request.set_population(p.name());
  request.set_page_size(-1);
  Streamed bad = StreamAll(client_.get(), request);
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status.message(), HasSubstr("page_size"));
  EXPECT_TRUE(bad.sizes.empty());
  request.set_page_size(2);
  request.set_population("populations/x");
  bad = StreamAll(client_.get(), request);
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status.message(), HasSubstr("population"));
  request.set_population("populations/999");
  bad = StreamAll(client_.get(), request);
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(bad.status.message(), "population 999 does not exist");
  // A token of another query.
  request.set_population(p.name());
  const Streamed first = StreamAll(client_.get(), request);
  ASSERT_GE(first.tokens.size(), 2u);
  request.set_page_token(first.tokens[0]);
  request.set_order(v1::BY_FITNESS);
  bad = StreamAll(client_.get(), request);
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status.message(), HasSubstr("another query"));
  request.set_order(v1::BY_ID);
  request.set_page_token("garbage");
  bad = StreamAll(client_.get(), request);
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status.message(), HasSubstr("page_token"));
}

// A stream lists the genomes that existed when it started, even when more are
// added while it is still being read: so it ends while an evolution breeds
// faster than the client reads.
TEST_F(EvodRpcTest, StreamGenomesListsOnlyTheGenomesThatExistedAtItsStart) {
  // 2,000 messages of one genome, far beyond what flow control lets the
  // server write ahead: it is still reading pages when the genomes come.
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 2000, 8);
  v1::ListGenomesRequest request;
  request.set_population(p.name());
  request.set_page_size(1);
  std::vector<std::string> names;
  bool added = false;
  std::vector<std::string> submitted;
  const absl::Status status =
      client_->StreamGenomes(request, [&](const v1::ListGenomesResponse& page) {
        for (const v1::Genome& g : page.genomes()) names.push_back(g.name());
        if (!added) {
          added = true;
          v1::SubmitGenomesRequest submit;
          submit.set_population(p.name());
          for (int i = 0; i < 5; ++i) {
            v1::GenomeInput* input = submit.add_genomes();
            for (double g : Genes(17, 0.1 * i)) input->add_genes(g);
          }
          absl::StatusOr<v1::SubmitGenomesResponse> done =
              client_->SubmitGenomes(submit);
          EXPECT_TRUE(done.ok()) << done.status();
          if (done.ok()) {
            for (const v1::Genome& g : done->genomes()) {
              submitted.push_back(g.name());
            }
          }
        }
        return true;
      });
  ASSERT_TRUE(status.ok()) << status;
  ASSERT_EQ(submitted.size(), 5u);
  EXPECT_EQ(names.size(), 2000u);
  for (const std::string& name : submitted) {
    EXPECT_EQ(std::count(names.begin(), names.end(), name), 0) << name;
  }
  // A listing started now has them.
  ASSERT_OK_AND_ASSIGN(now, client_->ListAllGenomes(request));
  EXPECT_EQ(now.size(), 2005u);
}

TEST_F(EvodRpcTest, EvolveStreamsProgressToTheTargetAndLineageGoesBack) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 10, 3);
  const v1::EvolutionProgress last = Evolve(client_.get(), p.name(), 3);
  EXPECT_EQ(last.generation(), 3);
  EXPECT_EQ(last.target_generation(), 3);
  EXPECT_EQ(last.evaluated(), 10);
  EXPECT_EQ(last.state(), v1::IDLE);
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(after, client_->GetPopulation(get));
  EXPECT_EQ(after.generation(), 3);
  EXPECT_EQ(after.state(), v1::IDLE);

  v1::ListGenomesRequest list;
  list.set_population(p.name());
  list.set_generation(3);
  list.set_order(v1::BY_FITNESS);
  list.set_page_size(1);
  ASSERT_OK_AND_ASSIGN(best, client_->ListGenomes(list));
  v1::GetLineageRequest lineage;
  lineage.set_genome(best.genomes(0).name());
  lineage.set_depth(3);
  ASSERT_OK_AND_ASSIGN(tree, client_->GetLineage(lineage));
  ASSERT_GT(tree.ancestors_size(), 0);
  std::set<int64_t> generations;
  for (const v1::Genome& a : tree.ancestors())
    generations.insert(a.generation());
  EXPECT_EQ(*generations.begin(), 0);
  EXPECT_EQ(*generations.rbegin(), 2);
  lineage.set_depth(1000);
  EXPECT_THAT(client_->GetLineage(lineage).status().message(),
              HasSubstr("depth"));

  v1::EvolveRequest bad;
  bad.set_population(p.name());
  bad.set_generations(0);
  EXPECT_THAT(client_->Evolve(bad, [](const auto&) { return true; }).message(),
              HasSubstr("generations"));
}

TEST_F(EvodRpcTest, CancelStopsAtAGenerationBoundary) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 30, 4);
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(5000);
  evolve.set_detach(true);
  int messages = 0;
  ASSERT_TRUE(
      client_->Evolve(evolve, [&](const auto&) { return ++messages, true; })
          .ok());
  EXPECT_EQ(messages, 1);
  v1::CancelEvolutionRequest cancel;
  cancel.set_population(p.name());
  ASSERT_OK_AND_ASSIGN(cancelled, client_->CancelEvolution(cancel));
  EXPECT_EQ(cancelled.target_generation(), cancelled.generation());
  const v1::EvolutionProgress last = WaitIdle(client_.get(), p.name());
  EXPECT_EQ(last.generation(), cancelled.generation());
  EXPECT_EQ(last.evaluated(), last.members());
  EXPECT_LT(last.generation(), 5000);
}

TEST_F(EvodRpcTest, TraceStreamsTheStoredMotion) {
  const v1::Population p = CreatePopulation(client_.get(), "morph3d", 3, 6);
  WaitIdle(client_.get(), p.name());
  const std::vector<v1::Genome> genomes = AllGenomes(client_.get(), p.name());
  v1::GetTraceRequest request;
  request.set_genome(genomes[1].name());
  request.set_frames_per_chunk(50);
  int chunks = 0;
  ASSERT_OK_AND_ASSIGN(trace, client_->FetchTrace(request));
  EXPECT_EQ(trace.header.frame_count(), 301);
  EXPECT_EQ(trace.header.dims(), 3);
  EXPECT_EQ(trace.header.metrics().trace_hash(),
            genomes[1].metrics().trace_hash());
  EXPECT_EQ(trace.motion.times_size(), 301);
  ASSERT_TRUE(
      client_
          ->GetTrace(request,
                     [&](const v1::TraceChunk&) { return ++chunks, true; })
          .ok());
  EXPECT_EQ(chunks, 1 + 7);  // header + ceil(301 / 50)
  request.set_frame_rate(1e6);
  EXPECT_THAT(client_->FetchTrace(request).status().message(),
              HasSubstr("frame_rate"));
}

TEST_F(EvodRpcTest, ServerStatusHealthAndReflection) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 8, 1);
  WaitIdle(client_.get(), p.name());
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  EXPECT_EQ(status.workers(), 2);
  EXPECT_EQ(status.queue_depth(), 0);
  EXPECT_GE(status.evaluations_total(), 8);
  EXPECT_GT(status.evaluations_per_second(), 0);
  EXPECT_GT(status.database_bytes(), 0);

  auto channel = client_->channel();
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext health_context;
  grpc::health::v1::HealthCheckResponse serving;
  ASSERT_TRUE(health->Check(&health_context, {}, &serving).ok());
  EXPECT_EQ(serving.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  auto reflection =
      grpc::reflection::v1alpha::ServerReflection::NewStub(channel);
  grpc::ClientContext reflection_context;
  auto stream = reflection->ServerReflectionInfo(&reflection_context);
  grpc::reflection::v1alpha::ServerReflectionRequest list;
  list.set_list_services("");
  ASSERT_TRUE(stream->Write(list));
  grpc::reflection::v1alpha::ServerReflectionResponse services;
  ASSERT_TRUE(stream->Read(&services));
  std::set<std::string> names;
  for (const auto& s : services.list_services_response().service())
    names.insert(s.name());
  EXPECT_TRUE(names.count("evo.v1.Evo")) << services.DebugString();
  stream->WritesDone();
}

// gRPC sets SO_REUSEPORT by default: a second evod on the same port used to
// "listen" too and take some of the first one's connections.
TEST_F(EvodRpcTest, ASecondEvodOnTheSamePortIsRefused) {
  // `timeout` bounds the run should the second evod serve.
  const CommandResult second = RunCommand(
      {"/usr/bin/timeout", "20", EvodPath(), "--db", dir_ + "/second.db",
       "--listen", server_->address(), "--insecure-no-auth"});
  EXPECT_EQ(second.exit_code, 1) << second.out;
  EXPECT_THAT(second.err,
              HasSubstr("evod: cannot listen on " + server_->address() +
                        ": the address is in use or not available"));
  EXPECT_THAT(second.out, ::testing::Not(HasSubstr("listening")));
  // The first one still serves.
  EXPECT_TRUE(client_->GetServerStatus(v1::GetServerStatusRequest()).ok());
}

// The lock is on the file, not its name: a symlink reaches the same lock, and
// a hard link (which would give SQLite a second write-ahead log) is refused.
TEST_F(EvodRpcTest, ASecondEvodOnTheSameDatabaseByAnyNameIsRefused) {
  const std::string symlinked = dir_ + "/symlinked.db";
  const std::string hard_linked = dir_ + "/hard-linked.db";
  const std::string relative = dir_ + "/./evo.db";
  ASSERT_EQ(symlink(db_.c_str(), symlinked.c_str()), 0);
  for (const std::string& name : {db_, relative, symlinked}) {
    const CommandResult second = RunCommand(
        {"/usr/bin/timeout", "20", EvodPath(), "--db", name, "--listen",
         "127.0.0.1:0", "--insecure-no-auth"});
    EXPECT_EQ(second.exit_code, 1) << second.out;
    EXPECT_THAT(second.err, HasSubstr("is in use by another evod")) << name;
    EXPECT_THAT(second.out, ::testing::Not(HasSubstr("listening")));
  }
  ASSERT_EQ(link(db_.c_str(), hard_linked.c_str()), 0);
  const CommandResult second = RunCommand(
      {"/usr/bin/timeout", "20", EvodPath(), "--db", hard_linked, "--listen",
       "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(second.exit_code, 1) << second.out;
  EXPECT_THAT(second.err, HasSubstr("has 2 hard links")) << second.err;
  ASSERT_EQ(unlink(hard_linked.c_str()), 0);
  // The first one still serves, and writes.
  CreatePopulation(client_.get(), "walker2d", 4, 1);
  EXPECT_TRUE(client_->GetServerStatus(v1::GetServerStatusRequest()).ok());
}

// Private populations and token hashes: the database and SQLite's files
// beside it are readable by their owner only.
TEST_F(EvodRpcTest, TheDatabaseFilesAreCreatedOwnerOnly) {
  CreatePopulation(client_.get(), "walker2d", 4, 1);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    struct stat info;
    ASSERT_EQ(stat((db_ + suffix).c_str(), &info), 0) << suffix;
    EXPECT_EQ(info.st_mode & 0777, 0600u) << db_ << suffix;
  }
}

}  // namespace
}  // namespace evo::testing

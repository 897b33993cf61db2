// Writes request_fuzzer's seed corpus: one file per seed, the request type's
// byte (request_fuzzer.cc's FuzzOne) followed by a serialized evo.v1 request.
// The seeds are meaningful requests, good and bad, so that the fuzzer starts
// from every branch of the validation instead of having to discover the
// protobuf encoding first. The output is committed in
// tests/fuzz/corpus/request_fuzzer/; rerun after changing the seeds:
//
//   build/fuzz/tests/fuzz/make_corpus tests/fuzz/corpus/request_fuzzer
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "evo/v1/evo.pb.h"
#include "server/service/page_token.h"

namespace {

namespace v1 = ::evo::v1;

std::string dir;
int written = 0;

void Write(const std::string& name, int kind,
           const google::protobuf::Message& request) {
  std::ofstream out(dir + "/" + name, std::ios::binary);
  out << static_cast<char>(kind) << request.SerializeAsString();
  ++written;
}

v1::EvaluateRequest Eval(const std::string& species, int genes, double value,
                         double duration_s) {
  v1::EvaluateRequest r;
  r.set_species(species);
  for (int i = 0; i < genes; ++i) r.add_genes(value);
  r.mutable_settings()->set_duration_s(duration_s);
  return r;
}

void EvaluateSeeds() {
  Write("evaluate_walker_default", 0, Eval("walker2d", 17, 0.5, 10));
  v1::EvaluateRequest traced = Eval("morph2d", 32, 0.7, 1);
  traced.set_include_trace(true);
  Write("evaluate_morph2d_trace", 0, traced);
  Write("evaluate_morph3d", 0, Eval("morph3d", 52, 0.3, 0.5));
  v1::EvaluateRequest nan = Eval("walker2d", 17, 0.5, 1);
  nan.set_genes(3, std::numeric_limits<double>::quiet_NaN());
  Write("evaluate_nan_gene", 0, nan);
  Write("evaluate_16_genes", 0, Eval("walker2d", 16, 0.5, 1));
  Write("evaluate_unknown_species", 0, Eval("walker9d", 17, 0.5, 1));
  Write("evaluate_10e6_seconds", 0, Eval("walker2d", 17, 0.5, 1e6));
  v1::EvaluateRequest frames = Eval("walker2d", 17, 0.5, 1);
  frames.mutable_settings()->set_frame_rate(1e6);
  Write("evaluate_10e6_frames", 0, frames);
  v1::EvaluateRequest physics = Eval("walker2d", 17, 1.0, 2);
  v1::SimulationSettings* s = physics.mutable_settings();
  s->set_steps_per_second(1000);
  s->set_frame_rate(1000);
  s->set_gravity(100);
  s->set_restitution(1);
  s->set_restitution_threshold(0);
  s->set_friction(10);
  s->set_linear_damping(0);
  s->set_angular_damping(999);
  s->set_impulse_iterations(64);
  s->set_muscle_strength(1000);
  physics.set_include_trace(true);
  Write("evaluate_extreme_physics", 0, physics);
}

void PopulationSeeds() {
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(60);
  create.set_seed(2);
  create.set_display_name("walkers");
  Write("create_default", 1, create);
  v1::BreedingSettings* b = create.mutable_breeding();
  b->set_mutation_rate(1);
  b->set_mutation_sigma(1);
  b->set_crossover(v1::ONE_POINT);
  b->set_reproduction(v1::ASEXUAL);
  b->set_selection(v1::FITNESS_PROPORTIONAL);
  b->set_tournament_size(64);
  b->set_elitism(60);
  b->set_vote_weight(100);
  create.set_fitness(v1::HEAD_HEIGHT);
  create.set_visibility(v1::PUBLIC);
  Write("create_all_breeding", 1, create);
  b->set_elitism(61);
  Write("create_elitism_above_size", 1, create);
  create.clear_breeding();
  create.set_size(1000000000);
  Write("create_size_10e9", 1, create);
  create.set_size(4);
  create.set_display_name(std::string("a\0'; DROP TABLE genomes; --", 28));
  create.set_visibility(static_cast<v1::Visibility>(5));
  Write("create_odd_name_bad_visibility", 1, create);
}

void NameSeeds() {
  v1::GetPopulationRequest get;
  for (const char* name :
       {"populations/7", "7", "populations/9223372036854775808", "genomes/1",
        ""}) {
    get.set_name(name);
    Write(std::string("get_population_") + std::to_string(written), 2, get);
  }
  v1::DeletePopulationRequest del;
  del.set_name("populations/1");
  Write("delete_population", 4, del);
  v1::GetGenomeRequest genome;
  genome.set_name("genomes/12");
  Write("get_genome", 6, genome);
  v1::GetLineageRequest lineage;
  lineage.set_genome("12");
  lineage.set_depth(100);
  Write("get_lineage", 8, lineage);
  v1::EvolveRequest evolve;
  evolve.set_population("populations/3");
  evolve.set_generations(10000);
  Write("evolve", 11, evolve);
}

void ListSeeds() {
  v1::ListPopulationsRequest pops;
  pops.set_page_size(2);
  pops.set_page_token(evo::service::EncodePageToken("populations", {5, 0}));
  Write("list_populations_token", 3, pops);
  pops.set_page_token("not a token");
  Write("list_populations_garbage", 3, pops);
  v1::ListGenomesRequest genomes;
  genomes.set_population("populations/2");
  genomes.set_generation(3);
  genomes.set_order(v1::BY_FITNESS);
  genomes.set_state(v1::DONE);
  genomes.set_page_token(evo::service::EncodePageToken("genomes", {3, 1.5}));
  Write("list_genomes_token", 7, genomes);
  genomes.set_order(v1::BY_ID);
  genomes.set_after("genomes/4");
  genomes.set_state(static_cast<v1::EvaluationState>(9));
  Write("list_genomes_after_bad_state", 7, genomes);
  v1::ListBroodRequest brood;
  brood.set_session("sessions/1");
  brood.set_page_token(evo::service::EncodePageToken("brood/1/0", {9, 0}));
  Write("list_brood_token", 15, brood);
}

void ChildSeeds() {
  v1::SubmitGenomesRequest submit;
  submit.set_population("populations/1");
  v1::GenomeInput* walker = submit.add_genomes();
  v1::GenomeInput* morph = submit.add_genomes();
  v1::GenomeInput* bad = submit.add_genomes();
  for (int i = 0; i < 17; ++i) walker->add_genes(i / 16.0);
  for (int i = 0; i < 32; ++i) morph->add_genes(1.0 - i / 31.0);
  for (int i = 0; i < 17; ++i) bad->add_genes(i == 5 ? INFINITY : 0.5);
  Write("submit_genomes", 5, submit);
  v1::MutateRequest mutate;
  mutate.set_parent("genomes/3");
  mutate.set_count(100);
  mutate.set_seed(7);
  mutate.mutable_breeding()->set_mutation_rate(1);
  mutate.mutable_breeding()->set_mutation_sigma(1);
  Write("mutate", 9, mutate);
  v1::CrossoverRequest cross;
  cross.add_parents("genomes/3");
  cross.add_parents("genomes/4");
  cross.set_seed(11);
  cross.mutable_breeding()->set_crossover(v1::ONE_POINT);
  cross.mutable_breeding()->set_mutation_rate(0.5);
  Write("crossover", 10, cross);
  v1::GetTraceRequest trace;
  trace.set_genome("genomes/5");
  trace.set_frame_rate(7.5);
  trace.set_frames_per_chunk(1000);
  Write("get_trace", 12, trace);
  v1::CreateSessionRequest session;
  session.set_population("populations/1");
  session.set_vote_weight(50);
  session.set_brood_size(12);
  Write("create_session", 13, session);
  v1::VoteRequest vote;
  vote.set_session("sessions/1");
  vote.set_genome("genomes/8");
  vote.set_value(-1);
  Write("vote", 14, vote);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_corpus DIR\n");
    return 2;
  }
  dir = argv[1];
  EvaluateSeeds();
  PopulationSeeds();
  NameSeeds();
  ListSeeds();
  ChildSeeds();
  std::printf("wrote %d seeds to %s\n", written, dir.c_str());
  return 0;
}

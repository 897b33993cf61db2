// Bad input against a real evod (issue 5): a table of malformed requests, one
// or more for every RPC that takes input, each with the status code it must
// get and a piece of the message that names the offending field. After every
// case the whole observable state (populations, every genome with its genes,
// the session, its brood and the server's counters) must be exactly as before:
// a failed request changes nothing.
//
// Also here: names full of quotes, SQL and NUL bytes are stored byte for byte
// (accepted, never mangled), and bytes that are not valid UTF-8 in a string
// field, sent raw with grpc::GenericStub (the C++ runtime refuses them while
// parsing, before any handler runs).
#include "tests/service/evod_bad_input_test.h"

#include <cstdio>

#include "absl/strings/escaping.h"

namespace evo::testing::bad_input {

// Evaluate (and BatchEvaluate, SubmitGenomes) with genes that are wrong.
std::vector<BadCase> EvodBadInputTest::GeneCases() {
  struct BadGenes {
    std::string name;
    std::vector<double> genes;
    std::string message;
  };
  const std::vector<BadGenes> bad = {
      {"16 genes", Genes(16), "genes has 16 values; species walker2d"},
      {"18 genes", Genes(18), "genes has 18 values"},
      {"no genes", {}, "genes has 0 values"},
      {"morph2d's 32 genes", Genes(32), "genes has 32 values"},
      {"NaN", With(Genes(17), 3, kNaN), "genes[3] is nan"},
      {"+inf", With(Genes(17), 0, kInf), "genes[0] is inf"},
      {"-inf", With(Genes(17), 16, -kInf), "genes[16] is -inf"},
      {"above 1", With(Genes(17), 5, 1.5), "genes[5] is 1.5"},
      {"just above 1", With(Genes(17), 5, 1.0000001), "genes[5] is 1.0000001"},
      {"below 0", With(Genes(17), 7, -1e-9), "genes[7] is -1e-09"},
      {"huge", With(Genes(17), 1, 1e308), "genes[1] is 1e+308"},
  };
  std::vector<BadCase> cases;
  for (const BadGenes& b : bad) {
    const v1::EvaluateRequest request = EvalRequest(b.genes);
    cases.push_back({"Evaluate " + b.name,
                     Unary(&client::EvoClient::Evaluate, request),
                     Code::kInvalidArgument, b.message});
    cases.push_back({"BatchEvaluate " + b.name,
                     [this, request] {
                       auto all = client_->BatchEvaluateAll({request});
                       if (!all.ok()) return all.status();
                       return absl::Status(
                           static_cast<Code>(all->at(0).error_code()),
                           all->at(0).error_message());
                     },
                     Code::kInvalidArgument, b.message});
    v1::SubmitGenomesRequest submit;
    submit.set_population(walkers_);
    AddGenome(Genes(17), &submit);
    AddGenome(b.genes, &submit);
    cases.push_back({"SubmitGenomes second genome " + b.name,
                     Unary(&client::EvoClient::SubmitGenomes, submit),
                     Code::kInvalidArgument, "genomes[1]." + b.message});
  }
  for (const std::string& species :
       {std::string("walker9d"), std::string(""), kSql,
        std::string("walker2d\0", 9), std::string("\"walker2d\"")}) {
    cases.push_back(
        {"Evaluate species " + species,
         [this, species] {
           return client_->Evaluate(EvalRequest(Genes(17), species)).status();
         },
         Code::kInvalidArgument, "species: species \""});
  }
  return cases;
}

// SimulationSettings out of range, through Evaluate and CreatePopulation.
std::vector<BadCase> EvodBadInputTest::SettingsCases() {
  struct BadSettings {
    std::string name;
    std::function<void(v1::SimulationSettings*)> set;
    std::string message;
  };
  using S = v1::SimulationSettings;
  const std::vector<BadSettings> bad = {
      {"10^6 s", [](S* s) { s->set_duration_s(1e6); },
       "settings.duration_s is 1e+06"},
      {"just over 120 s", [](S* s) { s->set_duration_s(120.000001); },
       "settings.duration_s is 120.000001"},
      {"0 s", [](S* s) { s->set_duration_s(0); }, "settings.duration_s is 0"},
      {"NaN s", [](S* s) { s->set_duration_s(kNaN); },
       "settings.duration_s is nan"},
      {"less than a step", [](S* s) { s->set_duration_s(1e-4); },
       "settings.duration_s is 0.0001; it must cover at least one step"},
      {"10^6 frames/s", [](S* s) { s->set_frame_rate(1e6); },
       "settings.frame_rate is 1e+06"},
      {"inf frames/s", [](S* s) { s->set_frame_rate(kInf); },
       "settings.frame_rate is inf"},
      {"0 frames/s", [](S* s) { s->set_frame_rate(0); },
       "settings.frame_rate is 0"},
      {"10^6 steps/s", [](S* s) { s->set_steps_per_second(1000000); },
       "settings.steps_per_second is 1000000"},
      {"negative steps/s", [](S* s) { s->set_steps_per_second(-120); },
       "settings.steps_per_second is -120"},
      {"gravity inf", [](S* s) { s->set_gravity(kInf); },
       "settings.gravity is inf"},
      {"restitution -1", [](S* s) { s->set_restitution(-1); },
       "settings.restitution is -1"},
      {"friction NaN", [](S* s) { s->set_friction(kNaN); },
       "settings.friction is nan"},
      {"damping = steps/s", [](S* s) { s->set_linear_damping(120); },
       "settings.linear_damping is 120"},
      {"angular damping -inf", [](S* s) { s->set_angular_damping(-kInf); },
       "settings.angular_damping is -inf"},
      {"10^6 impulse iterations",
       [](S* s) { s->set_impulse_iterations(1000000); },
       "settings.impulse_iterations is 1000000"},
      {"muscle strength 0", [](S* s) { s->set_muscle_strength(0); },
       "settings.muscle_strength is 0"},
      {"physics version 3", [](S* s) { s->set_physics_version(3); },
       "settings.physics_version is 3"},
      {"physics version 0", [](S* s) { s->set_physics_version(0); },
       "settings.physics_version is 0"},
      {"muscle power nan", [](S* s) { s->set_muscle_power(kNaN); },
       "settings.muscle_power is nan"},
      {"upright fraction 1.5", [](S* s) { s->set_upright_fraction(1.5); },
       "settings.upright_fraction is 1.5"},
  };
  std::vector<BadCase> cases;
  for (const BadSettings& b : bad) {
    v1::EvaluateRequest eval = EvalRequest(Genes(17));
    eval.set_include_trace(true);
    b.set(eval.mutable_settings());
    cases.push_back({"Evaluate " + b.name,
                     Unary(&client::EvoClient::Evaluate, eval),
                     Code::kInvalidArgument, b.message});
    v1::CreatePopulationRequest create;
    create.set_species("walker2d");
    create.set_size(4);
    b.set(create.mutable_settings());
    cases.push_back({"CreatePopulation " + b.name,
                     Unary(&client::EvoClient::CreatePopulation, create),
                     Code::kInvalidArgument, b.message});
  }
  return cases;
}

std::vector<BadCase> EvodBadInputTest::PopulationCases() {
  auto create = [this](std::function<void(v1::CreatePopulationRequest*)> set) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(4);
    set(&request);
    return Unary(&client::EvoClient::CreatePopulation, request);
  };
  using R = v1::CreatePopulationRequest;
  return {
      {"size 10^9", create([](R* r) { r->set_size(1000000000); }),
       Code::kResourceExhausted,
       "size is 1000000000; the limit is 500 (evod --max-population-size)"},
      {"size just over the limit",
       create([](R* r) { r->set_size(kMaxPopulationSize + 1); }),
       Code::kResourceExhausted, "size is 501"},
      {"size over the queue quota",
       create([](R* r) { r->set_size(kMaxQueued + 1); }),
       Code::kResourceExhausted, "(evod --max-queued-per-user)"},
      {"size 1", create([](R* r) { r->set_size(1); }), Code::kInvalidArgument,
       "size is 1; it must be at least 2"},
      {"size 0", create([](R* r) { r->set_size(0); }), Code::kInvalidArgument,
       "size is 0"},
      {"size INT32_MIN",
       create([](R* r) { r->set_size(std::numeric_limits<int32_t>::min()); }),
       Code::kInvalidArgument, "size is -2147483648"},
      {"unknown species", create([](R* r) { r->set_species("walker9d"); }),
       Code::kInvalidArgument, "species: species \"walker9d\" is unknown"},
      {"species SQL", create([](R* r) { r->set_species(kSql); }),
       Code::kInvalidArgument, "species: species \"\\'; DROP TABLE"},
      {"display_name 201 bytes",
       create([](R* r) { r->set_display_name(std::string(201, 'x')); }),
       Code::kInvalidArgument, "display_name is 201 bytes; at most 200"},
      {"display_name 201 NULs",
       create([](R* r) { r->set_display_name(std::string(201, '\0')); }),
       Code::kInvalidArgument, "display_name is 201 bytes"},
      {"fitness 9",
       create([](R* r) { r->set_fitness(static_cast<v1::FitnessMetric>(9)); }),
       Code::kInvalidArgument, "fitness 9 is not a known metric"},
      {"visibility -1",
       create([](R* r) { r->set_visibility(static_cast<v1::Visibility>(-1)); }),
       Code::kInvalidArgument, "visibility -1 is not PRIVATE"},
      {"FOLLOW_PATH without a path",
       create([](R* r) { r->set_fitness(v1::FOLLOW_PATH); }),
       Code::kInvalidArgument, "fitness_path: FOLLOW_PATH needs the path"},
      {"a path without FOLLOW_PATH", create([](R* r) {
         for (double v : {0, 1, 1, 1}) r->mutable_fitness_path()->add_points(v);
       }),
       Code::kInvalidArgument, "fitness_path: only a FOLLOW_PATH population"},
      {"a path of 1001 points", create([](R* r) {
         r->set_fitness(v1::FOLLOW_PATH);
         for (int i = 0; i < 2002; ++i)
           r->mutable_fitness_path()->add_points(1);
       }),
       Code::kInvalidArgument, "fitness_path.points: 1001 points"},
      {"a path through infinity", create([](R* r) {
         r->set_fitness(v1::FOLLOW_PATH);
         for (double v :
              {0.0, 1.0, std::numeric_limits<double>::infinity(), 1.0})
           r->mutable_fitness_path()->add_points(v);
       }),
       Code::kInvalidArgument, "fitness_path.points[2]: inf is not a finite"},
      {"a path back in time", create([](R* r) {
         r->set_fitness(v1::FOLLOW_PATH);
         for (double v : {0, 1, 1, 1, 2, 1})
           r->mutable_fitness_path()->add_points(v);
         for (double t : {0, 2, 1}) r->mutable_fitness_path()->add_times(t);
       }),
       Code::kInvalidArgument, "fitness_path.times[2]: 1 is before"},
      {"a 3D path for a 2D species", create([](R* r) {
         r->set_fitness(v1::FOLLOW_PATH);
         for (double v : {0, 1, 1, 1, 2, 1, 3})
           r->mutable_fitness_path()->add_points(v);
       }),
       Code::kInvalidArgument,
       "fitness_path.points: 7 coordinates are not whole points of 2"},
  };
}

// BreedingSettings out of range, through CreatePopulation, Mutate, Crossover.
std::vector<BadCase> EvodBadInputTest::BreedingCases() {
  struct BadBreeding {
    std::string name;
    std::function<void(v1::BreedingSettings*)> set;
    std::string message;
  };
  using B = v1::BreedingSettings;
  const std::vector<BadBreeding> bad = {
      {"mutation_rate NaN", [](B* b) { b->set_mutation_rate(kNaN); },
       "breeding.mutation_rate is nan"},
      {"mutation_rate just over 1",
       [](B* b) { b->set_mutation_rate(1.0000001); },
       "breeding.mutation_rate is 1.0000001"},
      {"mutation_sigma -inf", [](B* b) { b->set_mutation_sigma(-kInf); },
       "breeding.mutation_sigma is -inf"},
      {"crossover 9",
       [](B* b) { b->set_crossover(static_cast<v1::CrossoverMode>(9)); },
       "breeding.crossover 9 is not a known mode"},
  };
  std::vector<BadCase> cases;
  for (const BadBreeding& b : bad) {
    v1::CreatePopulationRequest create;
    create.set_species("walker2d");
    create.set_size(4);
    b.set(create.mutable_breeding());
    cases.push_back({"CreatePopulation " + b.name,
                     Unary(&client::EvoClient::CreatePopulation, create),
                     Code::kInvalidArgument, b.message});
    v1::MutateRequest mutate;
    mutate.set_parent(walker_);
    b.set(mutate.mutable_breeding());
    cases.push_back({"Mutate " + b.name,
                     Unary(&client::EvoClient::Mutate, mutate),
                     Code::kInvalidArgument, b.message});
    v1::CrossoverRequest cross;
    cross.add_parents(walker_);
    cross.add_parents(walker_);
    b.set(cross.mutable_breeding());
    cases.push_back({"Crossover " + b.name,
                     Unary(&client::EvoClient::Crossover, cross),
                     Code::kInvalidArgument, b.message});
  }
  auto create = [this](std::function<void(B*)> set) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(4);
    set(request.mutable_breeding());
    return Unary(&client::EvoClient::CreatePopulation, request);
  };
  cases.push_back({"elitism above size",
                   create([](B* b) { b->set_elitism(5); }),
                   Code::kInvalidArgument, "breeding.elitism is 5"});
  cases.push_back({"tournament 0",
                   create([](B* b) { b->set_tournament_size(0); }),
                   Code::kInvalidArgument, "breeding.tournament_size is 0"});
  cases.push_back({"reproduction 5", create([](B* b) {
                     b->set_reproduction(static_cast<v1::ReproductionMode>(5));
                   }),
                   Code::kInvalidArgument, "breeding.reproduction 5"});
  cases.push_back({"selection -3", create([](B* b) {
                     b->set_selection(static_cast<v1::SelectionMode>(-3));
                   }),
                   Code::kInvalidArgument, "breeding.selection -3"});
  cases.push_back({"vote_weight 101",
                   create([](B* b) { b->set_vote_weight(101); }),
                   Code::kInvalidArgument, "breeding.vote_weight is 101"});
  return cases;
}

// Page sizes, page tokens and filters of the List calls.
std::vector<BadCase> EvodBadInputTest::ListCases() {
  auto pops = [this](int size, std::string token) {
    v1::ListPopulationsRequest request;
    request.set_page_size(size);
    request.set_page_token(token);
    return Unary(&client::EvoClient::ListPopulations, request);
  };
  // ListGenomes' cases are StreamGenomes' too (the same checks, before the
  // stream's first message).
  struct GenomeCase {
    std::string name;
    std::function<void(v1::ListGenomesRequest*)> set;
    Code code;
    std::string message;
  };
  std::vector<GenomeCase> genome_cases;
  auto genomes = [&](std::string name,
                     std::function<void(v1::ListGenomesRequest*)> set,
                     Code code, std::string message) {
    genome_cases.push_back(
        {std::move(name), std::move(set), code, std::move(message)});
  };
  auto stats = [this](int64_t start, int page_size) {
    v1::ListGenerationStatsRequest request;
    request.set_population(walkers_);
    request.set_start_generation(start);
    request.set_page_size(page_size);
    return Unary(&client::EvoClient::ListGenerationStats, request);
  };
  using G = v1::ListGenomesRequest;
  const std::string malformed = "page_token is malformed";
  const std::string other_query = "page_token was made for another query";
  // Well-formed base64 of what the server could never have written.
  const std::string negative_id = "MToxOi01OjA";  // "1:1:-5:0"
  genomes(
      "ListGenomes page_size -5", [](G* r) { r->set_page_size(-5); },
      Code::kInvalidArgument, "page_size is -5");
  genomes(
      "ListGenomes token garbage", [](G* r) { r->set_page_token("%%%"); },
      Code::kInvalidArgument, malformed);
  genomes(
      "ListGenomes token of another population",
      [this](G* r) {
        r->set_population(morphs_);
        r->set_page_token(walkers_token_);
      },
      Code::kInvalidArgument, other_query);
  genomes(
      "ListGenomes token with another order",
      [this](G* r) {
        r->set_order(v1::BY_FITNESS);
        r->set_page_token(walkers_token_);
      },
      Code::kInvalidArgument, other_query);
  genomes(
      "ListGenomes order 7",
      [](G* r) { r->set_order(static_cast<v1::GenomeOrder>(7)); },
      Code::kInvalidArgument, "order 7 is not known");
  genomes(
      "ListGenomes state 9",
      [](G* r) { r->set_state(static_cast<v1::EvaluationState>(9)); },
      Code::kInvalidArgument, "state 9 is not a known state");
  genomes(
      "ListGenomes after with BY_FITNESS",
      [this](G* r) {
        r->set_order(v1::BY_FITNESS);
        r->set_after(walker_);
      },
      Code::kInvalidArgument, "after needs order BY_ID");
  std::vector<BadCase> cases = {
      {"ListPopulations page_size -1", pops(-1, ""), Code::kInvalidArgument,
       "page_size is -1"},
      {"ListPopulations page_size INT32_MIN",
       pops(std::numeric_limits<int32_t>::min(), ""), Code::kInvalidArgument,
       "page_size is -2147483648"},
      {"ListPopulations token garbage", pops(0, "not a token!"),
       Code::kInvalidArgument, malformed},
      {"ListPopulations token SQL", pops(0, kSql), Code::kInvalidArgument,
       malformed},
      {"ListPopulations token NULs", pops(0, std::string(8, '\0')),
       Code::kInvalidArgument, malformed},
      {"ListPopulations token 10^4 bytes", pops(0, std::string(10000, 'A')),
       Code::kInvalidArgument, malformed},
      {"ListPopulations negative id token", pops(0, negative_id),
       Code::kInvalidArgument, malformed},
      {"ListPopulations ListGenomes' token", pops(0, walkers_token_),
       Code::kInvalidArgument, other_query},
      {"ListGenerationStats start_generation -1", stats(-1, 0),
       Code::kInvalidArgument, "start_generation is -1; it must be >= 0"},
      {"ListGenerationStats start_generation INT64_MIN",
       stats(std::numeric_limits<int64_t>::min(), 0), Code::kInvalidArgument,
       "start_generation is -9223372036854775808"},
      {"ListGenerationStats page_size -1", stats(0, -1), Code::kInvalidArgument,
       "page_size is -1"},
  };
  for (const GenomeCase& g : genome_cases) {
    for (bool stream : {false, true}) {
      v1::ListGenomesRequest request;
      request.set_population(walkers_);
      g.set(&request);
      client::EvoClient* c = client_.get();
      std::function<absl::Status()> call =
          stream ? std::function<absl::Status()>([c, request] {
            return c->StreamGenomes(request, Ignore<v1::ListGenomesResponse>());
          })
                 : Unary(&client::EvoClient::ListGenomes, request);
      cases.push_back({(stream ? "Stream" : "List") + g.name.substr(4),
                       std::move(call), g.code, g.message});
    }
  }
  return cases;
}

std::vector<BadCase> EvodBadInputTest::ChildCases() {
  auto mutate = [this](std::function<void(v1::MutateRequest*)> set) {
    v1::MutateRequest request;
    request.set_parent(walker_);
    set(&request);
    return Unary(&client::EvoClient::Mutate, request);
  };
  auto cross = [this](std::vector<std::string> parents, int count) {
    v1::CrossoverRequest request;
    for (const std::string& p : parents) request.add_parents(p);
    request.set_count(count);
    return Unary(&client::EvoClient::Crossover, request);
  };
  v1::SubmitGenomesRequest none, too_many, over_quota;
  none.set_population(walkers_);
  too_many.set_population(walkers_);
  over_quota.set_population(walkers_);
  for (int i = 0; i < 1001; ++i) too_many.add_genomes();
  for (int i = 0; i <= kMaxQueued; ++i) AddGenome(Genes(17), &over_quota);
  auto submit = [this](v1::SubmitGenomesRequest request) {
    return Unary(&client::EvoClient::SubmitGenomes, request);
  };
  using M = v1::MutateRequest;
  return {
      {"SubmitGenomes none", submit(none), Code::kInvalidArgument,
       "genomes has 0 entries; send 1 to 1000"},
      {"SubmitGenomes 1001", submit(too_many), Code::kInvalidArgument,
       "genomes has 1001 entries"},
      {"SubmitGenomes over the queue quota", submit(over_quota),
       Code::kResourceExhausted, "(evod --max-queued-per-user)"},
      {"Mutate count -1", mutate([](M* r) { r->set_count(-1); }),
       Code::kInvalidArgument, "count is -1; it must be in [1, 100]"},
      {"Mutate count 10^6", mutate([](M* r) { r->set_count(1000000); }),
       Code::kInvalidArgument, "count is 1000000"},
      {"Mutate over the queue quota",
       mutate([](M* r) { r->set_count(kMaxQueued + 1); }),
       Code::kResourceExhausted, "(evod --max-queued-per-user)"},
      {"Crossover one parent", cross({walker_}, 1), Code::kInvalidArgument,
       "parents has 1 entries; it needs exactly 2"},
      {"Crossover no parents", cross({}, 1), Code::kInvalidArgument,
       "parents has 0 entries"},
      {"Crossover three parents", cross({walker_, walker_, walker_}, 1),
       Code::kInvalidArgument, "parents has 3 entries"},
      {"Crossover of two species", cross({walker_, morph_}, 1),
       Code::kInvalidArgument,
       "parents are of different species (walker2d, morph2d)"},
      {"Crossover count 101", cross({walker_, walker_}, 101),
       Code::kInvalidArgument, "count is 101"},
      {"Crossover parents[1] a population", cross({walker_, walkers_}, 1),
       Code::kInvalidArgument, "parents[1] \"populations/"},
      {"Crossover parents[0] missing", cross({"genomes/999999", walker_}, 1),
       Code::kNotFound, "genome 999999 does not exist"},
  };
}

std::vector<BadCase> EvodBadInputTest::EvolutionAndTraceCases() {
  auto evolve = [this](int generations) {
    v1::EvolveRequest request;
    request.set_population(walkers_);
    request.set_generations(generations);
    return [this, request] {
      return client_->Evolve(request, Ignore<v1::EvolutionProgress>());
    };
  };
  auto trace = [this](std::function<void(v1::GetTraceRequest*)> set) {
    v1::GetTraceRequest request;
    request.set_genome(walker_);
    set(&request);
    return [this, request] {
      return client_->GetTrace(request, Ignore<v1::TraceChunk>());
    };
  };
  v1::GetLineageRequest deep, negative;
  deep.set_genome(walker_);
  deep.set_depth(101);
  negative.set_genome(walker_);
  negative.set_depth(-1);
  using T = v1::GetTraceRequest;
  return {
      {"Evolve 0 generations", evolve(0), Code::kInvalidArgument,
       "generations is 0; it must be in [1, 10000]"},
      {"Evolve -1 generations", evolve(-1), Code::kInvalidArgument,
       "generations is -1"},
      {"Evolve 10^6 generations", evolve(1000000), Code::kInvalidArgument,
       "generations is 1000000"},
      {"Evolve INT32_MAX generations",
       evolve(std::numeric_limits<int32_t>::max()), Code::kInvalidArgument,
       "generations is 2147483647"},
      {"GetLineage depth 101", Unary(&client::EvoClient::GetLineage, deep),
       Code::kInvalidArgument, "depth is 101; it must be in [1, 100]"},
      {"GetLineage depth -1", Unary(&client::EvoClient::GetLineage, negative),
       Code::kInvalidArgument, "depth is -1"},
      {"GetTrace 10^6 frames/s", trace([](T* r) { r->set_frame_rate(1e6); }),
       Code::kInvalidArgument, "frame_rate: settings.frame_rate is 1e+06"},
      {"GetTrace NaN frames/s", trace([](T* r) { r->set_frame_rate(kNaN); }),
       Code::kInvalidArgument, "frame_rate: settings.frame_rate is nan"},
      {"GetTrace 0 frames/s", trace([](T* r) { r->set_frame_rate(0); }),
       Code::kInvalidArgument, "frame_rate: settings.frame_rate is 0"},
      {"GetTrace -inf frames/s", trace([](T* r) { r->set_frame_rate(-kInf); }),
       Code::kInvalidArgument, "frame_rate: settings.frame_rate is -inf"},
      {"GetTrace 10^6 frames per chunk",
       trace([](T* r) { r->set_frames_per_chunk(1000000); }),
       Code::kInvalidArgument, "frames_per_chunk is 1000000"},
      {"GetTrace -1 frames per chunk",
       trace([](T* r) { r->set_frames_per_chunk(-1); }), Code::kInvalidArgument,
       "frames_per_chunk is -1"},
      {"GetTrace position_resolution 0",
       trace([](T* r) { r->set_position_resolution(0); }),
       Code::kInvalidArgument, "position_resolution is 0; it must be in (0, 1]"},
      {"GetTrace position_resolution 2",
       trace([](T* r) { r->set_position_resolution(2); }),
       Code::kInvalidArgument, "position_resolution is 2"},
      {"GetTrace position_resolution -0.001",
       trace([](T* r) { r->set_position_resolution(-0.001); }),
       Code::kInvalidArgument, "position_resolution is -0.001"},
      {"GetTrace position_resolution NaN",
       trace([](T* r) { r->set_position_resolution(kNaN); }),
       Code::kInvalidArgument, "position_resolution is nan"},
      {"GetTrace position_resolution inf",
       trace([](T* r) { r->set_position_resolution(kInf); }),
       Code::kInvalidArgument, "position_resolution is inf"},
  };
}

std::vector<BadCase> EvodBadInputTest::SessionCases() {
  auto create = [this](std::function<void(v1::CreateSessionRequest*)> set) {
    v1::CreateSessionRequest request;
    request.set_population(walkers_);
    set(&request);
    return Unary(&client::EvoClient::CreateSession, request);
  };
  auto invite = [this](std::string user) {
    v1::InviteToSessionRequest request;
    request.set_session(session_);
    request.set_user(user);
    return Unary(&client::EvoClient::InviteToSession, request);
  };
  auto join = [this](std::string code) {
    v1::JoinSessionRequest request;
    request.set_join_code(code);
    return Unary(&client::EvoClient::JoinSession, request);
  };
  auto vote = [this](std::string genome, int value) {
    v1::VoteRequest request;
    request.set_session(session_);
    request.set_genome(genome);
    request.set_value(value);
    return Unary(&client::EvoClient::Vote, request);
  };
  auto pick = [this](std::string genome) {
    v1::PickRequest request;
    request.set_session(session_);
    request.set_genome(genome);
    request.set_picked(true);
    return Unary(&client::EvoClient::Pick, request);
  };
  auto brood = [this](int size, std::string token) {
    v1::ListBroodRequest request;
    request.set_session(session_);
    request.set_page_size(size);
    request.set_page_token(token);
    return Unary(&client::EvoClient::ListBrood, request);
  };
  auto advance = [this](int64_t expected) {
    v1::AdvanceRequest request;
    request.set_session(session_);
    request.set_expected_generation(expected);
    return Unary(&client::EvoClient::Advance, request);
  };
  using C = v1::CreateSessionRequest;
  const std::string not_current = " is not in the current generation 0";
  return {
      {"CreateSession vote_weight NaN",
       create([](C* r) { r->set_vote_weight(kNaN); }), Code::kInvalidArgument,
       "vote_weight is nan"},
      {"CreateSession vote_weight -1",
       create([](C* r) { r->set_vote_weight(-1); }), Code::kInvalidArgument,
       "vote_weight is -1"},
      {"CreateSession brood_size -1",
       create([](C* r) { r->set_brood_size(-1); }), Code::kInvalidArgument,
       "brood_size is -1; it must be in [1, 1000]"},
      {"CreateSession brood_size 10^6",
       create([](C* r) { r->set_brood_size(1000000); }), Code::kInvalidArgument,
       "brood_size is 1000000"},
      {"InviteToSession no user", invite(""), Code::kInvalidArgument,
       "user is required"},
      {"InviteToSession unknown user", invite("mallory"), Code::kNotFound,
       "user mallory does not exist"},
      {"InviteToSession SQL user", invite(kSql), Code::kNotFound,
       "user '; DROP TABLE genomes; -- does not exist"},
      {"JoinSession no code", join(""), Code::kInvalidArgument,
       "join_code is required"},
      {"JoinSession wrong code", join(std::string(32, '0')), Code::kNotFound,
       "join code does not exist"},
      {"JoinSession SQL code", join("' OR '1'='1"), Code::kNotFound,
       "join code does not exist"},
      {"Vote 2", vote(walker_, 2), Code::kInvalidArgument,
       "value is 2; it must be +1, -1 or 0"},
      {"Vote INT32_MIN", vote(walker_, std::numeric_limits<int32_t>::min()),
       Code::kInvalidArgument, "value is -2147483648"},
      {"Vote on another population's genome", vote(morph_, 1),
       Code::kFailedPrecondition,
       absl::StrCat("genome ", morph_.substr(8), not_current)},
      {"Vote on a missing genome", vote("genomes/999999", 1), Code::kNotFound,
       "genome 999999 does not exist"},
      {"Pick another population's genome", pick(morph_),
       Code::kFailedPrecondition, not_current},
      {"Pick a population", pick(walkers_), Code::kInvalidArgument,
       "genome \"populations/"},
      {"ListBrood page_size -1", brood(-1, ""), Code::kInvalidArgument,
       "page_size is -1"},
      {"ListBrood token garbage", brood(0, "!!"), Code::kInvalidArgument,
       "page_token is malformed"},
      {"ListBrood ListGenomes' token", brood(0, walkers_token_),
       Code::kInvalidArgument, "page_token was made for another query"},
      {"Advance from generation 5", advance(5), Code::kFailedPrecondition,
       "the current generation is 0"},
      {"Advance from generation -1", advance(-1), Code::kFailedPrecondition,
       "the current generation is 0"},
  };
}

std::vector<BadCase> EvodBadInputTest::NewerCases() {
  using S = v1::Evo::Stub;
  auto publish = [this](std::string title) {
    v1::PublishRequest r;
    r.set_title(title);
    auto call =
        StubWithName(&S::Publish, &v1::PublishRequest::mutable_genome, r);
    return [call, this] { return call(walker_); };
  };
  v1::ListSessionsRequest sessions;
  sessions.set_page_size(-1);
  v1::ListGalleryRequest gallery;
  gallery.set_page_size(-1);
  v1::UpdatePopulationRequest update;
  update.set_visibility(static_cast<v1::Visibility>(9));
  auto list_sessions = StubWithName(
      &S::ListSessions, &v1::ListSessionsRequest::mutable_page_token, sessions);
  auto list_gallery = StubWithName(
      &S::ListGallery, &v1::ListGalleryRequest::mutable_page_token, gallery);
  auto sessions_token = StubWithName(
      &S::ListSessions, &v1::ListSessionsRequest::mutable_page_token);
  auto gallery_token = StubWithName(
      &S::ListGallery, &v1::ListGalleryRequest::mutable_page_token);
  auto update_call =
      StubWithName(&S::UpdatePopulation,
                   &v1::UpdatePopulationRequest::mutable_population, update);
  return {
      {"Publish no title", publish(""), Code::kInvalidArgument,
       "title is required"},
      {"Publish 201-byte title", publish(std::string(201, 't')),
       Code::kInvalidArgument, "title is 201 bytes"},
      {"ListSessions page_size -1", [=] { return list_sessions(""); },
       Code::kInvalidArgument, "page_size is -1"},
      {"ListSessions token garbage", [=] { return sessions_token("!!"); },
       Code::kInvalidArgument, "page_token is malformed"},
      {"ListSessions ListGenomes' token",
       [=, this] { return sessions_token(walkers_token_); },
       Code::kInvalidArgument, "page_token was made for another query"},
      {"ListGallery page_size -1", [=] { return list_gallery(""); },
       Code::kInvalidArgument, "page_size is -1"},
      {"ListGallery token garbage", [=] { return gallery_token("%"); },
       Code::kInvalidArgument, "page_token is malformed"},
      {"UpdatePopulation visibility 9",
       [=, this] { return update_call(walkers_); }, Code::kInvalidArgument,
       "visibility 9"},
  };
}

// Requests over gRPC's default 4 MiB receive limit (evod sets none).
std::vector<BadCase> EvodBadInputTest::OversizedCases() {
  const v1::EvaluateRequest huge = EvalRequest(Genes(600000));  // 4.8 MB
  v1::SubmitGenomesRequest submit;
  submit.set_population(walkers_);
  for (int i = 0; i < 1000; ++i) AddGenome(Genes(600), &submit);
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(4);
  create.set_display_name(std::string(5 << 20, 'x'));
  const std::string limit = "larger than max";
  return {
      {"Evaluate 4.8 MB", Unary(&client::EvoClient::Evaluate, huge),
       Code::kResourceExhausted, limit},
      {"BatchEvaluate 4.8 MB",
       [this, huge] { return client_->BatchEvaluateAll({huge}).status(); },
       Code::kResourceExhausted, limit},
      {"SubmitGenomes 4.8 MB", Unary(&client::EvoClient::SubmitGenomes, submit),
       Code::kResourceExhausted, limit},
      {"CreatePopulation 5 MiB display_name",
       Unary(&client::EvoClient::CreatePopulation, create),
       Code::kResourceExhausted, limit},
  };
}

// Bytes that are not UTF-8 in a proto3 string field, sent raw (appended to a
// valid request: the last value of a field wins).
std::vector<BadCase> EvodBadInputTest::Utf8Cases() {
  auto raw = [this](std::string method, const google::protobuf::Message& base,
                    std::string field_bytes) {
    const std::string bytes = base.SerializeAsString() + field_bytes;
    return [this, method, bytes] {
      return client::ToAbslStatus(RawUnary(method, bytes));
    };
  };
  // A length-delimited field: tag (number << 3 | 2), length, bytes.
  auto field = [](int number, std::string value) {
    return absl::StrCat(std::string(1, static_cast<char>(number << 3 | 2)),
                        std::string(1, static_cast<char>(value.size())), value);
  };
  const std::string bad = "\xff\xfe\xc0\xafz";
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(4);
  const v1::EvaluateRequest eval = EvalRequest(Genes(17));
  v1::GetPopulationRequest get;
  v1::JoinSessionRequest join;
  v1::InviteToSessionRequest invite;
  invite.set_session(session_);
  // gRPC's generated handler refuses them before evod's code runs, with
  // INTERNAL and no message; evod's MalformedRequestInterceptor makes that
  // INVALID_ARGUMENT naming the method.
  const Code code = Code::kInvalidArgument;
  const std::string message = " does not parse: a string field holds bytes";
  return {
      {"CreatePopulation display_name",
       raw("CreatePopulation", create, field(4, bad)), code, message},
      {"Evaluate species", raw("Evaluate", eval, field(1, bad)), code,
       "the request to /evo.v1.Evo/Evaluate does not parse"},
      {"GetPopulation name", raw("GetPopulation", get, field(1, bad)), code,
       message},
      {"JoinSession join_code", raw("JoinSession", join, field(1, bad)), code,
       message},
      {"InviteToSession user", raw("InviteToSession", invite, field(2, bad)),
       code, message},
      {"CreatePopulation truncated",
       raw("CreatePopulation", create, "\x22\x7f"), code, message},
  };
}

namespace {

TEST_F(EvodBadInputTest, EveryBadRequestIsRefusedAndChangesNothing) {
  std::vector<BadCase> cases;
  for (const auto& group :
       {GeneCases(), SettingsCases(), PopulationCases(), BreedingCases(),
        ListCases(), ChildCases(), EvolutionAndTraceCases(), SessionCases(),
        NameCases(), NewerCases(), OversizedCases(), Utf8Cases()}) {
    cases.insert(cases.end(), group.begin(), group.end());
  }
  std::printf("%zu bad requests\n", cases.size());
  RunCases(cases);
  // The server is still up and well.
  absl::StatusOr<v1::ServerStatus> status = client_->GetServerStatus();
  EXPECT_TRUE(status.ok()) << status.status();
}

// Display names are free text: quotes, SQL and NUL bytes are accepted and come
// back byte for byte (the 200-byte limit counts NULs); nothing is executed.
TEST_F(EvodBadInputTest, OddDisplayNamesAreStoredByteForByte) {
  const std::vector<std::string> names = {
      kSql,
      "Robert'); DROP TABLE populations;--",
      "\"double\" 'single' `back` \\ %s %n",
      std::string("nul\0inside\0", 11),
      std::string(200, '\0'),
      std::string("\0", 1),
      "\xc3\xa9t\xc3\xa9 \xe2\x80\x94 \xf0\x9f\xa6\x8e",  // valid UTF-8
  };
  for (const std::string& display_name : names) {
    SCOPED_TRACE(absl::CHexEscape(display_name));
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(2);
    request.set_display_name(display_name);
    absl::StatusOr<v1::Population> created = client_->CreatePopulation(request);
    ASSERT_TRUE(created.ok()) << created.status();
    EXPECT_EQ(created->display_name(), display_name);
    v1::GetPopulationRequest get;
    get.set_name(created->name());
    absl::StatusOr<v1::Population> read = client_->GetPopulation(get);
    ASSERT_TRUE(read.ok()) << read.status();
    EXPECT_EQ(read->display_name(), display_name);
    WaitIdle(client_.get(), created->name());  // keeps the queue quota free
  }
  absl::StatusOr<std::vector<v1::Population>> all =
      client_->ListAllPopulations({});
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), names.size() + 2);
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(all->at(i + 2).display_name(), names[i]);
  }
  // The tables the SQL names would drop are all there.
  EXPECT_EQ(AllGenomes(client_.get(), walkers_).size(), 6u);
}

}  // namespace
}  // namespace evo::testing::bad_input

// evo-gaits: runs a plain genetic algorithm in-process for each species and
// physics version asked for, and prints one table row per run describing the
// best genome's gait: how far, how often airborne, how fast, its Froude
// number, its head height and the energy audit (docs/model.md 7.5). It is the
// evidence that a physics version breeds walkers rather than exploits.
//
//   evo-gaits                                 # every species, v1 and v2
//   evo-gaits --species walker2d --physics 2 --fitness upright --json
//   evo-gaits --out docs/gaits                # also writes each best genome
//
// The GA: generation 0 random, then --generations bred ones of
// --population genomes (tournament 3, uniform crossover, mutation rate 0.1,
// sigma 0.1, elitism 2: evolution::BreedingSettings' defaults), fitness as
// chosen, every genome simulated for 10 s with the version's default
// settings. Deterministic for a given --seed: the same table on any machine.
//
// Exit codes: 0 ok, 2 bad command line, 1 a run failed.
#include <algorithm>
#include <cstdio>
#include <cerrno>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "server/base/command_line.h"
#include "server/base/status_macros.h"
#include "server/evolution/breeding.h"
#include "server/sim/evaluate.h"
#include "server/sim/settings.h"
#include "server/sim/species.h"

ABSL_FLAG(std::string, species,
          "walker2d,morph2d,morph3d,vertebrate2d,vertebrate3d",
          "species (default: all five)");
ABSL_FLAG(std::string, physics, "1,2", "physics versions (default 1,2)");
ABSL_FLAG(std::string, fitness, "displacement",
          "displacement (default), upright, distance or head");
ABSL_FLAG(int, population, 200, "genomes per generation (default 200)");
ABSL_FLAG(int, generations, 40,
          "bred generations after the random one (default 40)");
ABSL_FLAG(uint64_t, seed, 1, "the GA's seed (default 1)");
ABSL_FLAG(int, threads, 2, "evaluation threads (default 2)");
ABSL_FLAG(double, strength, 0, "override the version's muscle_strength");
ABSL_FLAG(double, power, 0, "override version 2's muscle_power");
ABSL_FLAG(std::string, out, "",
          "write DIR/SPECIES-vN.genes (one line, comma-separated)");
ABSL_FLAG(bool, json, false, "one JSON object per run instead of a table");

namespace evo::tools {
namespace {

const base::CommandLine& GaitsCommandLine() {
  using base::Flag;
  static const base::CommandLine* line = new base::CommandLine{
      .synopsis = "evo-gaits [flags]\n\n"
                  "Breeds each species under each physics version with a plain "
                  "GA and prints the\nbest genome's gait statistics, one row "
                  "per run.\n\n",
      .flags = {Flag(FLAGS_species, "A,B"), Flag(FLAGS_physics, "1,2"),
                Flag(FLAGS_fitness, "NAME"), Flag(FLAGS_population, "N"),
                Flag(FLAGS_generations, "G"), Flag(FLAGS_seed, "S"),
                Flag(FLAGS_threads, "T"), Flag(FLAGS_strength, "S"),
                Flag(FLAGS_power, "P"), Flag(FLAGS_out, "DIR"),
                Flag(FLAGS_json)},
      .max_positional = 0,
      .epilogue = "Exit codes: 0 ok, 2 bad command line, 1 a run failed.\n",
  };
  return *line;
}

struct Options {
  std::vector<std::string> species = {"walker2d", "morph2d", "morph3d"};
  std::vector<int> physics = {1, 2};
  std::string fitness = "displacement";
  int population = 200;
  int generations = 40;
  uint64_t seed = 1;
  int threads = 2;
  std::optional<double> strength, power;
  std::optional<std::string> out;
  bool json = false;
  bool help = false;
};

absl::StatusOr<Options> ParseArgs(int argc, char** argv) {
  absl::StatusOr<base::ParsedCommandLine> parsed =
      base::Parse(GaitsCommandLine(), argc, argv);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(parsed.status().message(), " (evo-gaits --help)"));
  }
  Options o;
  o.help = parsed->action != base::ParsedCommandLine::Action::kRun;
  o.species = absl::StrSplit(absl::GetFlag(FLAGS_species), ',');
  o.physics.clear();
  for (absl::string_view v : absl::StrSplit(absl::GetFlag(FLAGS_physics), ',')) {
    if (v != "1" && v != "2") {
      return absl::InvalidArgumentError(absl::StrCat(
          "--physics is \"", absl::GetFlag(FLAGS_physics),
          "\"; it must be a comma-separated list of 1 and 2"));
    }
    o.physics.push_back(v == "1" ? 1 : 2);
  }
  o.fitness = absl::GetFlag(FLAGS_fitness);
  if (o.fitness != "displacement" && o.fitness != "upright" &&
      o.fitness != "distance" && o.fitness != "head") {
    return absl::InvalidArgumentError(
        absl::StrCat("--fitness is \"", o.fitness,
                     "\"; it must be displacement, upright, distance or head"));
  }
  o.population = absl::GetFlag(FLAGS_population);
  o.generations = absl::GetFlag(FLAGS_generations);
  o.threads = absl::GetFlag(FLAGS_threads);
  EVO_RETURN_IF_ERROR(base::CheckRange("population", o.population, 4, 100000));
  EVO_RETURN_IF_ERROR(base::CheckRange("generations", o.generations, 0, 10000));
  EVO_RETURN_IF_ERROR(base::CheckRange("threads", o.threads, 1, 64));
  o.seed = absl::GetFlag(FLAGS_seed);
  if (parsed->Given("strength")) o.strength = absl::GetFlag(FLAGS_strength);
  if (parsed->Given("power")) o.power = absl::GetFlag(FLAGS_power);
  if (parsed->Given("out")) o.out = absl::GetFlag(FLAGS_out);
  o.json = absl::GetFlag(FLAGS_json);
  return o;
}

double Fitness(const std::string& name, const sim::Evaluation& e) {
  if (name == "upright") return e.upright_displacement;
  if (name == "distance") return e.distance;
  if (name == "head") return e.head_height;
  return e.displacement;
}

// Evaluates every genome on `threads` threads, each taking a contiguous
// share and running it through EvaluateBatch (lanes where they apply).
std::vector<absl::StatusOr<sim::Evaluation>> EvaluateAll(
    const std::vector<sim::Model>& models, int threads) {
  std::vector<absl::StatusOr<sim::Evaluation>> results(
      models.size(), absl::UnknownError("not run"));
  std::vector<std::thread> pool;
  const size_t share = (models.size() + threads - 1) / threads;
  for (int t = 0; t < threads; ++t) {
    const size_t begin = std::min(models.size(), t * share);
    const size_t end = std::min(models.size(), begin + share);
    pool.emplace_back([&, begin, end] {
      std::vector<const sim::Model*> batch;
      for (size_t i = begin; i < end; ++i) batch.push_back(&models[i]);
      std::vector<absl::StatusOr<sim::Evaluation>> out =
          sim::EvaluateBatch(batch);
      for (size_t i = begin; i < end; ++i) results[i] = std::move(out[i - begin]);
    });
  }
  for (std::thread& t : pool) t.join();
  return results;
}

struct RunResult {
  std::vector<double> genes;
  sim::GaitReport gait;
  double fitness = 0;
};

absl::StatusOr<RunResult> RunGa(const Options& o, const sim::Species& species,
                                const sim::Settings& settings) {
  std::vector<evolution::Offspring> generation = evolution::RandomGeneration(
      species.gene_count, o.population, o.seed);
  const evolution::BreedingSettings breeding;
  std::vector<evolution::Candidate> best_ever;
  RunResult best;
  bool have_best = false;
  for (int g = 0; g <= o.generations; ++g) {
    std::vector<sim::Model> models;
    models.reserve(generation.size());
    for (const evolution::Offspring& child : generation) {
      absl::StatusOr<sim::Phenotype> p = sim::Express(species.name, child.genes);
      if (!p.ok()) return p.status();
      absl::StatusOr<sim::Model> m = sim::Compile(*p, settings);
      if (!m.ok()) return m.status();
      models.push_back(*std::move(m));
    }
    const std::vector<absl::StatusOr<sim::Evaluation>> results =
        EvaluateAll(models, o.threads);
    std::vector<evolution::Candidate> candidates;
    for (size_t i = 0; i < generation.size(); ++i) {
      if (!results[i].ok()) continue;  // a non-finite run breeds nothing
      evolution::Candidate c;
      c.id = static_cast<int64_t>(i);
      c.genes = generation[i].genes;
      c.fitness = Fitness(o.fitness, *results[i]);
      if (!have_best || c.fitness > best.fitness) {
        best.genes = c.genes;
        best.fitness = c.fitness;
        have_best = true;
      }
      candidates.push_back(std::move(c));
    }
    if (g == o.generations) break;
    if (candidates.empty()) {
      generation = evolution::RandomGeneration(species.gene_count,
                                               o.population, o.seed + g + 1);
      continue;
    }
    absl::StatusOr<std::vector<evolution::Offspring>> next =
        evolution::BreedGeneration(candidates, o.population, breeding, o.seed,
                                   g + 1);
    if (!next.ok()) return next.status();
    generation = *std::move(next);
  }
  if (!have_best) return absl::InternalError("every evaluation failed");
  absl::StatusOr<sim::Phenotype> p = sim::Express(species.name, best.genes);
  if (!p.ok()) return p.status();
  absl::StatusOr<sim::Model> m = sim::Compile(*p, settings);
  if (!m.ok()) return m.status();
  absl::StatusOr<sim::GaitReport> gait = sim::AnalyzeGait(*m);
  if (!gait.ok()) return gait.status();
  best.gait = *gait;
  return best;
}

void PrintRow(const Options& o, const std::string& species, int physics,
              const RunResult& r) {
  const sim::GaitReport& g = r.gait;
  const sim::Evaluation& e = g.evaluation;
  if (o.json) {
    std::printf(
        "{\"species\":\"%s\",\"physics_version\":%d,\"fitness\":\"%s\","
        "\"best_fitness\":%.17g,\"displacement\":%.17g,"
        "\"airborne_fraction\":%.17g,\"peak_speed\":%.17g,\"mean_speed\":%.17g,"
        "\"froude\":%.17g,\"head_height\":%.17g,\"standing_height\":%.17g,"
        "\"ground_energy_gain\":%.17g,\"muscle_work\":%.17g,"
        "\"excess_steps\":%lld,\"motor_clock\":%.17g,\"genes\":[%s]}\n",
        species.c_str(), physics, o.fitness.c_str(), r.fitness, e.displacement,
        g.airborne_fraction, g.peak_speed, g.mean_speed, g.froude,
        e.head_height, g.standing_height, g.ground_energy_gain, g.muscle_work,
        static_cast<long long>(g.excess_steps), e.motor_clock,
        absl::StrJoin(r.genes, ",",
                      [](std::string* out, double v) {
                        char b[32];
                        std::snprintf(b, sizeof b, "%.17g", v);
                        out->append(b);
                      })
            .c_str());
    return;
  }
  std::printf(
      "| %-8s | v%d | %8.2f m | %5.1f %% | %5.2f / %5.2f m/s | %6.2f | %5.3f m "
      "| %8.2f J / %8.2f J (%lld steps over) | %4.2f |\n",
      species.c_str(), physics, e.displacement, 100 * g.airborne_fraction,
      g.peak_speed, g.mean_speed, g.froude, e.head_height,
      g.ground_energy_gain, g.muscle_work,
      static_cast<long long>(g.excess_steps), e.motor_clock);
}

absl::Status WriteGenes(const std::string& dir, const std::string& species,
                        int physics, const std::vector<double>& genes) {
  const std::string path = absl::StrCat(dir, "/", species, "-v", physics,
                                        ".genes");
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    return absl::UnavailableError(
        absl::StrCat("cannot write ", path, ": ", std::strerror(errno)));
  }
  for (size_t i = 0; i < genes.size(); ++i)
    std::fprintf(f, "%s%.17g", i == 0 ? "" : ",", genes[i]);
  std::fprintf(f, "\n");
  if (std::fclose(f) != 0) {
    return absl::UnavailableError(absl::StrCat("cannot write ", path));
  }
  return absl::OkStatus();
}

int Main(int argc, char** argv) {
  absl::StatusOr<Options> o = ParseArgs(argc, argv);
  if (!o.ok()) {
    std::fprintf(stderr, "evo-gaits: %s\n",
                 std::string(o.status().message()).c_str());
    return 2;
  }
  if (o->help) {
    std::fputs(base::Usage(GaitsCommandLine()).c_str(), stdout);
    return 0;
  }
  if (!o->json) {
    std::printf("GA: %d genomes, %d generations, fitness %s, seed %llu\n\n",
                o->population, o->generations, o->fitness.c_str(),
                static_cast<unsigned long long>(o->seed));
    std::printf(
        "| species | physics | best displacement | airborne | peak / mean "
        "speed | Froude | head height | ground energy gained / muscles' work "
        "| motor clock |\n|---|---|---|---|---|---|---|---|---|\n");
  }
  for (const std::string& name : o->species) {
    absl::StatusOr<const sim::Species*> species = sim::FindSpecies(name);
    if (!species.ok()) {
      std::fprintf(stderr, "evo-gaits: --species: %s\n",
                   std::string(species.status().message()).c_str());
      return 2;
    }
    for (int physics : o->physics) {
      sim::Settings settings = sim::DefaultSettings(physics);
      if (o->strength) settings.muscle_strength = *o->strength;
      if (o->power) settings.muscle_power = *o->power;
      absl::StatusOr<RunResult> r = RunGa(*o, **species, settings);
      if (!r.ok()) {
        std::fprintf(stderr, "evo-gaits: %s v%d: %s\n", name.c_str(), physics,
                     std::string(r.status().message()).c_str());
        return 1;
      }
      PrintRow(*o, name, physics, *r);
      std::fflush(stdout);
      if (o->out) {
        absl::Status w = WriteGenes(*o->out, name, physics, r->genes);
        if (!w.ok()) {
          std::fprintf(stderr, "evo-gaits: %s\n",
                       std::string(w.message()).c_str());
          return 1;
        }
      }
    }
  }
  return 0;
}

}  // namespace
}  // namespace evo::tools

int main(int argc, char** argv) { return evo::tools::Main(argc, argv); }

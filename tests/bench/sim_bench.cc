// Evaluation throughput of the simulation core: one iteration is one evaluation
// of 10 simulated seconds (the physics version's default settings, 1200 steps),
// single-threaded, so items_per_second is evaluations per second. Each
// benchmark runs under physics version 1 and 2 (suffix /v1, /v2); scripts/bench
// prints v2's rate as a fraction of v1's, measured in the same run (the target:
// at least 0.8, docs/model.md 7).
//
// BM_EvaluateBatch runs each lane path (/avx2: four lanes to a register, where
// the CPU has AVX2; /sse2: two), so scripts/bench can print their ratio from
// one run.
//
// Each benchmark cycles through kGenomeCount fixed genomes drawn from a
// SplitMix64 stream with a fixed seed, so the timings are repeatable but the
// branch predictors cannot learn one figure's contact pattern.
//
//   build/tests/bench/sim_bench --benchmark_min_time=2     (or scripts/bench)
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "benchmark/benchmark.h"
#include "server/sim/body.h"
#include "server/sim/evaluate.h"
#include "server/sim/model.h"
#include "server/sim/path.h"
#include "server/sim/physics2d.h"
#include "server/sim/settings.h"
#include "server/sim/species.h"

namespace evo::sim {
namespace {

constexpr int kGenomeCount = 16;
constexpr uint64_t kSeed = 0x65766f2d62656e63ULL;  // "evo-benc"

// SplitMix64 (Steele, Lea, Flood 2014).
uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// kGenomeCount genomes of `species` with genes uniform in [0, 1); gene 0 is set
// to `gene0` when given (morph species: 1.0 gives the maximum of 12 limbs).
std::vector<std::vector<double>> MakeGenomes(const Species& species,
                                             std::optional<double> gene0) {
  uint64_t state = kSeed;
  std::vector<std::vector<double>> genomes(kGenomeCount);
  for (std::vector<double>& genes : genomes) {
    genes.resize(static_cast<size_t>(species.gene_count));
    for (double& g : genes) {
      g = static_cast<double>(SplitMix64(&state) >> 11) * 0x1p-53;
    }
    if (gene0.has_value()) genes[0] = *gene0;
  }
  return genomes;
}

// Express + Compile; false (with the benchmark marked as failed) on error.
bool CompileGenome(benchmark::State& state, absl::string_view species,
                   const std::vector<double>& genes, int physics,
                   Model* model) {
  absl::StatusOr<Phenotype> phenotype = Express(species, genes);
  absl::StatusOr<Model> compiled =
      phenotype.ok() ? Compile(*phenotype, DefaultSettings(physics))
                     : phenotype.status();
  if (!compiled.ok()) {
    state.SkipWithError(std::string(compiled.status().message()).c_str());
    return false;
  }
  *model = *std::move(compiled);
  return true;
}

bool CheckEvaluation(benchmark::State& state,
                     const absl::StatusOr<Evaluation>& e) {
  if (e.ok()) return true;
  state.SkipWithError(std::string(e.status().message()).c_str());
  return false;
}

// Evaluates pre-compiled models: the cost of the simulation loop alone.
void BM_Evaluate(benchmark::State& state, absl::string_view species_name,
                 std::optional<double> gene0, int physics) {
  absl::StatusOr<const Species*> species = FindSpecies(species_name);
  if (!species.ok()) return state.SkipWithError("unknown species");
  std::vector<Model> models(kGenomeCount);
  const std::vector<std::vector<double>> genomes =
      MakeGenomes(**species, gene0);
  for (int i = 0; i < kGenomeCount; ++i) {
    if (!CompileGenome(state, species_name, genomes[i], physics, &models[i])) {
      return;
    }
  }
  size_t next = 0;
  for (auto _ : state) {
    absl::StatusOr<Evaluation> e = Evaluate(models[next]);
    if (!CheckEvaluation(state, e)) break;
    benchmark::DoNotOptimize(e->trace_hash);
    next = (next + 1) % models.size();
  }
  state.SetItemsProcessed(state.iterations());
}

// The same, including Express and Compile in every iteration.
void BM_ExpressCompileEvaluate(benchmark::State& state,
                               absl::string_view species_name,
                               std::optional<double> gene0, int physics) {
  absl::StatusOr<const Species*> species = FindSpecies(species_name);
  if (!species.ok()) return state.SkipWithError("unknown species");
  const std::vector<std::vector<double>> genomes =
      MakeGenomes(**species, gene0);
  const Settings settings = DefaultSettings(physics);
  size_t next = 0;
  for (auto _ : state) {
    absl::StatusOr<Evaluation> e =
        Evaluate(species_name, genomes[next], settings);
    if (!CheckEvaluation(state, e)) break;
    benchmark::DoNotOptimize(e->trace_hash);
    next = (next + 1) % genomes.size();
  }
  state.SetItemsProcessed(state.iterations());
}

// EvaluateBatch over all kGenomeCount models per iteration (the path evaluation
// workers take); items are evaluations. With follow_path, every model is also
// scored against a drawn path (FOLLOW_PATH): the cost of path_error.
void BM_EvaluateBatch(benchmark::State& state, absl::string_view species_name,
                      std::optional<double> gene0, int physics, LanePath path,
                      bool follow_path = false) {
  if (!SetLanePath(path)) {
    return state.SkipWithError(
        absl::StrCat(LanePathName(path), " is not available on this CPU")
            .c_str());
  }
  absl::StatusOr<const Species*> species = FindSpecies(species_name);
  if (!species.ok()) return state.SkipWithError("unknown species");
  std::vector<Model> models(kGenomeCount);
  const std::vector<std::vector<double>> genomes =
      MakeGenomes(**species, gene0);
  std::vector<const Model*> pointers;
  for (int i = 0; i < kGenomeCount; ++i) {
    if (!CompileGenome(state, species_name, genomes[i], physics, &models[i])) {
      return;
    }
    pointers.push_back(&models[i]);
  }
  if (follow_path) {
    // Two hops (scripts/paths' hop.txt), in the species' dimensions.
    TargetPath hop;
    for (const auto& [x, up] : {std::pair{0.0, 1.0},
                                {1.0, 1.5},
                                {2.0, 1.0},
                                {3.0, 1.5},
                                {4.0, 1.0}}) {
      hop.points.push_back(x);
      if (models[0].dims == 3) hop.points.push_back(0.0);
      hop.points.push_back(up);
    }
    absl::StatusOr<std::shared_ptr<const CompiledPath>> compiled =
        CompiledPath::Compile(hop, models[0].dims);
    if (!compiled.ok()) return state.SkipWithError("the path does not compile");
    for (Model& m : models) m.target_path = *compiled;
  }
  for (auto _ : state) {
    std::vector<absl::StatusOr<Evaluation>> results = EvaluateBatch(pointers);
    if (!CheckEvaluation(state, results.back())) break;
    benchmark::DoNotOptimize(results.back()->trace_hash);
  }
  state.SetItemsProcessed(state.iterations() * kGenomeCount);
}

// BM_EvaluateBatch of one species on each lane path and physics version.
#define EVO_BATCH_BENCHMARKS(name, species, gene0)                          \
  BENCHMARK_CAPTURE(BM_EvaluateBatch, name/avx2/v1, species, gene0, 1,      \
                    LanePath::kAvx2)                                        \
      ->Unit(benchmark::kMicrosecond);                                      \
  BENCHMARK_CAPTURE(BM_EvaluateBatch, name/avx2/v2, species, gene0, 2,      \
                    LanePath::kAvx2)                                        \
      ->Unit(benchmark::kMicrosecond);                                      \
  BENCHMARK_CAPTURE(BM_EvaluateBatch, name/sse2/v1, species, gene0, 1,      \
                    LanePath::kBaseline)                                    \
      ->Unit(benchmark::kMicrosecond);                                      \
  BENCHMARK_CAPTURE(BM_EvaluateBatch, name/sse2/v2, species, gene0, 2,      \
                    LanePath::kBaseline)                                    \
      ->Unit(benchmark::kMicrosecond)
EVO_BATCH_BENCHMARKS(walker2d, "walker2d", std::nullopt);
EVO_BATCH_BENCHMARKS(morph2d_12limbs, "morph2d", 1.0);
// The spatial lanes have one path (SSE2 pairs for their sines and
// arctangents).
// (A space around a slash would be part of the name.)
// clang-format off
BENCHMARK_CAPTURE(BM_EvaluateBatch, morph3d_12limbs/sse2/v1, "morph3d", 1.0, 1,
                  LanePath::kBaseline)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_EvaluateBatch, morph3d_12limbs/sse2/v2, "morph3d", 1.0, 2,
                  LanePath::kBaseline)
    ->Unit(benchmark::kMicrosecond);
// The same with a drawn path to follow: the ratio to the runs above is
// path_error's cost.
BENCHMARK_CAPTURE(BM_EvaluateBatch, walker2d/sse2/v2/follow_path, "walker2d",
                  std::nullopt, 2, LanePath::kBaseline, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_EvaluateBatch, morph3d_12limbs/sse2/v2/follow_path,
                  "morph3d", 1.0, 2, LanePath::kBaseline, true)
    ->Unit(benchmark::kMicrosecond);
// clang-format on
BENCHMARK_CAPTURE(BM_Evaluate, walker2d/v1, "walker2d", std::nullopt, 1)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Evaluate, walker2d/v2, "walker2d", std::nullopt, 2)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Evaluate, morph2d_12limbs/v1, "morph2d", 1.0, 1)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Evaluate, morph2d_12limbs/v2, "morph2d", 1.0, 2)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Evaluate, morph3d_12limbs/v1, "morph3d", 1.0, 1)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Evaluate, morph3d_12limbs/v2, "morph3d", 1.0, 2)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ExpressCompileEvaluate, walker2d/v1, "walker2d", std::nullopt, 1)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ExpressCompileEvaluate, walker2d/v2, "walker2d", std::nullopt, 2)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace evo::sim

BENCHMARK_MAIN();

// Genetic operators and breeding (MODEL.md section 6). Pure and deterministic: every
// random choice comes from a counter-based stream keyed by (population seed,
// generation, child index), so the same seed and settings give the same lineage on
// any thread count, resumed after a crash or not.
//
// Thread-safe: all functions are pure; RandomStream is a value owned by one thread.
#ifndef EVO_SERVER_EVOLUTION_BREEDING_H_
#define EVO_SERVER_EVOLUTION_BREEDING_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace evo::evolution {

// The SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix.
uint64_t Mix64(uint64_t x);

// The stream seed for child `index` of generation `generation` of a population whose
// seed is `population_seed`:
//   Mix64(Mix64(Mix64(population_seed) ^ generation) ^ index)
// (documented in MODEL_CHOICES.md; stored with every genome as its seed).
uint64_t StreamSeed(uint64_t population_seed, uint64_t generation, uint64_t index);

// A SplitMix64 sequence: state += 0x9e3779b97f4a7c15, output Mix64(state).
class RandomStream {
 public:
  explicit RandomStream(uint64_t seed) : state_(seed) {}
  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform integer in [0, n), unbiased (rejection). Precondition: n >= 1.
  uint64_t Below(uint64_t n);
  // Standard normal by Box-Muller, from two Uniform() draws, with the project's own
  // log and sim::SinCos, so it is bit-reproducible everywhere.
  double Gaussian();

 private:
  uint64_t state_;
};

// ln(x) for x > 0 finite, the project's own (libm's differs between versions).
double Log(double x);

enum class CrossoverMode { kUniform = 0, kOnePoint = 1 };
enum class ReproductionMode { kSexual = 0, kAsexual = 1 };
enum class SelectionMode { kTournament = 0, kFitnessProportional = 1 };

struct BreedingSettings {
  double mutation_rate = 0.1;   // per-gene probability, [0, 1]
  double mutation_sigma = 0.1;  // Gaussian sigma, [0, 1]
  CrossoverMode crossover = CrossoverMode::kUniform;
  ReproductionMode reproduction = ReproductionMode::kSexual;
  SelectionMode selection = SelectionMode::kTournament;
  int tournament_size = 3;  // [1, 64]
  int elitism = 2;          // [0, population size]
  // Interactive scoring: score = fitness + vote_weight * points * stddev(fitness).
  double vote_weight = 0.0;  // [0, 100]
  // Breed only from candidates with `picked` set (when any is picked).
  bool picks_only = false;
};

// OK, or INVALID_ARGUMENT naming "breeding.<field>" and its allowed range.
absl::Status ValidateBreedingSettings(const BreedingSettings& settings,
                                      int population_size);

// What made a genome.
enum class Origin {
  kRandom = 0,     // generation 0
  kSubmitted = 1,  // sent by a client
  kMutation = 2,   // asexual child, or the Mutate call
  kCrossover = 3,  // sexual child, or the Crossover call
  kElite = 4,      // copied unchanged into the next generation
  kUser = 5,       // made by a person (issue 4: published, branched)
};

// `count` genes uniform in [0, 1).
std::vector<double> RandomGenes(int count, RandomStream* stream);

// Each gene with probability `rate` gets N(0, sigma) noise, then is clamped to [0, 1].
// Draw order per gene: Uniform() for the coin, then Gaussian() only when it hits.
void Mutate(double rate, double sigma, RandomStream* stream,
            std::vector<double>* genes);

// Uniform: each gene from `a` or `b` with probability 1/2 (one Uniform() per gene).
// One-point: a cut c = Below(n + 1) ... genes [0, c) from a, [c, n) from b.
// Precondition: a.size() == b.size().
std::vector<double> Crossover(const std::vector<double>& a,
                              const std::vector<double>& b, CrossoverMode mode,
                              RandomStream* stream);

// A member of the generation being bred from, in a fixed order (by genome id).
struct Candidate {
  int64_t id = 0;
  std::vector<double> genes;
  double fitness = 0;  // finite
  double points = 0;   // interactive rewards minus penalties
  bool picked = false;
};

struct Offspring {
  std::vector<double> genes;
  Origin origin = Origin::kRandom;
  std::vector<int64_t> parents;  // candidate ids; empty for random
  uint64_t seed = 0;             // the stream seed that made it
};

// Generation 0: child i has genes RandomGenes(gene_count, RandomStream(StreamSeed(
// population_seed, 0, i))), origin kRandom.
std::vector<Offspring> RandomGeneration(int gene_count, int size,
                                        uint64_t population_seed);

// The selection score of each candidate: fitness + weight * points * s, with s the
// population standard deviation of the candidates' fitness.
std::vector<double> SelectionScores(const std::vector<Candidate>& candidates,
                                    double vote_weight);

// Breeds generation `generation` (>= 1) of `size` from the candidates of the one
// before. Children 0 .. elitism-1 are the best-scoring candidates (ties broken by
// lower id), copied with origin kElite; child i >= elitism draws everything from
// RandomStream(StreamSeed(population_seed, generation, i)): parent selection, then
// crossover (sexual) and mutation. INVALID_ARGUMENT if there are no candidates or
// the settings are invalid; FAILED_PRECONDITION if picks_only and none is picked.
absl::StatusOr<std::vector<Offspring>> BreedGeneration(
    const std::vector<Candidate>& candidates, int size,
    const BreedingSettings& settings, uint64_t population_seed,
    int64_t generation);

std::string OriginName(Origin origin);  // "random", "submitted", ...

}  // namespace evo::evolution

#endif  // EVO_SERVER_EVOLUTION_BREEDING_H_

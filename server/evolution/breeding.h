// Genetic operators and breeding (docs/model.md section 6). Pure and deterministic:
// every random choice comes from a counter-based stream keyed by (population
// seed, generation, child index), so the same seed and settings give the same
// lineage on any thread count, resumed after a crash or not. The choices
// made where the shared spec is open are marked Choice in docs/model.md
// section 6; changing one changes every lineage.
//
// Genes are dimensionless doubles in [0, 1]. Nothing here keeps a pointer to
// its arguments; results are returned by value.
//
// Thread-safe: all functions are pure; RandomStream is a value owned by one
// thread. No libm transcendental is used: Log is ours and the cosine is
// sim::SinCos, so every result is bit-identical on every IEEE-754 platform and
// libm version.
#ifndef EVO_SERVER_EVOLUTION_BREEDING_H_
#define EVO_SERVER_EVOLUTION_BREEDING_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::evolution {

// The SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix.
uint64_t Mix64(uint64_t x);

// The stream seed for child `index` of generation `generation` of a population
// whose seed is `population_seed`:
//   Mix64(Mix64(Mix64(population_seed) ^ generation) ^ index)
// (documented in docs/model.md section 6; stored with every genome as its seed).
uint64_t StreamSeed(uint64_t population_seed, uint64_t generation,
                    uint64_t index);

// A SplitMix64 sequence: state += 0x9e3779b97f4a7c15, output Mix64(state).
// Copyable; a copy continues the same sequence independently.
class RandomStream {
 public:
  explicit RandomStream(uint64_t seed) : state_(seed) {}
  // One step of the sequence; every other draw is made of these.
  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits: (NextU64() >> 11) * 2^-53. One draw.
  double Uniform();
  // Uniform integer in [0, n), unbiased, by the classic threshold rejection:
  // draws x = NextU64() until x >= 2^64 mod n, then returns x mod n. At least
  // one draw (also for n == 1); a retry has probability < n / 2^64.
  // Precondition: n >= 1 (Below(0) returns 0 after one draw).
  uint64_t Below(uint64_t n);
  // Standard normal by Box-Muller, from exactly two Uniform() draws u1, u2:
  //   sqrt(-2 Log(1 - u1)) * cos(2 pi u2)
  // with the project's own Log and sim::SinCos, so it is bit-reproducible
  // everywhere. The sine half of the pair is discarded, so every call costs
  // the same two draws.
  double Gaussian();

 private:
  uint64_t state_;
};

// ln(x) for x > 0 finite (subnormals included), the project's own (libm's
// differs between versions); within about 1 ulp of the true value. Log(1) == 0
// exactly. Outside the domain: Log(0) = -inf, Log(+inf) = +inf, Log(x < 0 or
// NaN) = NaN.
double Log(double x);

// Limits of the settings (ValidateBreedingSettings).
inline constexpr int kMaxPopulationSize = 100000;
inline constexpr int kMaxTournamentSize = 64;
inline constexpr double kMaxVoteWeight = 100.0;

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
  // Interactive scoring: score = fitness + vote_weight * points * sd(fitness).
  double vote_weight = 0.0;  // [0, 100]
  // Breed only from candidates with `picked` set (when any is picked).
  bool picks_only = false;
};

// OK, or INVALID_ARGUMENT naming "breeding.<field>" and its allowed range, e.g.
// "breeding.mutation_rate is 1.5; it must be in [0, 1]" (NaN is rejected). The
// population size is checked first: "size is 0; it must be in [1, 100000]".
absl::Status ValidateBreedingSettings(const BreedingSettings& settings,
                                      int population_size);

// What made a genome.
enum class Origin {
  kRandom = 0,      // generation 0
  kSubmitted = 1,   // sent by a client
  kMutation = 2,    // asexual child, or the Mutate call
  kCrossover = 3,   // sexual child, or the Crossover call
  kElite = 4,       // copied unchanged into the next generation
  kUser = 5,        // made by a person (issue 4: published, branched)
  kTransplant = 6,  // a body with another genome's motor program
};

// `count` genes uniform in [0, 1), one Uniform() each, in order; none if
// count <= 0.
std::vector<double> RandomGenes(int count, RandomStream* stream);

// Each gene with probability `rate` gets N(0, sigma) noise, then is clamped to
// [0, 1]. Draw order per gene: Uniform() for the coin (a hit is
// Uniform() < rate), then Gaussian() only when it hits. Only hit genes are
// clamped, so rate 0 changes nothing. `genes` is modified in place; `stream`
// and `genes` must not be null.
void Mutate(double rate, double sigma, RandomStream* stream,
            std::vector<double>* genes);

// Uniform: each gene from `a` when Uniform() < 1/2, else from `b` (one
// Uniform() per gene). One-point: a cut c = Below(n + 1), genes [0, c) from a,
// [c, n) from b, so c = 0 is all b and c = n all a. The child has a.size()
// genes. Precondition: a.size() == b.size() (were b shorter, its missing
// genes would come from a).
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

// One bred child, everything drawn from RandomStream(seed) in this order:
//   sexual:  A = pick(), B = pick(), Crossover(A, B), Mutate; origin
//            kCrossover, parents {A, B};
//   asexual: A = pick(), copy, Mutate; origin kMutation, parents {A}.
// `pick` chooses a parent with draws from the stream it is given.
Offspring BreedOne(const BreedingSettings& settings, uint64_t seed,
                   absl::FunctionRef<const Candidate&(RandomStream*)> pick);

// Generation 0: child i has origin kRandom, no parents, seed
// StreamSeed(population_seed, 0, i) and genes
// RandomGenes(gene_count, RandomStream(seed)). Empty if size <= 0.
std::vector<Offspring> RandomGeneration(int gene_count, int size,
                                        uint64_t population_seed);

// The selection score of each candidate: fitness + weight * points * s, with s
// the population standard deviation of the candidates' fitness (divisor N, two
// passes in candidate order; s = 0 for a single candidate). Empty for no
// candidates.
std::vector<double> SelectionScores(const std::vector<Candidate>& candidates,
                                    double vote_weight);

// Breeds generation `generation` (>= 1) of `size` from the candidates of the
// one before. The pool is every candidate, or with picks_only only the picked
// ones. Children 0 .. e-1, e = min(elitism, pool size), are the best-scoring
// members of the pool (ties broken by lower id), copied with origin kElite and
// parents {id}; child i >= e draws everything from
// RandomStream(StreamSeed(population_seed, generation, i)), so it can be
// computed without the others:
//   sexual:  A = Select(), B = Select() (B may be A), Crossover(A, B), Mutate;
//            origin kCrossover, parents {A, B};
//   asexual: A = Select(), copy, Mutate; origin kMutation, parents {A}.
// Select() is a tournament (tournament_size draws of Below(pool size), with
// replacement; the best score wins, ties to the lower id) or fitness-
// proportional (one Uniform(); weights score - min score, uniform when all
// are equal). Scores are SelectionScores over all candidates. Every child's
// `seed` is StreamSeed(population_seed, generation, i), elites' too.
// INVALID_ARGUMENT if the settings or size are invalid, generation < 1, there
// are no candidates, the gene counts differ, or a fitness, points or score is
// not finite; FAILED_PRECONDITION "no genome is picked" if picks_only and
// none is picked.
absl::StatusOr<std::vector<Offspring>> BreedGeneration(
    const std::vector<Candidate>& candidates, int size,
    const BreedingSettings& settings, uint64_t population_seed,
    int64_t generation);

// "random", "submitted", "mutation", "crossover", "elite", "user",
// "transplant"; "unknown"
// for a value outside the enum.
std::string OriginName(Origin origin);
// The inverse of OriginName; INVALID_ARGUMENT for any other name.
absl::StatusOr<Origin> OriginFromName(absl::string_view name);

}  // namespace evo::evolution

#endif  // EVO_SERVER_EVOLUTION_BREEDING_H_

// A map of gaits (MAP-Elites' archive, docs/model.md 6.9): genomes placed in
// the cells of a grid by two behaviour measures (how far, how high the head,
// ...), and the best of each cell kept, so that a person browses the
// different ways a population found to move instead of one winner.
//
// Pure and deterministic. Thread-safe.
#ifndef EVO_SERVER_EVOLUTION_GAIT_MAP_H_
#define EVO_SERVER_EVOLUTION_GAIT_MAP_H_

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "server/evolution/breeding.h"

namespace evo::evolution {

inline constexpr int kMaxGaitBins = 100;  // per axis
inline constexpr int kDefaultGaitBins = 10;

// One evaluated genome: its id, fitness and its two measures.
struct GaitSample {
  int64_t id = 0;
  double fitness = 0;
  double x = 0, y = 0;
};

// An axis of the grid: `bins` equal bins over [min, max]. A value v falls in
//   bin = clamp(floor((v - min) / (max - min) * bins), 0, bins - 1)
// (bin 0 when max == min), so values beyond the range go to the edge bins.
struct GaitAxis {
  double min = 0, max = 1;
  int bins = kDefaultGaitBins;
  int BinOf(double v) const;
};

// The axis for `values`: min and max as given, else the values' own (0 and 1
// for no values); bins as given (0: kDefaultGaitBins). INVALID_ARGUMENT
// naming `field` for bins outside [1, kMaxGaitBins], a non-finite bound, or
// min > max.
absl::StatusOr<GaitAxis> ResolveGaitAxis(absl::Span<const double> values,
                                         std::optional<double> min,
                                         std::optional<double> max, int bins,
                                         const char* field);

struct GaitCell {
  int x = 0, y = 0;     // bins
  int64_t count = 0;    // genomes in the cell
  int64_t best_id = 0;  // the best: highest fitness, then lowest id
  double best_fitness = 0, best_x = 0, best_y = 0;
};

// The occupied cells, in order of y, then x. Precondition: finite samples.
std::vector<GaitCell> BuildGaitMap(absl::Span<const GaitSample> samples,
                                   const GaitAxis& x, const GaitAxis& y);

// A MAP-Elites generation (docs/model.md 6.9). The candidates (the last
// generation's evaluated members, by id), each with its two measures
// (measures[k] for candidates[k]), are placed in the grid x by y, and the best
// of each occupied cell is an elite (BuildGaitMap). Children 0 .. E-1 are the
// E elites in cell order (y, then x), copied with origin kElite and parents
// {id}. Child E + i, i in [0, size), draws from
// RandomStream(StreamSeed(population_seed, generation, E + i)):
//   sexual:  A = elite Below(E), B = elite Below(E), Crossover(A, B), Mutate;
//            origin kCrossover, parents {A, B};
//   asexual: A = elite Below(E), copy, Mutate; origin kMutation, parents {A}.
// Parents are drawn uniformly from the archive, whatever their fitness, so
// every kind of gait keeps breeding; votes and picks play no part. Every
// child's seed is its stream seed, elites' too. INVALID_ARGUMENT for invalid
// settings or size, generation < 1, no candidates, measures of another length,
// differing gene counts, or a non-finite fitness or measure.
absl::StatusOr<std::vector<Offspring>> BreedMapElites(
    const std::vector<Candidate>& candidates,
    const std::vector<std::pair<double, double>>& measures, const GaitAxis& x,
    const GaitAxis& y, int size, const BreedingSettings& settings,
    uint64_t population_seed, int64_t generation);

}  // namespace evo::evolution

#endif  // EVO_SERVER_EVOLUTION_GAIT_MAP_H_

// Genetic operators: random genes, mutation, crossover, generation 0, origin
// names (docs/model.md section 6, "Operators").
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "server/evolution/breeding.h"

namespace evo::evolution {
namespace {

// Origin names, indexed by the enum's value.
constexpr absl::string_view kOriginNames[] = {
    "random", "submitted", "mutation", "crossover", "elite", "user",
    "transplant",
};
constexpr int kOriginCount = sizeof(kOriginNames) / sizeof(kOriginNames[0]);

}  // namespace

std::vector<double> RandomGenes(int count, RandomStream* stream) {
  std::vector<double> genes;
  if (count <= 0) return genes;
  genes.reserve(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) genes.push_back(stream->Uniform());
  return genes;
}

// For each gene g, in order:
//   if Uniform() < rate:  g = clamp(g + sigma * Gaussian(), 0, 1)
void Mutate(double rate, double sigma, RandomStream* stream,
            std::vector<double>* genes) {
  for (double& gene : *genes) {
    if (!(stream->Uniform() < rate)) continue;
    const double moved = gene + sigma * stream->Gaussian();
    gene = moved < 0.0 ? 0.0 : (moved > 1.0 ? 1.0 : moved);
  }
}

std::vector<double> Crossover(const std::vector<double>& a,
                              const std::vector<double>& b, CrossoverMode mode,
                              RandomStream* stream) {
  const size_t n = a.size();
  std::vector<double> child(a);
  if (mode == CrossoverMode::kOnePoint) {
    // Cut c in [0, n]: genes [0, c) from a, [c, n) from b.
    const size_t cut = static_cast<size_t>(stream->Below(n + 1));
    for (size_t j = cut; j < n && j < b.size(); ++j) child[j] = b[j];
    return child;
  }
  // Uniform: gene j from a when Uniform() < 1/2, else from b.
  for (size_t j = 0; j < n; ++j) {
    const bool from_a = stream->Uniform() < 0.5;
    if (!from_a && j < b.size()) child[j] = b[j];
  }
  return child;
}

std::vector<Offspring> RandomGeneration(int gene_count, int size,
                                        uint64_t population_seed) {
  std::vector<Offspring> children;
  if (size <= 0) return children;
  children.reserve(static_cast<size_t>(size));
  for (int i = 0; i < size; ++i) {
    Offspring child;
    child.seed = StreamSeed(population_seed, 0, static_cast<uint64_t>(i));
    RandomStream stream(child.seed);
    child.genes = RandomGenes(gene_count, &stream);
    child.origin = Origin::kRandom;
    children.push_back(std::move(child));
  }
  return children;
}

std::string OriginName(Origin origin) {
  const int value = static_cast<int>(origin);
  if (value < 0 || value >= kOriginCount) return "unknown";
  return std::string(kOriginNames[value]);
}

absl::StatusOr<Origin> OriginFromName(absl::string_view name) {
  for (int value = 0; value < kOriginCount; ++value) {
    if (kOriginNames[value] == name) return static_cast<Origin>(value);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown origin \"", name,
                   "\"; it must be one of random, submitted, mutation, "
                   "crossover, elite, user"));
}

}  // namespace evo::evolution

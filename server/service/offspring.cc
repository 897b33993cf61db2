#include "server/service/offspring.h"

#include <utility>

namespace evo::service {
namespace {

// `genes` mutated with RandomStream(seed): a mutant child's genes.
std::vector<double> Mutated(std::vector<double> genes,
                            const evolution::BreedingSettings& breeding,
                            uint64_t seed) {
  evolution::RandomStream stream(seed);
  evolution::Mutate(breeding.mutation_rate, breeding.mutation_sigma, &stream,
                    &genes);
  return genes;
}

}  // namespace

std::vector<storage::NewGenome> RandomMembers(int gene_count, int size,
                                              uint64_t seed) {
  std::vector<storage::NewGenome> members;
  for (evolution::Offspring& o :
       evolution::RandomGeneration(gene_count, size, seed)) {
    members.push_back({0,
                       static_cast<int>(members.size()),
                       std::move(o.genes),
                       o.origin,
                       {},
                       o.seed,
                       ""});
  }
  return members;
}

std::vector<storage::NewGenome> BranchMembers(
    const storage::GenomeRecord& source,
    const evolution::BreedingSettings& breeding, int size, uint64_t seed,
    const std::string& creator) {
  std::vector<storage::NewGenome> members;
  members.push_back({0,
                     0,
                     source.genes,
                     evolution::Origin::kElite,
                     {source.id},
                     evolution::StreamSeed(seed, 0, 0),
                     creator});
  for (int i = 1; i < size; ++i) {
    const uint64_t child_seed =
        evolution::StreamSeed(seed, 0, static_cast<uint64_t>(i));
    members.push_back({0,
                       i,
                       Mutated(source.genes, breeding, child_seed),
                       evolution::Origin::kMutation,
                       {source.id},
                       child_seed,
                       creator});
  }
  return members;
}

std::vector<storage::NewGenome> MutantChildren(
    const storage::GenomeRecord& parent,
    const evolution::BreedingSettings& breeding, int count, uint64_t seed,
    const std::string& creator) {
  std::vector<storage::NewGenome> children;
  for (int i = 0; i < count; ++i) {
    const uint64_t child_seed = seed + static_cast<uint64_t>(i);
    children.push_back({0,
                        0,
                        Mutated(parent.genes, breeding, child_seed),
                        evolution::Origin::kMutation,
                        {parent.id},
                        child_seed,
                        creator});
  }
  return children;
}

std::vector<storage::NewGenome> CrossoverChildren(
    const storage::GenomeRecord& first, const storage::GenomeRecord& second,
    const evolution::BreedingSettings& breeding, int count, uint64_t seed,
    const std::string& creator) {
  std::vector<storage::NewGenome> children;
  for (int i = 0; i < count; ++i) {
    evolution::RandomStream stream(seed + static_cast<uint64_t>(i));
    std::vector<double> genes = evolution::Crossover(
        first.genes, second.genes, breeding.crossover, &stream);
    evolution::Mutate(breeding.mutation_rate, breeding.mutation_sigma, &stream,
                      &genes);
    children.push_back({0,
                        0,
                        std::move(genes),
                        evolution::Origin::kCrossover,
                        {first.id, second.id},
                        seed + static_cast<uint64_t>(i),
                        creator});
  }
  return children;
}

}  // namespace evo::service

// The genomes that requests make, as records to store: generation 0 of a new
// population (RandomMembers) or of a branch (BranchMembers), and the children
// of Mutate (MutantChildren) and Crossover (CrossoverChildren). Domain work
// with no gRPC, protobuf or store in it: pure functions of their arguments,
// the seed included, so that the same request makes the same genomes
// (docs/model.md 6.1). The handlers (evo_service*.cc) validate the request,
// check access, call these and store the result. Thread-safe.
#ifndef EVO_SERVER_SERVICE_OFFSPRING_H_
#define EVO_SERVER_SERVICE_OFFSPRING_H_

#include <cstdint>
#include <string>
#include <vector>

#include "server/evolution/breeding.h"
#include "server/storage/store.h"

namespace evo::service {

// Generation 0 of a new population: `size` random genomes of `gene_count`
// genes (evolution::RandomGeneration with `seed`), index i at i.
std::vector<storage::NewGenome> RandomMembers(int gene_count, int size,
                                              uint64_t seed);

// Generation 0 of a branch: the source genome unchanged (index 0, ELITE),
// then size - 1 mutants of it, child i from RandomStream(StreamSeed(seed, 0,
// i)), all with the source as their parent and `creator` as theirs.
std::vector<storage::NewGenome> BranchMembers(
    const storage::GenomeRecord& source,
    const evolution::BreedingSettings& breeding, int size, uint64_t seed,
    const std::string& creator);

// Mutate's `count` children of `parent`: child i's genes are the parent's,
// mutated with RandomStream(seed + i); origin MUTATION, seed seed + i.
std::vector<storage::NewGenome> MutantChildren(
    const storage::GenomeRecord& parent,
    const evolution::BreedingSettings& breeding, int count, uint64_t seed,
    const std::string& creator);

// Crossover's `count` children of `first` and `second` (same gene count):
// child i's genes are breeding.crossover of the two, then mutated, both with
// RandomStream(seed + i); origin CROSSOVER, parents both, seed seed + i.
std::vector<storage::NewGenome> CrossoverChildren(
    const storage::GenomeRecord& first, const storage::GenomeRecord& second,
    const evolution::BreedingSettings& breeding, int count, uint64_t seed,
    const std::string& creator);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_OFFSPRING_H_

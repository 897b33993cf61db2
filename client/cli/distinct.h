// Choosing genomes that look different: `evo population show --svg` draws the
// best of a generation, and a generation's best are often an elite and its
// near-identical mutants, which would fill a grid with one gait twelve times.
#ifndef EVO_CLIENT_CLI_DISTINCT_H_
#define EVO_CLIENT_CLI_DISTINCT_H_

#include <vector>

#include "absl/types/span.h"
#include "evo/v1/evo.pb.h"

namespace evo::cli {

// Two genomes closer than this are near-duplicates: the root mean square of
// their genes' differences (genes in [0, 1]). 0.05 is, for walker2d's 17
// genes, one gene moved by 0.2 or four by 0.1: a mutant of mutation rate 0.1
// and sigma 0.1 usually stays closer.
inline constexpr double kNearDuplicateGenes = 0.05;

// The root mean square difference of two gene vectors; +infinity when their
// lengths differ (different species cannot be duplicates).
double GeneDistance(absl::Span<const double> a, absl::Span<const double> b);

// Indices into `genomes` (taken in order, best first) of at most `count`
// genomes, each at least `min_distance` (GeneDistance) from every one chosen
// before it. *skipped gets how many were passed over as near-duplicates.
std::vector<int> PickDistinct(absl::Span<const v1::Genome> genomes, int count,
                              double min_distance, int* skipped);

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_DISTINCT_H_

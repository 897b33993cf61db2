#include "client/cli/distinct.h"

#include <cmath>
#include <limits>

namespace evo::cli {

double GeneDistance(absl::Span<const double> a, absl::Span<const double> b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  if (a.empty()) return 0.0;
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum / static_cast<double>(a.size()));
}

std::vector<int> PickDistinct(absl::Span<const v1::Genome> genomes, int count,
                              double min_distance, int* skipped) {
  std::vector<int> chosen;
  *skipped = 0;
  for (int i = 0; i < static_cast<int>(genomes.size()) &&
                  static_cast<int>(chosen.size()) < count;
       ++i) {
    const auto& genes = genomes[static_cast<size_t>(i)].genes();
    bool distinct = true;
    for (int j : chosen) {
      const auto& other = genomes[static_cast<size_t>(j)].genes();
      if (GeneDistance(absl::MakeConstSpan(genes.data(), genes.size()),
                       absl::MakeConstSpan(other.data(), other.size())) <
          min_distance) {
        distinct = false;
        break;
      }
    }
    if (distinct) {
      chosen.push_back(i);
    } else {
      ++*skipped;
    }
  }
  return chosen;
}

}  // namespace evo::cli

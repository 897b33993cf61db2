#include "server/sim/series.h"

#include <algorithm>
#include <cmath>

namespace evo::sim {

int DecodeInt(double g, int k) {
  return std::min(k - 1, static_cast<int>(std::floor(k * g)));
}

std::vector<double> GenerateSeries(const SeriesGenes& genes, int n) {
  const int period = 1 + DecodeInt(genes.size, 8);
  const int start = DecodeInt(genes.start, period);
  const int step = DecodeInt(genes.step, period);
  std::vector<double> values(static_cast<size_t>(std::max(n, 0)));
  int number = start;
  for (int j = 0; j < n; ++j) {
    number = (number + step) % period;  // Same as (start + j*step) mod period.
    const double fraction = static_cast<double>(number) / period;
    values[static_cast<size_t>(j)] =
        genes.low + fraction * (genes.high - genes.low);
  }
  return values;
}

std::vector<double> GenerateSeries(const double* first, int n) {
  return GenerateSeries(
      SeriesGenes{first[0], first[1], first[2], first[3], first[4]}, n);
}

}  // namespace evo::sim

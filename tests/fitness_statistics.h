// Reference values of GenerationStats' fitness statistics, computed the plain
// way, for the storage and service tests to check the server against.
#ifndef EVO_TESTS_FITNESS_STATISTICS_H_
#define EVO_TESTS_FITNESS_STATISTICS_H_

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace evo::testing {

// numpy.quantile(x, p) with its default method ("linear"): h = (n - 1) p,
// between x[floor(h)] and x[ceil(h)] of x sorted. x must not be empty.
inline double NumpyQuantile(std::vector<double> x, double p) {
  std::sort(x.begin(), x.end());
  const double h = static_cast<double>(x.size() - 1) * p;
  const size_t below = static_cast<size_t>(std::floor(h));
  const size_t above = static_cast<size_t>(std::ceil(h));
  return x[below] + (h - std::floor(h)) * (x[above] - x[below]);
}

// The mean as the server defines it: the sum added in ascending order, / n.
inline double AscendingMean(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  double sum = 0;
  for (double v : x) sum += v;
  return sum / static_cast<double>(x.size());
}

}  // namespace evo::testing

#endif  // EVO_TESTS_FITNESS_STATISTICS_H_

// The periodic series generator of docs/model.md section 1: five genes plus a count
// n give n values, so one fixed-length genome drives a body with any number of
// joints.
#ifndef EVO_SERVER_SIM_SERIES_H_
#define EVO_SERVER_SIM_SERIES_H_

#include <vector>

namespace evo::sim {

// Decodes gene g in [0, 1] to an integer in 0..k-1: min(k - 1, floor(k * g)).
// Precondition: k >= 1 and g in [0, 1].
int DecodeInt(double g, int k);

// The five genes of one series, in genome order.
struct SeriesGenes {
  double size = 0;   // 1 + DecodeInt(size, 8): the period, 1..8.
  double start = 0;  // DecodeInt(start, period): the first counter value.
  double step = 0;  // DecodeInt(step, period): the counter increment per joint.
  double low = 0;   // The value at counter 0 (mod period).
  double high = 0;  // The value the series approaches at counter period - 1;
                    // never reached.
};

// Returns the normalised values v[1..n] (index 0 of the result is v[1]):
//   number = start; for j in 1..n: number += step;
//   v[j] = low + ((number mod period) / period) * (high - low).
// Each value lies in [min(low, high), max(low, high)]. Precondition: n >= 0,
// genes in [0, 1] (validated by the caller).
std::vector<double> GenerateSeries(const SeriesGenes& genes, int n);

// The same, from five consecutive genes starting at `first`.
std::vector<double> GenerateSeries(const double* first, int n);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SERIES_H_

// Rounding numbers to a resolution so that they print short: the compact
// display traces of GetTrace (GetTraceRequest.position_resolution).
//
// Rounding x to a multiple of r as std::round(x / r) * r leaves binary noise
// (36 * 0.001 is 0.036000000000000004). Instead, for a
// resolution that is the double nearest to a decimal r = m * 10^-d (d <= 15:
// 0.001, 0.005, 0.25), the result is (k * m) / 10^d with k = round(x / r):
// an exact integer divided by an exact power of ten, one correctly rounded
// division, so it is the double nearest to the decimal k * m * 10^-d and
// prints as that decimal (shortest round-trip formatting, up to 15
// significant digits). Any other resolution gives k * r.
#ifndef EVO_SERVER_SERVICE_ROUNDING_H_
#define EVO_SERVER_SERVICE_ROUNDING_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::service {

class Rounding {
 public:
  // INVALID_ARGUMENT "FIELD is R; it must be in (0, 1]" unless
  // 0 < resolution <= 1 (NaN included).
  static absl::StatusOr<Rounding> Make(double resolution,
                                       absl::string_view field);

  // The multiple of the resolution nearest to x (a finite double), +0 for
  // zero. x whose quotient by the resolution is 2^53 or more (already coarser
  // than it) and non-finite x come back unchanged.
  double operator()(double x) const;

 private:
  Rounding(double resolution, double units, double scale)
      : resolution_(resolution), units_(units), scale_(scale) {}

  double resolution_;
  double units_;  // m: resolution == m / scale; 0 when not a decimal
  double scale_;  // 10^d
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_ROUNDING_H_

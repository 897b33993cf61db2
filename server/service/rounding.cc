#include "server/service/rounding.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace evo::service {
namespace {

constexpr int kMaxDecimals = 15;
constexpr double kExactIntegers = 9007199254740992.0;  // 2^53

}  // namespace

absl::StatusOr<Rounding> Rounding::Make(double resolution,
                                        absl::string_view field) {
  if (!(resolution > 0 && resolution <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, " is ", resolution, "; it must be in (0, 1]"));
  }
  // The fewest decimals d whose m / 10^d (m whole) is the resolution.
  double scale = 1;  // 10^d, exact for d <= 22
  for (int d = 0; d <= kMaxDecimals; ++d, scale *= 10) {
    const double units = std::round(resolution * scale);
    if (units >= 1 && units / scale == resolution) {
      return Rounding(resolution, units, scale);
    }
  }
  return Rounding(resolution, 0, 1);
}

double Rounding::operator()(double x) const {
  const double k = std::round(x / resolution_);
  if (!(std::abs(k) * (units_ > 0 ? units_ : 1) < kExactIntegers)) return x;
  // + 0.0 turns -0 (a small negative x) into +0.
  if (units_ == 0) return k * resolution_ + 0.0;
  return (k * units_) / scale_ + 0.0;
}

}  // namespace evo::service

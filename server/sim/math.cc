#include "server/sim/math.h"

#include <cstdint>

namespace evo::sim {
namespace {

// atan(z) for |z| <= tan(pi/16) ~ 0.199 by its Taylor series through z^23: the
// first omitted term, z^25 / 25, is below 1e-19.
inline double AtanKernel(double z) {
  const double z2 = z * z;
  double p = -1.0 / 23.0;
  p = 1.0 / 21.0 + z2 * p;
  p = -1.0 / 19.0 + z2 * p;
  p = 1.0 / 17.0 + z2 * p;
  p = -1.0 / 15.0 + z2 * p;
  p = 1.0 / 13.0 + z2 * p;
  p = -1.0 / 11.0 + z2 * p;
  p = 1.0 / 9.0 + z2 * p;
  p = -1.0 / 7.0 + z2 * p;
  p = 1.0 / 5.0 + z2 * p;
  p = -1.0 / 3.0 + z2 * p;
  return z + z * z2 * p;
}

// atan(t) for t in [0, 1].
inline double AtanUnit(double t) {
  constexpr double kTanPiOver8 = 0.41421356237309503;  // sqrt(2) - 1
  double base = 0.0;
  double z = t;
  if (t > kTanPiOver8) {
    // atan(t) = pi/4 + atan((t - 1) / (t + 1)), and |(t - 1)/(t + 1)| <=
    // tan(pi/8).
    base = kPi / 4.0;
    z = (t - 1.0) / (t + 1.0);
  }
  // Half-angle: atan(z) = 2 atan(z / (1 + sqrt(1 + z^2))), |z| <= tan(pi/16)
  // after.
  const double half = z / (1.0 + Sqrt(1.0 + z * z));
  return base + 2.0 * AtanKernel(half);
}

}  // namespace

double Atan2(double y, double x) {
  const double ax = std::fabs(x);
  const double ay = std::fabs(y);
  if (ax == 0.0 && ay == 0.0) return 0.0;
  double a;
  if (ay <= ax) {
    a = AtanUnit(ay / ax);
  } else {
    a = kPi / 2.0 - AtanUnit(ax / ay);
  }
  if (x < 0.0) a = kPi - a;
  return y < 0.0 ? -a : a;
}

}  // namespace evo::sim

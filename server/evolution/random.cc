// The counter-based random streams of breeding and the project's own logarithm
// (docs/model.md section 6, "Randomness").
#include <cmath>
#include <cstdint>
#include <limits>

#include "server/evolution/breeding.h"
#include "server/sim/math.h"

namespace evo::evolution {
namespace {

// SplitMix64's increment: 2^64 / phi, odd.
constexpr uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;

// ln 2 = kLn2Hi + kLn2Lo. kLn2Hi has 32 significant bits (fdlibm's split), so
// e * kLn2Hi is exact for every binary exponent |e| <= 1075 of a double.
constexpr double kLn2Hi = 0x1.62e42feep-1;
constexpr double kLn2Lo = 0x1.a39ef35793c76p-33;

// 2 / (2k + 1), the coefficients of
//   ln(1 + f) = 2 atanh(s) = 2 s + 2 s^3 / 3 + 2 s^5 / 5 + ...,  s = f / (2 +
//   f).
// Exact rationals (rounded once), not a minimax fit.
constexpr double kL1 = 2.0 / 3.0;
constexpr double kL2 = 2.0 / 5.0;
constexpr double kL3 = 2.0 / 7.0;
constexpr double kL4 = 2.0 / 9.0;
constexpr double kL5 = 2.0 / 11.0;
constexpr double kL6 = 2.0 / 13.0;
constexpr double kL7 = 2.0 / 15.0;
constexpr double kL8 = 2.0 / 17.0;
constexpr double kL9 = 2.0 / 19.0;
constexpr double kL10 = 2.0 / 21.0;

// R(z) = sum_{k=1..10} 2 z^k / (2k + 1), z = s^2, by Horner's rule. With
// m in [sqrt(1/2), sqrt(2)), |s| <= 3 - 2 sqrt(2) ~ 0.1716 and z <= 0.0295, so
// the first omitted term, relative to 2s, is z^11 / 23 < 1e-18.
double LogTail(double z) {
  double p = kL10;
  p = kL9 + z * p;
  p = kL8 + z * p;
  p = kL7 + z * p;
  p = kL6 + z * p;
  p = kL5 + z * p;
  p = kL4 + z * p;
  p = kL3 + z * p;
  p = kL2 + z * p;
  p = kL1 + z * p;
  return z * p;
}

}  // namespace

// z = x; z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9;
// z = (z ^ (z >> 27)) * 0x94d049bb133111eb; return z ^ (z >> 31).
uint64_t Mix64(uint64_t x) {
  uint64_t z = x;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

uint64_t StreamSeed(uint64_t population_seed, uint64_t generation,
                    uint64_t index) {
  return Mix64(Mix64(Mix64(population_seed) ^ generation) ^ index);
}

uint64_t RandomStream::NextU64() {
  state_ += kGoldenGamma;
  return Mix64(state_);
}

// The top 53 bits as an integer k in [0, 2^53), times 2^-53: exact, < 1.
double RandomStream::Uniform() {
  return static_cast<double>(NextU64() >> 11) * 0x1p-53;
}

// 2^64 = q n + t with t = 2^64 mod n = (2^64 - n) mod n, computed in uint64 as
// (-n) % n. The accepted draws [t, 2^64) number q n, a whole multiple of n, so
// x mod n is exactly uniform on them.
uint64_t RandomStream::Below(uint64_t n) {
  if (n == 0) {
    NextU64();
    return 0;
  }
  const uint64_t threshold = (0 - n) % n;
  for (;;) {
    const uint64_t x = NextU64();
    if (x >= threshold) return x % n;
  }
}

// u1 = 1 - Uniform() is in (0, 1], so Log(u1) is finite and <= 0.
//   g = sqrt(-2 ln u1) cos(2 pi u2)
double RandomStream::Gaussian() {
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  const double radius = sim::Sqrt(-2.0 * Log(u1));
  return radius * sim::SinCos(sim::kTwoPi * u2).cos;
}

// x = m 2^e exactly (std::frexp), moved so that m is in [sqrt(1/2), sqrt(2)).
// With f = m - 1 (exact, Sterbenz), s = f / (2 + f) and hfsq = f^2 / 2,
//   ln(1 + f) = 2s + s R(s^2) = f - (hfsq - s (hfsq + R))
// (because 2s = f - s f and s f = hfsq (1 - s)), so the large term f is exact
// and only the small correction is rounded (fdlibm's arrangement). Then
//   ln x = e kLn2Hi + (ln(1 + f) + e kLn2Lo).
double Log(double x) {
  if (!(x > 0)) {
    return x == 0 ? -std::numeric_limits<double>::infinity()
                  : std::numeric_limits<double>::quiet_NaN();
  }
  if (std::isinf(x)) return x;
  int e = 0;
  double m = std::frexp(x, &e);    // m in [1/2, 1)
  if (m < 0x1.6a09e667f3bcdp-1) {  // sqrt(1/2), rounded to nearest
    m *= 2.0;
    --e;
  }
  const double f = m - 1.0;
  const double s = f / (2.0 + f);
  const double hfsq = 0.5 * f * f;
  const double r = LogTail(s * s);
  const double dk = static_cast<double>(e);
  return dk * kLn2Hi - ((hfsq - (s * (hfsq + r) + dk * kLn2Lo)) - f);
}

}  // namespace evo::evolution

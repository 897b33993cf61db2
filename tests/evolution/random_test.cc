// Mix64, StreamSeed, RandomStream and Log: reference values, ranges, statistics
// and bit-reproducibility. The golden values pin every lineage: a change here
// is a deliberate, lineage-breaking change (docs/model.md section 6).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <vector>

#include "gtest/gtest.h"
#include "server/evolution/breeding.h"
#include "server/sim/math.h"

namespace evo::evolution {
namespace {

TEST(Mix64Test, GoldenValues) {
  EXPECT_EQ(Mix64(0), 0u);  // the finaliser fixes 0
  EXPECT_EQ(Mix64(1), 0x5692161d100b05e5ULL);
  EXPECT_EQ(Mix64(2), 0xdbd238973a2b148aULL);
  EXPECT_EQ(Mix64(12345), 0xf36cf1164265dd51ULL);
  EXPECT_EQ(Mix64(0xffffffffffffffffULL), 0xb4d055fcf2cbbd7bULL);
  // SplitMix64's first output for seed 0 is Mix64 of the golden gamma.
  EXPECT_EQ(Mix64(0x9e3779b97f4a7c15ULL), 0xe220a8397b1dcdafULL);
}

TEST(StreamSeedTest, GoldenValuesAndDefinition) {
  EXPECT_EQ(StreamSeed(0, 0, 0), 0u);
  EXPECT_EQ(StreamSeed(1, 0, 0), 0x71cac37448049ce4ULL);
  EXPECT_EQ(StreamSeed(42, 1, 0), 0x2da7a738f2b89a82ULL);
  EXPECT_EQ(StreamSeed(42, 1, 1), 0x393d90379b9cbcd3ULL);
  EXPECT_EQ(StreamSeed(42, 7, 99), 0x358faf2950153f5aULL);
  EXPECT_EQ(StreamSeed(~0ULL, ~0ULL, ~0ULL), 0x757235cae19895dbULL);
  for (uint64_t s : {3ULL, 77ULL, 1ULL << 40}) {
    EXPECT_EQ(StreamSeed(s, 5, 9), Mix64(Mix64(Mix64(s) ^ 5) ^ 9));
  }
}

TEST(StreamSeedTest, DistinctOverSeedsGenerationsAndIndices) {
  std::set<uint64_t> seen;
  for (uint64_t s = 0; s < 4; ++s) {
    for (uint64_t g = 0; g < 50; ++g) {
      for (uint64_t i = 0; i < 100; ++i) seen.insert(StreamSeed(s, g, i));
    }
  }
  EXPECT_EQ(seen.size(), 4u * 50u * 100u);
}

TEST(RandomStreamTest, SplitMix64ReferenceOutputs) {
  RandomStream r(0);
  EXPECT_EQ(r.NextU64(), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(r.NextU64(), 0x6e789e6aa1b965f4ULL);
  EXPECT_EQ(r.NextU64(), 0x06c45d188009454fULL);
  EXPECT_EQ(r.NextU64(), 0xf88bb8a8724c81ecULL);
  EXPECT_EQ(r.NextU64(), 0x1b39896a51a8749bULL);
}

TEST(RandomStreamTest, StateIsTheSeedPlusKGamma) {
  RandomStream r(1234);
  for (uint64_t k = 1; k <= 10; ++k) {
    EXPECT_EQ(r.NextU64(), Mix64(1234 + k * 0x9e3779b97f4a7c15ULL));
  }
}

TEST(RandomStreamTest, UniformIsTheTop53BitsAndInRange) {
  RandomStream a(7), b(7);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(a.Uniform(), static_cast<double>(b.NextU64() >> 11) * 0x1p-53);
  }
  RandomStream r(99);
  double lo = 1, hi = 0, sum = 0;
  constexpr int kDraws = 200000;
  for (int i = 0; i < kDraws; ++i) {
    const double u = r.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  EXPECT_LT(lo, 1e-4);
  EXPECT_GT(hi, 1 - 1e-4);
  EXPECT_NEAR(sum / kDraws, 0.5, 0.005);
  // Golden: the first uniforms of seed 7.
  RandomStream g(7);
  EXPECT_EQ(g.Uniform(), 0x1.8f2f879164c82p-2);
  EXPECT_EQ(g.Uniform(), 0x1.130f35fd0f18p-6);
  EXPECT_EQ(g.Uniform(), 0x1.cd30810175625p-1);
}

TEST(RandomStreamTest, BelowOneIsZeroAndTakesOneDraw) {
  RandomStream r(5), shadow(5);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(r.Below(1), 0u);
    shadow.NextU64();
  }
  EXPECT_EQ(r.NextU64(), shadow.NextU64());
}

TEST(RandomStreamTest, BelowIsInRangeAndEvenlySpread) {
  RandomStream r(2024);
  constexpr int kN = 6, kDraws = 600000;
  int counts[kN] = {};
  for (int i = 0; i < kDraws; ++i) {
    const uint64_t v = r.Below(kN);
    ASSERT_LT(v, static_cast<uint64_t>(kN));
    ++counts[v];
  }
  // Each count has sd sqrt(600000 * 1/6 * 5/6) ~ 289; 1% of 100000 is 3.5 sd.
  for (int c : counts) EXPECT_NEAR(c, kDraws / kN, 1000);
  for (uint64_t n : {2ULL, 3ULL, 1000ULL, 1ULL << 33, (1ULL << 63) + 1}) {
    for (int i = 0; i < 1000; ++i) ASSERT_LT(r.Below(n), n);
  }
}

// n = 3 * 2^62: plain x mod n would give [0, 2^62) probability 1/2 instead of
// 1/3, and half of all draws are rejected by the threshold 2^64 mod n = 2^62.
TEST(RandomStreamTest, BelowRejectsTheBiasedRange) {
  const uint64_t n = 3ULL << 62;
  RandomStream r(11);
  constexpr int kDraws = 30000;
  int low = 0;
  for (int i = 0; i < kDraws; ++i) {
    const uint64_t v = r.Below(n);
    ASSERT_LT(v, n);
    if (v < (1ULL << 62)) ++low;
  }
  EXPECT_NEAR(static_cast<double>(low) / kDraws, 1.0 / 3.0, 0.015);
  // The threshold rule itself: the value is the first accepted draw mod n.
  RandomStream a(12), b(12);
  for (int i = 0; i < 200; ++i) {
    uint64_t x = b.NextU64();
    while (x < (1ULL << 62)) x = b.NextU64();
    EXPECT_EQ(a.Below(n), x % n);
  }
}

TEST(RandomStreamTest, GaussianIsBoxMullerFromTwoUniforms) {
  RandomStream a(31), b(31);
  for (int i = 0; i < 1000; ++i) {
    const double u1 = 1.0 - b.Uniform();
    const double u2 = b.Uniform();
    const double expected =
        sim::Sqrt(-2.0 * Log(u1)) * sim::Cos(sim::kTwoPi * u2);
    EXPECT_EQ(a.Gaussian(), expected);
  }
  EXPECT_EQ(a.NextU64(), b.NextU64());  // exactly two draws per call
}

TEST(RandomStreamTest, GaussianMomentsAndGoldenValues) {
  RandomStream r(77);
  constexpr int kDraws = 100000;
  double sum = 0, squares = 0;
  int beyond3 = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double g = r.Gaussian();
    ASSERT_TRUE(std::isfinite(g));
    sum += g;
    squares += g * g;
    if (std::fabs(g) > 3) ++beyond3;
  }
  const double mean = sum / kDraws;
  const double sd = std::sqrt(squares / kDraws - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(sd, 1.0, 0.01);
  // P(|g| > 3) = 0.0027: 270 expected, sd ~16.
  EXPECT_NEAR(beyond3, 270, 80);
  RandomStream g(2024);
  EXPECT_EQ(g.Gaussian(), 1.1437693448171831);
  EXPECT_EQ(g.Gaussian(), 0.62756649344172666);
  EXPECT_EQ(g.Gaussian(), -1.7830448963731438);
  EXPECT_EQ(g.Gaussian(), -0.44595139366568293);
}

TEST(RandomStreamTest, CopiesAndEqualSeedsRepeat) {
  RandomStream a(555);
  a.NextU64();
  RandomStream b = a;
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.Gaussian(), b.Gaussian());
  RandomStream c(556);
  RandomStream d(555);
  d.NextU64();
  EXPECT_NE(c.NextU64(), d.NextU64());
}

double RelativeError(double ours, double reference) {
  if (reference == 0) return std::fabs(ours);
  return std::fabs(ours - reference) / std::fabs(reference);
}

TEST(LogTest, MatchesLibmOverTheWholeRange) {
  double worst = 0;
  RandomStream r(3);
  for (int e = -1074; e <= 1023; ++e) {
    for (int k = 0; k < 20; ++k) {
      const double x = std::ldexp(1.0 + r.Uniform(), e);
      if (x == 0 || std::isinf(x)) continue;
      worst = std::max(worst, RelativeError(Log(x), std::log(x)));
    }
  }
  EXPECT_LT(worst, 1e-15);
  for (double x : {std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::min(),
                   std::numeric_limits<double>::max(), 0x1p-53, 0.5, 2.0,
                   std::sqrt(0.5), std::sqrt(2.0), 10.0, 1e-300, 1e300}) {
    EXPECT_LT(RelativeError(Log(x), std::log(x)), 1e-15) << x;
  }
}

// Near 1 the result is small, so relative accuracy is the hard part.
TEST(LogTest, AccurateNearOne) {
  double worst = 0;
  for (int i = -200000; i <= 200000; ++i) {
    if (i == 0) continue;
    const double x = 1.0 + i * 1.7e-6;
    worst = std::max(worst, RelativeError(Log(x), std::log(x)));
  }
  for (int k = 1; k <= 52; ++k) {
    for (double x :
         {1.0 + std::ldexp(1.0, -k), 1.0 - std::ldexp(1.0, -k - 1)}) {
      worst = std::max(worst, RelativeError(Log(x), std::log(x)));
    }
  }
  EXPECT_LT(worst, 1e-15);
}

TEST(LogTest, ExactValuesAndDomainEdges) {
  EXPECT_EQ(Log(1.0), 0.0);
  EXPECT_EQ(Log(0.0), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(Log(std::numeric_limits<double>::infinity()),
            std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(Log(-1.0)));
  EXPECT_TRUE(std::isnan(Log(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_NEAR(Log(2.0), 0.6931471805599453, 1e-16);
  EXPECT_NEAR(Log(0x1p-53), -53 * 0.6931471805599453, 1e-13);
  // Monotone on a fine grid.
  double previous = Log(0.25);
  for (int i = 1; i <= 100000; ++i) {
    const double now = Log(0.25 + i * 1e-5);
    ASSERT_GE(now, previous) << i;
    previous = now;
  }
}

}  // namespace
}  // namespace evo::evolution

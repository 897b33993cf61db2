#include "server/sim/series.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::sim {
namespace {

using ::testing::DoubleEq;
using ::testing::ElementsAre;

TEST(DecodeIntTest, FloorsAndCapsAtTheTop) {
  EXPECT_EQ(DecodeInt(0.0, 8), 0);
  EXPECT_EQ(DecodeInt(0.124, 8), 0);
  EXPECT_EQ(DecodeInt(0.125, 8), 1);
  EXPECT_EQ(DecodeInt(0.999, 8), 7);
  EXPECT_EQ(DecodeInt(1.0, 8), 7);  // min(k - 1, floor(k g)): 1.0 is not k.
  EXPECT_EQ(DecodeInt(1.0, 1), 0);
  EXPECT_EQ(DecodeInt(1.0, 11), 10);
}

// Step 0: every joint gets the same value, low + (start / size)(high - low).
TEST(SeriesTest, StepZeroIsSynchrony) {
  // size = 1 + int(0.5, 8) = 5; start = int(0.4, 5) = 2; step = int(0.1, 5) =
  // 0.
  const auto v = GenerateSeries(SeriesGenes{0.5, 0.4, 0.1, 0.25, 0.75}, 4);
  // 0.25 + (2/5) * 0.5 = 0.45
  EXPECT_THAT(v, ElementsAre(DoubleEq(0.45), DoubleEq(0.45), DoubleEq(0.45),
                             DoubleEq(0.45)));
}

// Step 1 over period 8: a travelling wave that wraps; the first joint is start
// + step.
TEST(SeriesTest, StepOneIsAWave) {
  // size = 1 + int(0.99, 8) = 8; start = int(0.0, 8) = 0; step = int(0.13, 8)
  // = 1.
  const auto v = GenerateSeries(SeriesGenes{0.99, 0.0, 0.13, 0.0, 1.0}, 10);
  EXPECT_THAT(v, ElementsAre(0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 0.0,
                             0.125, 0.25));
}

// Period 2, step 1: alternation.
TEST(SeriesTest, PeriodTwoStepOneAlternates) {
  // size = 1 + int(0.125, 8) = 2; start = int(0.0, 2) = 0; step = int(0.5, 2)
  // = 1.
  const auto v = GenerateSeries(SeriesGenes{0.125, 0.0, 0.5, 0.2, 0.6}, 5);
  EXPECT_THAT(v, ElementsAre(DoubleEq(0.4), DoubleEq(0.2), DoubleEq(0.4),
                             DoubleEq(0.2), DoubleEq(0.4)));
}

// Period 5, step 2, start 3: an irregular polyrhythm 0, 2, 4, 1, 3, 0, ...
TEST(SeriesTest, LargerStepsGivePolyrhythms) {
  // size = 1 + int(0.5, 8) = 5; start = int(0.7, 5) = 3; step = int(0.5, 5)
  // = 2.
  const auto v = GenerateSeries(SeriesGenes{0.5, 0.7, 0.5, 0.0, 1.0}, 6);
  EXPECT_THAT(v, ElementsAre(0.0, 0.4, 0.8, 0.2, 0.6, 0.0));
}

TEST(SeriesTest, SizeOneIsAlwaysLow) {
  const auto v = GenerateSeries(SeriesGenes{0.0, 0.9, 0.9, 0.3, 0.8}, 3);
  EXPECT_THAT(v, ElementsAre(0.3, 0.3, 0.3));
}

// high < low runs the series downwards; high itself is never reached.
TEST(SeriesTest, HighBelowLowRunsDownwards) {
  // size = 1 + int(0.4, 8) = 4; start = 0; step = int(0.3, 4) = 1.
  const auto v = GenerateSeries(SeriesGenes{0.4, 0.0, 0.3, 0.9, 0.1}, 4);
  EXPECT_THAT(v, ElementsAre(DoubleEq(0.7), DoubleEq(0.5), DoubleEq(0.3),
                             DoubleEq(0.9)));
  for (double x : v) EXPECT_GT(x, 0.1);
}

TEST(SeriesTest, CountZeroIsEmptyAndTheTopGeneIsAllowed) {
  EXPECT_TRUE(GenerateSeries(SeriesGenes{1, 1, 1, 1, 1}, 0).empty());
  // size = 8 (int(1.0, 8) = 7), start = 7, step = 7: 14 mod 8 = 6, 13 mod 8
  // = 5.
  const auto v = GenerateSeries(SeriesGenes{1, 1, 1, 0, 1}, 2);
  EXPECT_THAT(v, ElementsAre(0.75, 0.625));
}

TEST(SeriesTest, FiveGenePointerFormMatches) {
  const double genes[] = {0.99, 0.0, 0.13, 0.0, 1.0};
  EXPECT_EQ(GenerateSeries(genes, 7),
            GenerateSeries(SeriesGenes{0.99, 0.0, 0.13, 0.0, 1.0}, 7));
}

}  // namespace
}  // namespace evo::sim

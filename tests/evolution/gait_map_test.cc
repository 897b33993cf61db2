#include "server/evolution/gait_map.h"

#include <cmath>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::evolution {
namespace {

using ::testing::HasSubstr;

TEST(GaitAxisTest, BinsAreEqualAndTheEdgesCatchTheRest) {
  const GaitAxis axis{0.0, 2.0, 4};
  EXPECT_EQ(axis.BinOf(0.0), 0);
  EXPECT_EQ(axis.BinOf(0.49), 0);
  EXPECT_EQ(axis.BinOf(0.5), 1);
  EXPECT_EQ(axis.BinOf(1.99), 3);
  EXPECT_EQ(axis.BinOf(2.0), 3);   // the top value is in the last bin
  EXPECT_EQ(axis.BinOf(-5.0), 0);  // below: the first
  EXPECT_EQ(axis.BinOf(50.0), 3);  // above: the last
  EXPECT_EQ(axis.BinOf(NAN), 0);
  EXPECT_EQ((GaitAxis{1.0, 1.0, 5}).BinOf(1.0), 0);
}

TEST(GaitAxisTest, ResolvesFromTheDataUnlessGiven) {
  const std::vector<double> values = {0.5, -1.25, 3.0};
  GaitAxis a = *ResolveGaitAxis(values, std::nullopt, std::nullopt, 0, "x");
  EXPECT_EQ(a.min, -1.25);
  EXPECT_EQ(a.max, 3.0);
  EXPECT_EQ(a.bins, kDefaultGaitBins);
  a = *ResolveGaitAxis(values, 0.0, std::nullopt, 7, "x");
  EXPECT_EQ(a.min, 0.0);
  EXPECT_EQ(a.bins, 7);
  EXPECT_THAT(ResolveGaitAxis(values, std::nullopt, std::nullopt, 101, "x")
                  .status()
                  .message(),
              HasSubstr("x.bins is 101"));
  EXPECT_THAT(ResolveGaitAxis(values, 2.0, 1.0, 5, "y").status().message(),
              HasSubstr("y: min 2 is above max 1"));
  EXPECT_THAT(ResolveGaitAxis(values, INFINITY, std::nullopt, 5, "y")
                  .status()
                  .message(),
              HasSubstr("finite"));
}

TEST(GaitMapTest, KeepsTheBestOfEachCellAndCounts) {
  const GaitAxis x{0, 4, 4}, y{0, 2, 2};
  const std::vector<GaitSample> samples = {
      {1, 0.5, 0.1, 0.1},  {2, 0.9, 0.2, 0.3},  // cell (0, 0): 2 is best
      {3, 0.9, 0.3, 0.2},   // a tie with 2: the lower id stays
      {4, 0.1, 3.9, 1.9},   // cell (3, 1)
      {5, -2.0, 1.5, 1.5},  // cell (1, 1)
  };
  const std::vector<GaitCell> cells = BuildGaitMap(samples, x, y);
  ASSERT_EQ(cells.size(), 3u);
  EXPECT_EQ(cells[0].x, 0);
  EXPECT_EQ(cells[0].y, 0);
  EXPECT_EQ(cells[0].count, 3);
  EXPECT_EQ(cells[0].best_id, 2);
  EXPECT_EQ(cells[0].best_fitness, 0.9);
  EXPECT_EQ(cells[0].best_x, 0.2);
  // Then row y = 1, by x.
  EXPECT_EQ(cells[1].x, 1);
  EXPECT_EQ(cells[1].best_id, 5);
  EXPECT_EQ(cells[2].x, 3);
  EXPECT_EQ(cells[2].best_id, 4);
  EXPECT_TRUE(BuildGaitMap({}, x, y).empty());
}

}  // namespace
}  // namespace evo::evolution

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

// Candidates 1..9 in a 3 x 3 grid of measures, fitness id % 4: the elites
// are one per occupied cell, first; the rest breed from them alone.
TEST(MapElitesTest, EliteOfEveryCellFirstThenChildrenOfElitesOnly) {
  std::vector<Candidate> candidates;
  std::vector<std::pair<double, double>> measures;
  for (int id = 1; id <= 9; ++id) {
    Candidate c;
    c.id = id;
    c.genes = std::vector<double>(5, id / 10.0);
    c.fitness = id % 4;
    candidates.push_back(c);
    // ids 1-3 in cell (0, 0), 4-6 in (1, 0), 7-9 in (1, 1).
    measures.push_back({id <= 3 ? 0.1 : 0.9, id <= 6 ? 0.1 : 0.9});
  }
  const GaitAxis x{0, 1, 2}, y{0, 1, 2};
  BreedingSettings settings;
  absl::StatusOr<std::vector<Offspring>> children =
      BreedMapElites(candidates, measures, x, y, 20, settings, 77, 3);
  ASSERT_TRUE(children.ok()) << children.status();
  ASSERT_EQ(children->size(), 23u);  // 3 elites + 20
  // Cell (0, 0): fitness 1, 2, 3 -> id 3; (1, 0): 0, 1, 2 -> id 6;
  // (1, 1): 3, 0, 1 -> id 7.
  const int64_t elites[] = {3, 6, 7};
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ((*children)[i].origin, Origin::kElite);
    EXPECT_EQ((*children)[i].parents, std::vector<int64_t>{elites[i]});
    EXPECT_EQ((*children)[i].seed, StreamSeed(77, 3, i));
  }
  for (size_t i = 3; i < children->size(); ++i) {
    const Offspring& c = (*children)[i];
    EXPECT_EQ(c.origin, Origin::kCrossover);
    EXPECT_EQ(c.seed, StreamSeed(77, 3, i));
    for (int64_t parent : c.parents) {
      EXPECT_THAT(parent, ::testing::AnyOf(3, 6, 7)) << i;
    }
  }
  // Deterministic, and asexual children have one parent.
  EXPECT_EQ(BreedMapElites(candidates, measures, x, y, 20, settings, 77, 3)
                ->at(10)
                .genes,
            (*children)[10].genes);
  settings.reproduction = ReproductionMode::kAsexual;
  const std::vector<Offspring> asexual =
      *BreedMapElites(candidates, measures, x, y, 4, settings, 77, 3);
  EXPECT_EQ(asexual[5].origin, Origin::kMutation);
  EXPECT_EQ(asexual[5].parents.size(), 1u);
  // Bad input.
  measures.pop_back();
  EXPECT_THAT(BreedMapElites(candidates, measures, x, y, 4, settings, 77, 3)
                  .status()
                  .message(),
              HasSubstr("8 measures for 9 candidates"));
  EXPECT_FALSE(BreedMapElites({}, {}, x, y, 4, settings, 77, 3).ok());
}

}  // namespace
}  // namespace evo::evolution

// The map of gaits through a real evod: GetGaitMap places every evaluated
// genome by two measures and keeps each cell's best, exactly as the genomes'
// own metrics say; bad axes are named; the CLI draws it.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

class EvodGaitMapTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
  }
};

int Bin(double v, double lo, double hi, int bins) {
  if (!(hi > lo)) return 0;
  const int b = static_cast<int>(std::floor((v - lo) / (hi - lo) * bins));
  return b < 0 ? 0 : (b >= bins ? bins - 1 : b);
}

TEST_F(EvodGaitMapTest, EveryEvaluatedGenomeIsPlacedAndEachCellKeepsItsBest) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 40, 8);
  Evolve(client_.get(), p.name(), 2);
  const std::vector<v1::Genome> genomes = AllGenomes(client_.get(), p.name());
  v1::GetGaitMapRequest request;
  request.set_population(p.name());
  request.mutable_x()->set_bins(6);
  request.mutable_y()->set_measure(v1::MEASURE_UPRIGHT_DISPLACEMENT);
  request.mutable_y()->set_min(-1);
  request.mutable_y()->set_max(2);
  request.mutable_y()->set_bins(5);
  ASSERT_OK_AND_ASSIGN(map, client_->GetGaitMap(request));
  EXPECT_EQ(map.genomes(), static_cast<int64_t>(genomes.size()));
  EXPECT_EQ(map.x().measure(), v1::MEASURE_DISPLACEMENT);
  EXPECT_EQ(map.y().min(), -1);
  EXPECT_EQ(map.y().bins(), 5);
  // The same map, worked out here from the genomes' metrics.
  double lo = 1e300, hi = -1e300;
  for (const v1::Genome& g : genomes) {
    lo = std::min(lo, g.metrics().displacement());
    hi = std::max(hi, g.metrics().displacement());
  }
  EXPECT_EQ(map.x().min(), lo);
  EXPECT_EQ(map.x().max(), hi);
  std::map<std::pair<int, int>, std::pair<int64_t, const v1::Genome*>> cells;
  for (const v1::Genome& g : genomes) {
    const auto key =
        std::make_pair(Bin(g.metrics().upright_displacement(), -1, 2, 5),
                       Bin(g.metrics().displacement(), lo, hi, 6));
    auto& [count, best] = cells[key];
    ++count;
    if (best == nullptr || g.fitness() > best->fitness()) best = &g;
  }
  ASSERT_EQ(map.cells_size(), static_cast<int>(cells.size()));
  int i = 0;
  for (const auto& [key, cell] : cells) {  // by y, then x, as the map is
    const v1::GaitMapCell& c = map.cells(i++);
    EXPECT_EQ(c.y(), key.first);
    EXPECT_EQ(c.x(), key.second);
    EXPECT_EQ(c.count(), cell.first);
    EXPECT_EQ(c.best_fitness(), cell.second->fitness());
    EXPECT_EQ(c.best_x(), cell.second->metrics().displacement());
  }
  // Through generation 0: only its 40.
  request.set_through_generation(0);
  ASSERT_OK_AND_ASSIGN(first, client_->GetGaitMap(request));
  EXPECT_EQ(first.genomes(), 40);
}

TEST_F(EvodGaitMapTest, BadAxesAreNamed) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 4, 1);
  v1::GetGaitMapRequest request;
  request.set_population(p.name());
  request.mutable_x()->set_bins(101);
  absl::Status bad = client_->GetGaitMap(request).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.message(), HasSubstr("x.bins is 101"));
  request.clear_x();
  request.mutable_y()->set_min(3);
  request.mutable_y()->set_max(1);
  EXPECT_THAT(client_->GetGaitMap(request).status().message(),
              HasSubstr("y: min 3 is above max 1"));
  request.clear_y();
  request.mutable_y()->set_measure(static_cast<v1::GaitMeasure>(42));
  WaitIdle(client_.get(), p.name());
  EXPECT_THAT(client_->GetGaitMap(request).status().message(),
              HasSubstr("y.measure 42 is not a known measure"));
  request.clear_y();
  request.set_through_generation(-1);
  EXPECT_THAT(client_->GetGaitMap(request).status().message(),
              HasSubstr("through_generation is -1"));
  request.clear_through_generation();
  request.set_population("populations/999");
  EXPECT_EQ(client_->GetGaitMap(request).status().code(),
            absl::StatusCode::kNotFound);
}

// A MAP-Elites population: each generation is the last one's elites (the
// best of every occupied cell of its grid, in cell order) and children of
// those elites; the archive never loses a cell, nor a cell its best.
TEST_F(EvodGaitMapTest, AMapElitesPopulationKeepsTheBestOfEveryCell) {
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(30);
  create.set_seed(4);
  create.mutable_settings()->set_duration_s(3);
  create.mutable_map_elites()->mutable_y()->set_bins(6);
  ASSERT_OK_AND_ASSIGN(p, client_->CreatePopulation(create));
  ASSERT_TRUE(p.has_map_elites());
  const v1::GaitMapAxis& gx = p.map_elites().x();
  const v1::GaitMapAxis& gy = p.map_elites().y();
  EXPECT_EQ(gx.measure(), v1::MEASURE_DISPLACEMENT);
  EXPECT_EQ(gx.min(), -5);
  EXPECT_EQ(gx.max(), 15);
  EXPECT_EQ(gx.bins(), 10);
  EXPECT_EQ(gy.measure(), v1::MEASURE_HEAD_HEIGHT);
  EXPECT_EQ(gy.max(), 1.5);
  EXPECT_EQ(gy.bins(), 6);
  Evolve(client_.get(), p.name(), 3);
  const std::vector<v1::Genome> genomes = AllGenomes(client_.get(), p.name());
  std::map<std::string, const v1::Genome*> by_name;
  for (const v1::Genome& g : genomes) by_name[g.name()] = &g;
  int64_t cells_before = 0;
  for (int generation = 1; generation <= 3; ++generation) {
    // The archive of the generation before, worked out here.
    std::map<std::pair<int, int>, const v1::Genome*> archive;
    for (const v1::Genome& g : genomes) {
      if (g.generation() != generation - 1 || g.state() != v1::DONE) continue;
      const auto key =
          std::make_pair(Bin(g.metrics().head_height(), 0, 1.5, 6),
                         Bin(g.metrics().displacement(), -5, 15, 10));
      const v1::Genome*& best = archive[key];
      if (best == nullptr || g.fitness() > best->fitness()) best = &g;
    }
    std::vector<const v1::Genome*> members;
    for (const v1::Genome& g : genomes) {
      if (g.generation() == generation) members.push_back(&g);
    }
    ASSERT_EQ(members.size(), archive.size() + 30) << generation;
    std::set<std::string> elites;
    size_t i = 0;
    for (const auto& [key, best] : archive) {
      const v1::Genome& copy = *members[i++];
      EXPECT_EQ(copy.origin(), v1::ELITE) << generation;
      ASSERT_EQ(copy.parents_size(), 1);
      EXPECT_EQ(copy.parents(0), best->name());
      EXPECT_EQ(copy.metrics().trace_hash(), best->metrics().trace_hash());
      elites.insert(best->name());
    }
    for (; i < members.size(); ++i) {
      EXPECT_EQ(members[i]->origin(), v1::CROSSOVER);
      for (const std::string& parent : members[i]->parents()) {
        EXPECT_TRUE(elites.count(parent)) << parent << " is not an elite";
      }
    }
    EXPECT_GE(static_cast<int64_t>(archive.size()), cells_before);
    cells_before = static_cast<int64_t>(archive.size());
  }
  // The map of a MAP-Elites population is its own grid by default.
  v1::GetGaitMapRequest request;
  request.set_population(p.name());
  ASSERT_OK_AND_ASSIGN(map, client_->GetGaitMap(request));
  EXPECT_EQ(map.y().bins(), 6);
  EXPECT_EQ(map.x().min(), -5);
  EXPECT_GE(map.cells_size(), cells_before);

  // Bad grids are named.
  create.mutable_map_elites()->mutable_x()->set_bins(101);
  EXPECT_THAT(client_->CreatePopulation(create).status().message(),
              HasSubstr("map_elites.x.bins is 101"));
  create.mutable_map_elites()->mutable_x()->set_bins(0);
  create.mutable_map_elites()->mutable_y()->set_min(2);
  EXPECT_THAT(client_->CreatePopulation(create).status().message(),
              HasSubstr("map_elites.y: min 2 and max 1.5"));
  create.mutable_map_elites()->mutable_y()->clear_min();
  create.mutable_map_elites()->mutable_x()->set_measure(
      static_cast<v1::GaitMeasure>(9));
  EXPECT_THAT(client_->CreatePopulation(create).status().message(),
              HasSubstr("map_elites.x.measure 9"));
}

}  // namespace
}  // namespace evo::testing

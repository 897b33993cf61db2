// The store's generation statistics (SummarizeGenerations and
// SummarizeGeneration) on a real database: counts, best, mean, worst and
// quartiles against values computed here from known fitnesses.
#include <algorithm>
#include <vector>

#include "gmock/gmock.h"
#include "tests/fitness_statistics.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::evo::testing::AscendingMean;
using ::evo::testing::NumpyQuantile;
using ::testing::HasSubstr;

class GenerationStatsTest : public StoreTest {
 protected:
  // Generation 0: six done members (two share the best fitness). 1: one done
  // member. 2: three members, all failed. 3: eight members: four done, two
  // failed, one running, one pending. And another population beside it.
  void SetUp() override {
    StoreTest::SetUp();
    population_ = Create(6, &generation0_, /*target=*/3);
    Evaluate(generation0_, {{"done", 0.1},
                            {"done", 2.75},
                            {"done", -1.3},
                            {"done", 2.75},
                            {"done", 0.3},
                            {"done", 1e-3}});
    Advance(0, 1, {{"done", 0.625}});
    Advance(1, 3, {{"failed", 0}, {"failed", 0}, {"failed", 0}});
    generation3_ = Advance(2, 8,
                           {{"done", 4.0},
                            {"failed", 0},
                            {"done", 1.0},
                            {"running", 0},
                            {"done", 3.0},
                            {"pending", 0},
                            {"failed", 0},
                            {"done", 2.0}});
    other_ = Create(3);
  }

  struct Outcome {
    const char* state;
    double fitness;
  };

  // Records each genome's outcome (or leaves it pending / marks it running).
  void Evaluate(const std::vector<GenomeRecord>& genomes,
                const std::vector<Outcome>& outcomes) {
    ASSERT_EQ(genomes.size(), outcomes.size());
    std::vector<EvaluationOutcome> results;
    std::vector<int64_t> running;
    for (size_t i = 0; i < genomes.size(); ++i) {
      const std::string state = outcomes[i].state;
      if (state == "done") {
        results.push_back(DoneOutcome(genomes[i].id, outcomes[i].fitness));
      } else if (state == "failed") {
        results.push_back(FailedOutcome(genomes[i].id, "bad"));
      } else if (state == "running") {
        running.push_back(genomes[i].id);
      }
    }
    ASSERT_TRUE(store_->RecordOutcomes(results).ok());
    ASSERT_TRUE(store_->MarkRunning(running).ok());
  }

  // Breeds generation from + 1 with `size` members and evaluates them.
  std::vector<GenomeRecord> Advance(int64_t from, int size,
                                    const std::vector<Outcome>& outcomes) {
    const auto breed = [size](const PopulationRecord&,
                              const std::vector<GenomeRecord>&) {
      return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(size));
    };
    std::vector<GenomeRecord> next =
        store_->AdvanceGeneration(population_.id, from, breed).value();
    EXPECT_EQ(next.size(), static_cast<size_t>(size));
    Evaluate(next, outcomes);
    return next;
  }

  std::vector<GenerationSummary> All() {
    return store_->SummarizeGenerations(population_.id, 0, 100).value();
  }

  // Checks every fitness field of `s` against the done fitnesses `x`.
  static void ExpectFitness(const GenerationSummary& s,
                            const std::vector<double>& x) {
    EXPECT_EQ(s.done, static_cast<int64_t>(x.size()));
    EXPECT_EQ(s.best_fitness, *std::max_element(x.begin(), x.end()));
    EXPECT_EQ(s.worst_fitness, *std::min_element(x.begin(), x.end()));
    EXPECT_EQ(s.mean_fitness, AscendingMean(x));
    EXPECT_EQ(s.q1_fitness, NumpyQuantile(x, 0.25));
    EXPECT_EQ(s.median_fitness, NumpyQuantile(x, 0.5));
    EXPECT_EQ(s.q3_fitness, NumpyQuantile(x, 0.75));
  }

  PopulationRecord population_, other_;
  std::vector<GenomeRecord> generation0_, generation3_;
};

TEST_F(GenerationStatsTest, OneSummaryPerGenerationInOrder) {
  const std::vector<GenerationSummary> all = All();
  ASSERT_EQ(all.size(), 4u);
  for (int64_t g = 0; g < 4; ++g) EXPECT_EQ(all[g].generation, g);
  EXPECT_EQ(all[0].members, 6);
  EXPECT_EQ(all[1].members, 1);
  EXPECT_EQ(all[2].members, 3);
  EXPECT_EQ(all[3].members, 8);
}

TEST_F(GenerationStatsTest, QuartilesInterpolateBetweenClosestRanks) {
  const std::vector<GenerationSummary> all = All();
  ASSERT_EQ(all.size(), 4u);
  // n = 6: h = 1.25, 2.5, 3.75.
  ExpectFitness(all[0], {0.1, 2.75, -1.3, 2.75, 0.3, 1e-3});
  EXPECT_EQ(all[0].failed, 0);
  EXPECT_EQ(all[0].unfinished, 0);
  // Of the two 2.75s, the lower id.
  EXPECT_EQ(all[0].best_genome_id, generation0_[1].id);
  // n = 4 of 8 (the others failed, running or pending): 1, 2, 3, 4, so
  // h = 0.75, 1.5, 2.25, as numpy.quantile gives them.
  const GenerationSummary& g3 = all[3];
  ExpectFitness(g3, {4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(g3.q1_fitness, 1.75);
  EXPECT_EQ(g3.median_fitness, 2.5);
  EXPECT_EQ(g3.q3_fitness, 3.25);
  EXPECT_EQ(g3.mean_fitness, 2.5);
  EXPECT_EQ(g3.failed, 2);
  EXPECT_EQ(g3.unfinished, 2);
  EXPECT_EQ(g3.best_genome_id, generation3_[0].id);
}

TEST_F(GenerationStatsTest, OneMemberIsEveryStatistic) {
  const GenerationSummary g1 = All().at(1);
  EXPECT_EQ(g1.done, 1);
  for (double v : {g1.best_fitness, g1.worst_fitness, g1.mean_fitness,
                   g1.q1_fitness, g1.median_fitness, g1.q3_fitness}) {
    EXPECT_EQ(v, 0.625);
  }
}

TEST_F(GenerationStatsTest, NothingDoneIsAllZero) {
  const GenerationSummary g2 = All().at(2);
  EXPECT_EQ(g2.members, 3);
  EXPECT_EQ(g2.failed, 3);
  EXPECT_EQ(g2.done, 0);
  EXPECT_EQ(g2.best_genome_id, 0);
  for (double v : {g2.best_fitness, g2.worst_fitness, g2.mean_fitness,
                   g2.q1_fitness, g2.median_fitness, g2.q3_fitness}) {
    EXPECT_EQ(v, 0);
  }
  // The other population's generation 0, never evaluated.
  const GenerationSummary other =
      store_->SummarizeGenerations(other_.id, 0, 10).value().at(0);
  EXPECT_EQ(other.members, 3);
  EXPECT_EQ(other.unfinished, 3);
  EXPECT_EQ(other.median_fitness, 0);
}

TEST_F(GenerationStatsTest, RangesStartAnywhereAndStopAtTheLimit) {
  const std::vector<GenerationSummary> all = All();
  const std::vector<GenerationSummary> tail =
      store_->SummarizeGenerations(population_.id, 2, 100).value();
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_EQ(tail[0].generation, 2);
  EXPECT_EQ(tail[1].q3_fitness, all[3].q3_fitness);
  const std::vector<GenerationSummary> middle =
      store_->SummarizeGenerations(population_.id, 1, 2).value();
  ASSERT_EQ(middle.size(), 2u);
  EXPECT_EQ(middle[0].generation, 1);
  EXPECT_EQ(middle[1].generation, 2);
  // Past the newest generation: nothing, and no error.
  EXPECT_TRUE(store_->SummarizeGenerations(population_.id, 4, 10)->empty());
  EXPECT_TRUE(
      store_->SummarizeGenerations(population_.id, INT64_MAX, 10000)->empty());
}

TEST_F(GenerationStatsTest, SummarizeGenerationIsTheSameSummary) {
  const std::vector<GenerationSummary> all = All();
  for (int64_t g = 0; g < 4; ++g) {
    const GenerationSummary one =
        store_->SummarizeGeneration(population_.id, g).value();
    EXPECT_EQ(one.members, all[g].members);
    EXPECT_EQ(one.unfinished, all[g].unfinished);
    EXPECT_EQ(one.best_genome_id, all[g].best_genome_id);
    EXPECT_TRUE(SameBits(one.mean_fitness, all[g].mean_fitness));
    EXPECT_TRUE(SameBits(one.q1_fitness, all[g].q1_fitness));
    EXPECT_TRUE(SameBits(one.median_fitness, all[g].median_fitness));
  }
}

TEST_F(GenerationStatsTest, RejectsBadArguments) {
  EXPECT_EQ(store_->SummarizeGenerations(999, 0, 10).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_THAT(store_->SummarizeGenerations(999, 0, 10).status().message(),
              HasSubstr("population 999 does not exist"));
  const absl::Status negative =
      store_->SummarizeGenerations(population_.id, -1, 10).status();
  EXPECT_EQ(negative.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(negative.message(), HasSubstr("first_generation is -1"));
  for (int limit : {0, -1, 10001}) {
    EXPECT_EQ(
        store_->SummarizeGenerations(population_.id, 0, limit).status().code(),
        absl::StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace evo::storage::testing

// The breeding studio's reads against a real evod: ListGenerationStats (per
// generation fitness statistics, checked against the genomes themselves) and
// GetTrace's compact display traces (position_resolution).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "tests/fitness_statistics.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

class EvodStatsTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
    population_ = CreatePopulation(client_.get(), "walker2d", 7, 5).name();
    Evolve(client_.get(), population_, 3);
    genomes_ = AllGenomes(client_.get(), population_);
  }

  absl::StatusOr<v1::ListGenerationStatsResponse> Stats(int64_t start,
                                                        int page_size = 0) {
    v1::ListGenerationStatsRequest request;
    request.set_population(population_);
    request.set_start_generation(start);
    request.set_page_size(page_size);
    return client_->ListGenerationStats(request);
  }

  // GetTrace of `genome` at `resolution` (unset: exact).
  client::Trace Trace(const std::string& genome,
                      std::optional<double> resolution) {
    v1::GetTraceRequest request;
    request.set_genome(genome);
    if (resolution.has_value()) request.set_position_resolution(*resolution);
    absl::StatusOr<client::Trace> trace = client_->FetchTrace(request);
    EXPECT_TRUE(trace.ok()) << trace.status();
    return trace.ok() ? *std::move(trace) : client::Trace();
  }

  std::string population_;
  std::vector<v1::Genome> genomes_;
};

TEST_F(EvodStatsTest, OneEntryPerGenerationMatchingItsGenomes) {
  ASSERT_OK_AND_ASSIGN(response, Stats(0));
  ASSERT_EQ(response.generations_size(), 4);
  EXPECT_EQ(response.next_start_generation(), 0);
  for (int64_t g = 0; g < 4; ++g) {
    SCOPED_TRACE(g);
    const v1::GenerationStats& s = response.generations(static_cast<int>(g));
    EXPECT_EQ(s.generation(), g);
    std::vector<double> done;
    const v1::Genome* best = nullptr;
    for (const v1::Genome& genome : genomes_) {  // by id
      if (genome.generation() != g || genome.state() != v1::DONE) continue;
      done.push_back(genome.fitness());
      if (best == nullptr || genome.fitness() > best->fitness()) best = &genome;
    }
    ASSERT_FALSE(done.empty());
    EXPECT_EQ(s.members(), 7);
    EXPECT_EQ(s.evaluated(), 7);
    EXPECT_EQ(s.evaluated() - s.failed(), static_cast<int64_t>(done.size()));
    EXPECT_EQ(s.best_fitness(), best->fitness());
    EXPECT_EQ(s.best_genome(), best->name());
    EXPECT_EQ(s.worst_fitness(), *std::min_element(done.begin(), done.end()));
    EXPECT_EQ(s.q1_fitness(), NumpyQuantile(done, 0.25));
    EXPECT_EQ(s.median_fitness(), NumpyQuantile(done, 0.5));
    EXPECT_EQ(s.q3_fitness(), NumpyQuantile(done, 0.75));
    EXPECT_EQ(s.mean_fitness(), AscendingMean(done));
  }
  // The newest generation's entry is Population.latest.
  v1::GetPopulationRequest get;
  get.set_name(population_);
  ASSERT_OK_AND_ASSIGN(population, client_->GetPopulation(get));
  EXPECT_EQ(population.latest().SerializeAsString(),
            response.generations(3).SerializeAsString());
}

TEST_F(EvodStatsTest, StartGenerationAndPagesGiveTheTail) {
  ASSERT_OK_AND_ASSIGN(all, Stats(0));
  ASSERT_OK_AND_ASSIGN(tail, Stats(2));
  ASSERT_EQ(tail.generations_size(), 2);
  EXPECT_EQ(tail.generations(0).SerializeAsString(),
            all.generations(2).SerializeAsString());
  EXPECT_EQ(tail.generations(1).generation(), 3);
  EXPECT_EQ(tail.next_start_generation(), 0);
  // Past the newest: nothing, and no error.
  ASSERT_OK_AND_ASSIGN(past, Stats(4));
  EXPECT_EQ(past.generations_size(), 0);
  EXPECT_EQ(past.next_start_generation(), 0);
  // Pages of two.
  ASSERT_OK_AND_ASSIGN(first, Stats(0, 2));
  ASSERT_EQ(first.generations_size(), 2);
  EXPECT_EQ(first.next_start_generation(), 2);
  ASSERT_OK_AND_ASSIGN(second, Stats(2, 2));
  EXPECT_EQ(second.generations_size(), 2);
  EXPECT_EQ(second.next_start_generation(), 0);  // generation 3 is the newest
  // The client library follows the pages.
  v1::ListGenerationStatsRequest request;
  request.set_population(population_);
  request.set_start_generation(1);
  request.set_page_size(1);
  ASSERT_OK_AND_ASSIGN(followed, client_->ListAllGenerationStats(request));
  ASSERT_EQ(followed.size(), 3u);
  EXPECT_EQ(followed[2].SerializeAsString(),
            all.generations(3).SerializeAsString());
}

TEST_F(EvodStatsTest, BadArgumentsNameTheField) {
  const auto expect_invalid = [](const absl::Status& status,
                                 const std::string& message) {
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
    EXPECT_THAT(std::string(status.message()), HasSubstr(message));
  };
  expect_invalid(Stats(-1).status(),
                 "start_generation is -1; it must be >= 0");
  expect_invalid(Stats(0, -3).status(), "page_size is -3");
  v1::ListGenerationStatsRequest request;
  expect_invalid(client_->ListGenerationStats(request).status(),
                 "population is required");
  request.set_population("genomes/1");
  expect_invalid(client_->ListGenerationStats(request).status(),
                 "population \"genomes/1\"");
  request.set_population("populations/999");
  const absl::Status missing = client_->ListGenerationStats(request).status();
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(missing.message(), "population 999 does not exist");
}

TEST_F(EvodStatsTest, CompactTracesAreMultiplesOfTheResolution) {
  const std::string genome = genomes_.back().name();
  const client::Trace exact = Trace(genome, std::nullopt);
  for (const double resolution : {0.001, 0.01, 0.25}) {
    SCOPED_TRACE(resolution);
    const client::Trace compact = Trace(genome, resolution);
    // The header is the exact replay's.
    EXPECT_EQ(compact.header.SerializeAsString(),
              exact.header.SerializeAsString());
    ASSERT_EQ(compact.motion.positions_size(), exact.motion.positions_size());
    ASSERT_EQ(compact.motion.times_size(), exact.motion.times_size());
    const auto check = [&](double rounded, double x) {
      ASSERT_LE(std::abs(rounded - x), resolution / 2 * (1 + 1e-9)) << x;
      const double k = std::round(rounded / resolution);
      // A multiple: the double nearest to k * resolution, as a decimal.
      ASSERT_EQ(rounded, k * (resolution * 1000) / 1000 + 0.0) << x;
    };
    for (int i = 0; i < exact.motion.positions_size(); ++i) {
      check(compact.motion.positions(i), exact.motion.positions(i));
    }
    for (int i = 0; i < exact.motion.times_size(); ++i) {
      check(compact.motion.times(i), exact.motion.times(i));
    }
  }
}

TEST_F(EvodStatsTest, ResolutionOutsideZeroToOneIsInvalid) {
  for (const double resolution :
       {0.0, -0.001, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    v1::GetTraceRequest request;
    request.set_genome(genomes_.front().name());
    request.set_position_resolution(resolution);
    const absl::Status status = client_->FetchTrace(request).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << resolution;
    EXPECT_THAT(std::string(status.message()),
                HasSubstr("position_resolution is "));
  }
}

}  // namespace
}  // namespace evo::testing

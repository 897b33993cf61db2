// The FOLLOW_PATH fitness through a real evod: a drawn path given to
// Evaluate and BatchEvaluate, stored with a population, bred towards, kept
// across a restart, and refused clearly when it is wrong.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "server/sim/evaluate.h"
#include "server/sim/path.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

// A hop along the ground: up to 1.5 standing heights and down again, twice,
// over 4 standing heights forward.
v1::FitnessPath HopPath() {
  v1::FitnessPath path;
  for (double p : {0.0, 1.0, 1.0, 1.5, 2.0, 1.0, 3.0, 1.5, 4.0, 1.0})
    path.add_points(p);
  return path;
}

sim::TargetPath ToSim(const v1::FitnessPath& path) {
  sim::TargetPath out;
  out.points.assign(path.points().begin(), path.points().end());
  out.times.assign(path.times().begin(), path.times().end());
  return out;
}

class EvodFitnessPathTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
  }

  v1::CreatePopulationRequest FollowRequest(const std::string& species) {
    v1::CreatePopulationRequest request;
    request.set_species(species);
    request.set_size(16);
    request.set_seed(21);
    request.set_fitness(v1::FOLLOW_PATH);
    request.mutable_settings()->set_duration_s(3);
    *request.mutable_fitness_path() = HopPath();
    return request;
  }
};

TEST_F(EvodFitnessPathTest, EvaluateScoresTheMotionAgainstAGivenPath) {
  v1::EvaluateRequest request;
  request.set_species("walker2d");
  const std::vector<double> genes(17, 0.35);
  for (double g : genes) request.add_genes(g);
  request.mutable_settings()->set_duration_s(2);
  ASSERT_OK_AND_ASSIGN(plain, client_->Evaluate(request));
  EXPECT_EQ(plain.metrics().path_error(), 0.0);

  *request.mutable_fitness_path() = HopPath();
  ASSERT_OK_AND_ASSIGN(scored, client_->Evaluate(request));
  sim::Settings settings = sim::DefaultSettings(2);
  settings.duration_s = 2;
  const sim::Evaluation local =
      *sim::Evaluate("walker2d", genes, settings, ToSim(HopPath()));
  EXPECT_GT(local.path_error, 0.0);
  EXPECT_EQ(scored.metrics().path_error(), local.path_error);
  // The path changes no motion.
  EXPECT_EQ(scored.metrics().trace_hash(), plain.metrics().trace_hash());

  // Many to a stream, in lanes, each against its own path or none.
  std::vector<v1::EvaluateRequest> many(12, request);
  for (size_t i = 0; i < many.size(); i += 3) many[i].clear_fitness_path();
  ASSERT_OK_AND_ASSIGN(answers, client_->BatchEvaluateAll(many));
  ASSERT_EQ(answers.size(), many.size());
  for (size_t i = 0; i < many.size(); ++i) {
    EXPECT_EQ(answers[i].metrics().path_error(),
              i % 3 == 0 ? 0.0 : local.path_error)
        << i;
  }

  // A 2D figure given a 3D path: the field and the reason.
  request.mutable_fitness_path()->add_points(0.5);
  absl::Status wrong = client_->Evaluate(request).status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.message(), HasSubstr("fitness_path.points: 11"));
  EXPECT_THAT(wrong.message(), HasSubstr("walker2d is 2D"));
  request.mutable_fitness_path()->clear_points();
  for (double p : {0.0, 1.0, 1.0, 1.0})
    request.mutable_fitness_path()->add_points(p);
  request.mutable_fitness_path()->add_times(5);
  request.mutable_fitness_path()->add_times(2);
  wrong = client_->Evaluate(request).status();
  EXPECT_THAT(wrong.message(), HasSubstr("fitness_path.times[1]"));
}

TEST_F(EvodFitnessPathTest, APopulationBreedsTowardsItsStoredPath) {
  const v1::CreatePopulationRequest request = FollowRequest("walker2d");
  ASSERT_OK_AND_ASSIGN(p, client_->CreatePopulation(request));
  EXPECT_EQ(p.fitness(), v1::FOLLOW_PATH);
  EXPECT_EQ(p.fitness_path().SerializeAsString(),
            HopPath().SerializeAsString());
  Evolve(client_.get(), p.name(), 3);
  const std::vector<v1::Genome> genomes = AllGenomes(client_.get(), p.name());
  ASSERT_EQ(genomes.size(), 64u);
  sim::Settings settings = sim::DefaultSettings(2);
  settings.duration_s = 3;
  double best0 = -1e9, best3 = -1e9;
  for (const v1::Genome& g : genomes) {
    ASSERT_EQ(g.state(), v1::DONE) << g.name();
    EXPECT_GT(g.metrics().path_error(), 0.0);
    EXPECT_EQ(g.fitness(), -g.metrics().path_error()) << g.name();
    if (g.generation() == 0) best0 = std::max(best0, g.fitness());
    if (g.generation() == 3) best3 = std::max(best3, g.fitness());
  }
  // Elitism keeps the best: the last generation is at least as good.
  EXPECT_GE(best3, best0);
  // Each stored fitness is the simulation's against the stored path, bit for
  // bit.
  const v1::Genome& sample = genomes[20];
  const std::vector<double> genes(sample.genes().begin(), sample.genes().end());
  const sim::Evaluation local =
      *sim::Evaluate("walker2d", genes, settings, ToSim(HopPath()));
  EXPECT_EQ(sample.fitness(), -local.path_error);
  EXPECT_EQ(sample.metrics().trace_hash(), local.trace_hash);

  // A replay's header scores the same path.
  v1::GetTraceRequest trace;
  trace.set_genome(sample.name());
  ASSERT_OK_AND_ASSIGN(replay, client_->FetchTrace(trace));
  EXPECT_EQ(replay.header.metrics().path_error(), local.path_error);

  // Kept across a restart, bit for bit.
  EXPECT_EQ(server_->Stop(), 0);
  StartServer(1);
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(after, client_->GetPopulation(get));
  EXPECT_EQ(after.fitness_path().SerializeAsString(),
            HopPath().SerializeAsString());
}

TEST_F(EvodFitnessPathTest, ThreeDimensionalPathsAreGroundPlusHeight) {
  v1::CreatePopulationRequest request = FollowRequest("morph3d");
  // A 2D path for a 3D species is refused, naming the field.
  absl::Status wrong = client_->CreatePopulation(request).status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.message(), HasSubstr("fitness_path.points"));
  EXPECT_THAT(wrong.message(), HasSubstr("morph3d is 3D"));
  // A quarter circle on the ground at half the standing height, timed.
  v1::FitnessPath& path = *request.mutable_fitness_path();
  path.Clear();
  for (int i = 0; i <= 8; ++i) {
    const double a = 1.5707963267948966 * i / 8;
    for (double v : {2 * std::sin(a), 2 - 2 * std::cos(a), 0.5})
      path.add_points(v);
    path.add_times(i * 100.0);
  }
  ASSERT_OK_AND_ASSIGN(p, client_->CreatePopulation(request));
  EXPECT_EQ(p.fitness_path().points_size(), 27);
  EXPECT_EQ(p.fitness_path().times_size(), 9);
  Evolve(client_.get(), p.name(), 1);
  for (const v1::Genome& g : AllGenomes(client_.get(), p.name())) {
    EXPECT_EQ(g.state(), v1::DONE);
    EXPECT_EQ(g.fitness(), -g.metrics().path_error());
  }
}

TEST_F(EvodFitnessPathTest, APathAndItsFitnessComeTogether) {
  v1::CreatePopulationRequest request = FollowRequest("walker2d");
  request.clear_fitness_path();
  absl::Status wrong = client_->CreatePopulation(request).status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.message(), HasSubstr("fitness_path: FOLLOW_PATH needs"));
  request = FollowRequest("walker2d");
  request.set_fitness(v1::DISPLACEMENT);
  wrong = client_->CreatePopulation(request).status();
  EXPECT_EQ(wrong.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.message(), HasSubstr("only a FOLLOW_PATH population"));
  request = FollowRequest("walker2d");
  request.mutable_fitness_path()->set_points(3, std::nan(""));
  wrong = client_->CreatePopulation(request).status();
  EXPECT_THAT(wrong.message(), HasSubstr("fitness_path.points[3]"));
  // Nothing was created by the refused requests.
  v1::ListPopulationsRequest list;
  ASSERT_OK_AND_ASSIGN(populations, client_->ListPopulations(list));
  EXPECT_EQ(populations.populations_size(), 0);
}

}  // namespace
}  // namespace evo::testing

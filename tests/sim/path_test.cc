#include "server/sim/path.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/sim/evaluate.h"
#include "server/sim/species.h"
#include "tests/sim/test_util.h"

namespace evo::sim {
namespace {

using testing::CompileOrDie;
using ::testing::HasSubstr;
using testing::RandomGenes;
using testing::SplitMix64;

std::shared_ptr<const CompiledPath> CompileOrDie(const TargetPath& path,
                                                 int dims) {
  absl::StatusOr<std::shared_ptr<const CompiledPath>> compiled =
      CompiledPath::Compile(path, dims);
  EXPECT_TRUE(compiled.ok()) << compiled.status();
  return compiled.ok() ? *compiled : nullptr;
}

std::string ErrorOf(const TargetPath& path, int dims) {
  const absl::Status status = ValidateTargetPath(path, dims);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  return std::string(status.message());
}

TEST(TargetPathTest, RejectsBadPathsNamingTheField) {
  EXPECT_THAT(ErrorOf({{0, 1, 2}}, 2), HasSubstr("points: 3 coordinates"));
  EXPECT_THAT(ErrorOf({{0, 1}}, 2), HasSubstr("points: 1 points"));
  EXPECT_THAT(ErrorOf({std::vector<double>(2002, 0.5)}, 2),
              HasSubstr("1001 points"));
  EXPECT_THAT(ErrorOf({{0, 1, NAN, 1}}, 2), HasSubstr("points[2]"));
  EXPECT_THAT(ErrorOf({{0, 1, 1e4, 1}}, 2), HasSubstr("points[2]"));
  EXPECT_THAT(ErrorOf({{0, 1, 1, 1}, {0}}, 2), HasSubstr("times: 1 times"));
  EXPECT_THAT(ErrorOf({{0, 1, 1, 1, 2, 1}, {0, 2, 1}}, 2),
              HasSubstr("times[2]"));
  EXPECT_THAT(ErrorOf({{0, 1, 1, 1}, {3, 3}}, 2),
              HasSubstr("the last time must be after the first"));
  EXPECT_THAT(ErrorOf({{0, 1, 1, 1}, {0, INFINITY}}, 2), HasSubstr("times[1]"));
  EXPECT_TRUE(ValidateTargetPath({{0, 0, 1, 1, 0, 2}}, 3).ok());
  EXPECT_TRUE(ValidateTargetPath({{0, 1, 1, 1}, {5, 5.5}}, 2).ok());
}

TEST(CompiledPathTest, SpreadsUntimedPointsByArcLength) {
  // Segments of length 3 and 1: the corner is at u = 0.75.
  auto path = CompileOrDie({{0, 1, 3, 1, 3, 2}}, 2);
  double p[2];
  int segment = 0;
  path->At(0.0, &segment, p);
  EXPECT_EQ(p[0], 0.0);
  EXPECT_EQ(p[1], 1.0);
  path->At(0.375, &segment, p);
  EXPECT_DOUBLE_EQ(p[0], 1.5);
  EXPECT_EQ(segment, 0);
  path->At(0.75, &segment, p);
  EXPECT_DOUBLE_EQ(p[0], 3.0);
  EXPECT_DOUBLE_EQ(p[1], 1.0);
  path->At(0.875, &segment, p);
  EXPECT_EQ(segment, 1);
  EXPECT_DOUBLE_EQ(p[0], 3.0);
  EXPECT_DOUBLE_EQ(p[1], 1.5);
  path->At(1.0, &segment, p);
  EXPECT_EQ(p[0], 3.0);
  EXPECT_EQ(p[1], 2.0);
}

TEST(CompiledPathTest, GivenTimesSetThePaceAndRepeatedPointsWait) {
  // 2 seconds to the first corner, then 6 seconds standing still, then 2 to
  // the end: the path's times, not its lengths, decide where the head should
  // be.
  auto path = CompileOrDie({{0, 1, 1, 1, 1, 1, 2, 1}, {10, 12, 18, 20}}, 2);
  ASSERT_NE(path, nullptr);
  double p[2];
  int segment = 0;
  path->At(0.1, &segment, p);  // t = 11
  EXPECT_DOUBLE_EQ(p[0], 0.5);
  path->At(0.5, &segment, p);  // t = 15: waiting at the corner
  EXPECT_DOUBLE_EQ(p[0], 1.0);
  path->At(0.9, &segment, p);  // t = 19
  EXPECT_DOUBLE_EQ(p[0], 1.5);
}

TEST(CompiledPathTest, APathOfLengthZeroIsStayingPut) {
  auto path = CompileOrDie({{2, 1, 0, 2, 1, 0}}, 3);
  double p[3];
  int segment = 0;
  for (double u : {0.0, 0.3, 1.0}) {
    path->At(u, &segment, p);
    EXPECT_EQ(p[0], 2.0);
    EXPECT_EQ(p[1], 1.0);
    EXPECT_EQ(p[2], 0.0);
  }
}

Settings EveryStepSettings() {
  Settings settings = DefaultSettings(2);
  settings.duration_s = 4.0;
  settings.frame_rate = settings.steps_per_second;  // a frame every step
  return settings;
}

// The head's own trajectory, as a timed path in standing heights.
TargetPath HeadPathOf(const MotionTrace& trace, double standing_height) {
  TargetPath path;
  const int stride = (trace.node_count + 1) * trace.dims;
  for (int f = 0; f < trace.frame_count(); ++f) {
    for (int d = 0; d < trace.dims; ++d) {
      double v = trace.positions[static_cast<size_t>(f * stride + d)];
      if (d < trace.dims - 1) {
        v -= trace.positions[static_cast<size_t>(d)];  // relative to the start
      }
      path.points.push_back(v / standing_height);
    }
    path.times.push_back(trace.times[static_cast<size_t>(f)]);
  }
  return path;
}

double StandingHeightOf(const MotionTrace& trace) {
  const int up = trace.dims - 1;
  double highest = 0;
  for (int i = 0; i < trace.node_count; ++i)
    highest = std::max(
        highest, trace.positions[static_cast<size_t>(i * trace.dims + up)]);
  return highest;
}

class PathFitnessTest : public ::testing::TestWithParam<const char*> {};

TEST_P(PathFitnessTest, TheHeadsOwnTrajectoryScoresZeroAndChangesNoMotion) {
  const Species& species = **FindSpecies(GetParam());
  // The first figure that stands taller than kMinPathScale and moves.
  SplitMix64 rng(41);
  Model model;
  absl::StatusOr<Evaluation> plain;
  double h = 0;
  EvaluationOptions traced;
  traced.record_trace = true;
  for (int tries = 0; tries < 50; ++tries) {
    model =
        CompileOrDie(species, RandomGenes(species, &rng), EveryStepSettings());
    plain = Evaluate(model, traced);
    ASSERT_TRUE(plain.ok()) << plain.status();
    h = StandingHeightOf(*plain->trace);
    if (h > 0.2 && std::fabs(plain->displacement) > 0.1) break;
  }
  ASSERT_GT(h, 0.2);
  EXPECT_EQ(plain->path_error, 0.0);

  model.target_path = CompileOrDie(HeadPathOf(*plain->trace, h), model.dims);
  absl::StatusOr<Evaluation> own = Evaluate(model);
  ASSERT_TRUE(own.ok()) << own.status();
  // Only the rounding of scaling the trajectory by h and back.
  EXPECT_LT(own->path_error, 1e-12);
  EXPECT_EQ(own->trace_hash, plain->trace_hash);
  EXPECT_EQ(own->displacement, plain->displacement);
  EXPECT_EQ(own->head_height, plain->head_height);

  // The same path twice as big is worse, and the error is the mean distance
  // from it, worked out here from the trace.
  TargetPath big = HeadPathOf(*plain->trace, h / 2);
  model.target_path = CompileOrDie(big, model.dims);
  absl::StatusOr<Evaluation> doubled = Evaluate(model);
  ASSERT_TRUE(doubled.ok());
  const int dims = plain->trace->dims, up = dims - 1;
  const int stride = (plain->trace->node_count + 1) * dims;
  const std::vector<double>& x = plain->trace->positions;
  double sum = 0;
  for (int f = 1; f < plain->trace->frame_count(); ++f) {
    double squared = 0;
    for (int d = 0; d < dims; ++d) {
      const double head = x[static_cast<size_t>(f * stride + d)];
      const double start = d < up ? x[static_cast<size_t>(d)] : 0.0;
      const double target = start + 2 * (head - start);
      squared += (head - target) * (head - target);
    }
    sum += std::sqrt(squared);
  }
  const double expected = sum / (plain->trace->frame_count() - 1) / h;
  EXPECT_GT(expected, 0.05);
  EXPECT_NEAR(doubled->path_error, expected, 1e-9 * expected);
}

INSTANTIATE_TEST_SUITE_P(Species, PathFitnessTest,
                         ::testing::Values("walker2d", "morph3d",
                                           "vertebrate2d"));

TEST(PathFitnessTest, LanesScoreEachModelAgainstItsOwnPathBitForBit) {
  // Eight planar and eight spatial models, every other one with a path of its
  // own: EvaluateBatch's lanes give exactly the lone evaluations.
  for (const char* name : {"morph2d", "morph3d"}) {
    const Species& species = **FindSpecies(name);
    SplitMix64 rng(7);
    std::vector<Model> models;
    for (int i = 0; i < 8; ++i) {
      Model m = CompileOrDie(species, RandomGenes(species, &rng),
                             EveryStepSettings());
      if (i % 2 == 0) {
        TargetPath path;
        for (int p = 0; p < 5; ++p) {
          for (int d = 0; d < m.dims; ++d)
            path.points.push_back(rng.Uniform() * 4);
        }
        m.target_path = CompileOrDie(path, m.dims);
      }
      models.push_back(std::move(m));
    }
    std::vector<const Model*> pointers;
    for (const Model& m : models) pointers.push_back(&m);
    const auto batch = EvaluateBatch(pointers);
    for (size_t i = 0; i < models.size(); ++i) {
      absl::StatusOr<Evaluation> alone = Evaluate(models[i]);
      ASSERT_TRUE(alone.ok() && batch[i].ok()) << name << " " << i;
      EXPECT_EQ(std::bit_cast<uint64_t>(batch[i]->path_error),
                std::bit_cast<uint64_t>(alone->path_error))
          << name << " " << i;
      EXPECT_EQ(batch[i]->trace_hash, alone->trace_hash);
      EXPECT_EQ(i % 2 == 0, alone->path_error > 0) << name << " " << i;
      EvaluationOptions traced;
      traced.record_trace = true;
      absl::StatusOr<Evaluation> with_trace = Evaluate(models[i], traced);
      ASSERT_TRUE(with_trace.ok());
      EXPECT_EQ(std::bit_cast<uint64_t>(with_trace->path_error),
                std::bit_cast<uint64_t>(alone->path_error));
      absl::StatusOr<GaitReport> gait = AnalyzeGait(models[i]);
      ASSERT_TRUE(gait.ok());
      EXPECT_EQ(std::bit_cast<uint64_t>(gait->evaluation.path_error),
                std::bit_cast<uint64_t>(alone->path_error));
    }
  }
}

}  // namespace
}  // namespace evo::sim

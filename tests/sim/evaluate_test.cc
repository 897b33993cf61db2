#include "server/sim/evaluate.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/types/span.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/sim/physics2d.h"
#include "server/sim/physics3d.h"
#include "server/sim/species.h"
#include "tests/sim/test_util.h"

namespace evo::sim {

// Test names and messages print a lane path by its name.
void PrintTo(LanePath path, std::ostream* os) { *os << LanePathName(path); }
namespace {

using testing::CompileOrDie;
using ::testing::HasSubstr;
using testing::RandomGenes;
using testing::SplitMix64;

std::vector<double> SeededGenes(const Species& species, uint64_t seed) {
  SplitMix64 rng(seed);
  return RandomGenes(species, &rng);
}

TEST(HashTest, IsFnv1a64OverLittleEndianBytes) {
  // FNV-1a 64 of the 8 bytes of 1.0 (0x3ff0000000000000, little-endian: 00 ..
  // f0 3f), worked out byte by byte from the offset basis and prime.
  uint64_t expected = kFnvOffsetBasis;
  const unsigned char bytes[8] = {0, 0, 0, 0, 0, 0, 0xf0, 0x3f};
  for (unsigned char b : bytes) {
    expected ^= b;
    expected *= 0x100000001b3ULL;
  }
  const double one[] = {1.0};
  EXPECT_EQ(HashDoubles(kFnvOffsetBasis, one), expected);
  EXPECT_EQ(HashDoubles(kFnvOffsetBasis, {}), kFnvOffsetBasis);
}

TEST(EvaluateTest, RejectsBadInputNamingTheField) {
  std::vector<double> genes(17, 0.5);
  EXPECT_EQ(Evaluate("walker3d", genes, Settings{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  genes[4] = 2;
  EXPECT_THAT(Evaluate("walker2d", genes, Settings{}).status().message(),
              HasSubstr("genes[4]"));
  Settings settings;
  settings.duration_s = 1e6;
  EXPECT_THAT(Evaluate("walker2d", std::vector<double>(17, 0.5), settings)
                  .status()
                  .message(),
              HasSubstr("settings.duration_s"));
}

TEST(EvaluateTest, ANonFiniteSimulationIsAnErrorNotAFitness) {
  Phenotype p = *Express("walker2d", std::vector<double>(17, 0.5));
  for (double& l : p.body.length) l = 1e200;  // inertia overflows to infinity
  const absl::StatusOr<Evaluation> e = Evaluate(CompileOrDie(p));
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInternal);
  EXPECT_THAT(e.status().message(), HasSubstr("non-finite state at step 1"));
}

TEST(EvaluateTest, MetricsAgreeWithTheFinalState) {
  const std::vector<double> genes = SeededGenes(Walker2dSpecies(), 5);
  const Model m = CompileOrDie(Walker2dSpecies(), genes);
  State2 s = InitialState2(m);
  double head = 0;
  for (int64_t k = 0; k < m.step_count; ++k) {
    Step2(m, &s);
    head += NodePosition(s, 0).y;
  }
  const Evaluation e = *Evaluate(m);
  EXPECT_EQ(e.steps, 1200);
  EXPECT_EQ(e.displacement, s.c.x);  // c.x starts at 0
  EXPECT_EQ(e.distance, std::fabs(s.c.x));
  EXPECT_DOUBLE_EQ(e.head_height, head / 1200);
  EXPECT_FALSE(e.trace.has_value());
}

TEST(EvaluateTest, SameGenomeSameHashAndDifferentSettingsDifferentHash) {
  for (const Species* species : AllSpecies()) {
    const std::vector<double> genes = SeededGenes(*species, 9);
    const Evaluation a = *Evaluate(species->name, genes, Settings{});
    const Evaluation b = *Evaluate(species->name, genes, Settings{});
    EXPECT_EQ(a.trace_hash, b.trace_hash);
    EXPECT_EQ(a.displacement, b.displacement);
    EXPECT_EQ(a.head_height, b.head_height);
    Settings slippery;
    slippery.friction = 0.5;
    EXPECT_NE(Evaluate(species->name, genes, slippery)->trace_hash,
              a.trace_hash);
    Settings shorter;
    shorter.duration_s = 9;
    EXPECT_NE(Evaluate(species->name, genes, shorter)->trace_hash,
              a.trace_hash);
    // The frame rate only samples the motion: same motion, same hash.
    Settings filmed;
    filmed.frame_rate = 60;
    EXPECT_EQ(Evaluate(species->name, genes, filmed, {.record_trace = true})
                  ->trace_hash,
              a.trace_hash);
  }
}

// Golden trace hashes: any change in behaviour must be deliberate and show up
// here. After a deliberate change, the failure message holds the new table for
// tests/sim/golden_hashes.inc.
struct Golden {
  const char* species;
  uint64_t seed;  // genes from SplitMix64(seed); seed 0 means every gene is 0.5
  uint64_t hash;
  double displacement;
};

std::vector<double> GoldenGenes(const Golden& g) {
  const Species& species = **FindSpecies(g.species);
  if (g.seed == 0) {
    return std::vector<double>(static_cast<size_t>(species.gene_count), 0.5);
  }
  return SeededGenes(species, g.seed);
}

constexpr Golden kGolden[] = {
#include "tests/sim/golden_hashes.inc"
};

// Evaluates every golden genome under `settings`; true when each hash and
// displacement is as recorded, else false and the table that would be.
bool MatchesGolden(absl::Span<const Golden> goldens, const Settings& settings,
                   std::string* table) {
  bool all_equal = true;
  for (const Golden& g : goldens) {
    const Evaluation e = *Evaluate(g.species, GoldenGenes(g), settings);
    all_equal =
        all_equal && e.trace_hash == g.hash && e.displacement == g.displacement;
    char line[160];
    std::snprintf(line, sizeof line,
                  "    {\"%s\", %" PRIu64 ", 0x%016" PRIx64 "ULL, %a},\n",
                  g.species, g.seed, e.trace_hash, e.displacement);
    *table += line;
  }
  return all_equal;
}

TEST(EvaluateTest, GoldenTraceHashes) {
  std::string table;
  EXPECT_TRUE(MatchesGolden(kGolden, Settings{}, &table))
      << "the motion changed; if on purpose, the new table is:\n"
      << table;
}

// Evaluations share nothing: any number of threads gives the same results.
TEST(EvaluateTest, ResultsDoNotDependOnTheThreadCount) {
  std::vector<std::pair<const Species*, std::vector<double>>> genomes;
  for (int i = 0; i < 48; ++i) {
    const Species* species = AllSpecies()[static_cast<size_t>(i % 3)];
    genomes.emplace_back(species,
                         SeededGenes(*species, 100 + static_cast<uint64_t>(i)));
  }
  auto run = [&](int threads) {
    std::vector<uint64_t> hashes(genomes.size());
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&, t] {
        for (size_t i = static_cast<size_t>(t); i < genomes.size();
             i += static_cast<size_t>(threads)) {
          hashes[i] =
              Evaluate(genomes[i].first->name, genomes[i].second, Settings{})
                  ->trace_hash;
        }
      });
    }
    for (std::thread& th : pool) th.join();
    return hashes;
  };
  const std::vector<uint64_t> one = run(1);
  EXPECT_EQ(run(2), one);
  EXPECT_EQ(run(5), one);
}

TEST(EvaluateTest, TraceHasEveryFrameWithNodesAndCentreOfMass) {
  for (const Species* species : AllSpecies()) {
    const Model m = CompileOrDie(*species, SeededGenes(*species, 3));
    const Evaluation e = *Evaluate(m, {.record_trace = true});
    ASSERT_TRUE(e.trace.has_value());
    const MotionTrace& t = *e.trace;
    EXPECT_EQ(t.dims, species->dims);
    EXPECT_EQ(t.node_count, m.node_count);
    ASSERT_EQ(t.frame_count(), 301);  // 10 s at 30 fps, both ends included
    EXPECT_EQ(t.times.front(), 0.0);
    EXPECT_DOUBLE_EQ(t.times.back(), 10.0);
    EXPECT_DOUBLE_EQ(t.times[1], 4 * m.dt);
    EXPECT_EQ(t.positions.size(),
              static_cast<size_t>(301 * (m.node_count + 1) * species->dims));
    ASSERT_EQ(t.limbs.size(), static_cast<size_t>(m.limb_count));
    EXPECT_EQ(t.limbs[0], std::make_pair(0, 1));
    // The last frame's centre of mass is where the displacement says it is.
    const size_t com = static_cast<size_t>(
        (300 * (m.node_count + 1) + m.node_count) * species->dims);
    EXPECT_EQ(t.positions[com], e.displacement);
    // Frame 0 stands on the ground.
    double lowest = 1e9;
    for (int i = 0; i < m.node_count; ++i) {
      lowest = std::min(lowest, t.positions[static_cast<size_t>(
                                    i * species->dims + species->dims - 1)]);
    }
    EXPECT_NEAR(lowest, 0.0, 1e-15);
  }
  Settings odd;
  odd.frame_rate = 7;  // frames at round(k * 120 / 7) steps
  odd.duration_s = 1;
  const absl::StatusOr<Evaluation> e = Evaluate(
      "walker2d", std::vector<double>(17, 0.5), odd, {.record_trace = true});
  ASSERT_TRUE(e.ok() && e->trace.has_value());
  const std::vector<double> times = e->trace->times;
  ASSERT_EQ(times.size(), 8u);
  EXPECT_DOUBLE_EQ(times[1], 17.0 / 120.0);
}

// EvaluateBatch runs planar models in lockstep lanes; every lane must come out
// exactly as a lone evaluation through the plain (traced) loop, whatever its
// neighbours do.
// Physics version 1, version 2, or the two alternating (a batch groups lanes
// by version).
// Each with the lanes forced onto each lane path (physics2d.h): every path
// must give the lone evaluation's bits.

// A batched evaluation's metrics are the lone one's, bit for bit.
void ExpectSameMetrics(const Evaluation& batch, const Evaluation& lone,
                       const std::string& where) {
  EXPECT_EQ(batch.trace_hash, lone.trace_hash) << where;
  EXPECT_EQ(batch.displacement, lone.displacement) << where;
  EXPECT_EQ(batch.distance, lone.distance) << where;
  EXPECT_EQ(batch.head_height, lone.head_height) << where;
  EXPECT_EQ(batch.upright_displacement, lone.upright_displacement) << where;
  EXPECT_EQ(batch.motor_clock, lone.motor_clock) << where;
}

class EvaluateBatchTest
    : public ::testing::TestWithParam<std::tuple<int, LanePath>> {
 protected:
  void SetUp() override {
    if (!SetLanePath(std::get<1>(GetParam()))) {
      GTEST_SKIP() << LanePathName(std::get<1>(GetParam()))
                   << " lanes are not available on this CPU or build";
    }
  }
  void TearDown() override { SetLanePath(default_path_); }
  int Version() const { return std::get<0>(GetParam()); }

 private:
  const LanePath default_path_ = CurrentLanePath();
};

TEST_P(EvaluateBatchTest, MatchesLoneEvaluationsBitForBit) {
  std::vector<Model> models;
  SplitMix64 rng(31);
  for (int i = 0; i < 22; ++i) {
    const Species& species =
        *AllSpecies()[static_cast<size_t>(i % 7 == 3 ? 2 : i % 2)];
    const int version = Version() == 0 ? 1 + i % 2 : Version();
    Settings settings = DefaultSettings(version);
    if (i == 9) settings.duration_s = 4;           // a different step count
    if (i == 14) settings.impulse_iterations = 7;  // a different solver length
    if (i == 17) settings.muscle_strength = 1.2;   // weak: the clock yields
    models.push_back(
        CompileOrDie(species, RandomGenes(species, &rng), settings));
  }
  Phenotype exploding = *Express("walker2d", std::vector<double>(17, 0.5));
  for (double& l : exploding.body.length) l = 1e200;
  models.insert(models.begin() + 5,
                CompileOrDie(exploding, DefaultSettings(Version() == 2 ? 2 : 1)));
  std::vector<const Model*> pointers;
  for (const Model& m : models) pointers.push_back(&m);

  const std::vector<absl::StatusOr<Evaluation>> batch = EvaluateBatch(pointers);
  ASSERT_EQ(batch.size(), models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    const absl::StatusOr<Evaluation> lone =
        Evaluate(models[i], {.record_trace = true});
    ASSERT_EQ(batch[i].ok(), lone.ok()) << i;
    if (!lone.ok()) {
      EXPECT_EQ(batch[i].status(), lone.status());
      continue;
    }
    ExpectSameMetrics(*batch[i], *lone, absl::StrCat(i));
    EXPECT_EQ(batch[i]->steps, lone->steps) << i;
    EXPECT_FALSE(batch[i]->trace.has_value());
    // AnalyzeGait reports on exactly the same motion.
    const absl::StatusOr<GaitReport> gait = AnalyzeGait(models[i]);
    ASSERT_TRUE(gait.ok()) << gait.status();
    EXPECT_EQ(gait->evaluation.trace_hash, lone->trace_hash) << i;
    EXPECT_EQ(gait->evaluation.upright_displacement,
              lone->upright_displacement)
        << i;
  }
  EXPECT_FALSE(batch[5].ok());
}

// Spatial figures in lane groups of up to kMaxLanes3: every lane's results
// are a lone evaluation's, bit for bit, with different solver lengths, weak
// muscles (lanes retrying different numbers of times) and an exploding
// figure in one group.
TEST(EvaluateBatchTest, SpatialLanesMatchLoneEvaluationsBitForBit) {
  for (int version : {1, 2}) {
    std::vector<Model> models;
    std::vector<bool> weak;
    SplitMix64 rng(47 + static_cast<uint64_t>(version));
    for (int i = 0; i < 19; ++i) {
      Settings settings = DefaultSettings(version);
      settings.duration_s = 3;
      if (i % 5 == 1) settings.impulse_iterations = 2 + i % 7;
      weak.push_back(i % 4 == 2);
      if (weak.back()) settings.muscle_strength = 1.1;  // the clock yields
      if (i % 6 == 3) settings.friction = 0.3;
      models.push_back(CompileOrDie(
          Morph3dSpecies(), RandomGenes(Morph3dSpecies(), &rng), settings));
    }
    Phenotype exploding =
        *Express("morph3d", RandomGenes(Morph3dSpecies(), &rng));
    for (double& l : exploding.body.length) l = 1e200;
    Settings short_run = DefaultSettings(version);
    short_run.duration_s = 3;
    models.insert(models.begin() + 3, CompileOrDie(exploding, short_run));
    weak.insert(weak.begin() + 3, false);
    std::vector<const Model*> pointers;
    for (const Model& m : models) pointers.push_back(&m);
    const std::vector<absl::StatusOr<Evaluation>> batch =
        EvaluateBatch(pointers);
    ASSERT_EQ(batch.size(), models.size());
    EXPECT_FALSE(batch[3].ok());
    for (size_t i = 0; i < models.size(); ++i) {
      const absl::StatusOr<Evaluation> lone =
          Evaluate(models[i], {.record_trace = true});
      ASSERT_EQ(batch[i].ok(), lone.ok()) << i;
      if (!lone.ok()) {
        EXPECT_EQ(batch[i].status(), lone.status());
        continue;
      }
      ExpectSameMetrics(*batch[i], *lone, absl::StrCat(version, " ", i));
      if (version == 2 && weak[i]) {
        EXPECT_LT(lone->motor_clock, 1.0) << i;
      }
      const absl::StatusOr<GaitReport> gait = AnalyzeGait(models[i]);
      ASSERT_TRUE(gait.ok()) << gait.status();
      EXPECT_EQ(gait->evaluation.trace_hash, lone->trace_hash) << i;
    }
  }
}

int pauses = 0;  // PausePoint's count (the pause point takes no context)
void CountPause() { ++pauses; }

// The pause point is called once every pause_every_steps steps (lockstep
// steps for a lane group) and changes nothing in the results.
TEST(EvaluateTest, PausePointIsCalledEveryNStepsAndChangesNothing) {
  const EvaluationOptions paused{.pause = &CountPause, .pause_every_steps = 100};
  for (const char* name : {"walker2d", "morph3d"}) {
    for (int version : {1, 2}) {
      const Species& species = *FindSpecies(name).value();
      const Model model = CompileOrDie(species, SeededGenes(species, 7),
                                       DefaultSettings(version));
      pauses = 0;
      const absl::StatusOr<Evaluation> with = Evaluate(model, paused);
      EXPECT_EQ(pauses, model.step_count / 100) << name;
      const absl::StatusOr<Evaluation> without = Evaluate(model);
      ASSERT_TRUE(with.ok() && without.ok());
      EXPECT_EQ(with->trace_hash, without->trace_hash) << name;
      EXPECT_EQ(with->displacement, without->displacement) << name;
      EXPECT_EQ(with->upright_displacement, without->upright_displacement);
    }
  }
  // Three walkers in one lane group: one count for their lockstep steps.
  const Species& walker = *FindSpecies("walker2d").value();
  std::vector<Model> models;
  for (uint64_t seed : {1, 2, 3}) {
    models.push_back(CompileOrDie(walker, SeededGenes(walker, seed),
                                  DefaultSettings(2)));
  }
  const std::vector<const Model*> pointers = {&models[0], &models[1],
                                              &models[2]};
  pauses = 0;
  const std::vector<absl::StatusOr<Evaluation>> batch =
      EvaluateBatch(pointers, paused);
  EXPECT_EQ(pauses, models[0].step_count / 100);
  const std::vector<absl::StatusOr<Evaluation>> plain = EvaluateBatch(pointers);
  for (size_t i = 0; i < batch.size(); ++i) {
    ASSERT_TRUE(batch[i].ok() && plain[i].ok());
    EXPECT_EQ(batch[i]->trace_hash, plain[i]->trace_hash) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(
    PhysicsVersionsAndLanePaths, EvaluateBatchTest,
    ::testing::Combine(::testing::Values(1, 2, 0),
                       ::testing::Values(LanePath::kBaseline, LanePath::kAvx2)),
    [](const ::testing::TestParamInfo<std::tuple<int, LanePath>>& info) {
      const int version = std::get<0>(info.param);
      return absl::StrCat(version == 0 ? std::string("Mixed")
                                       : absl::StrCat("V", version),
                          "_", LanePathName(std::get<1>(info.param)));
    });

// Version 2's golden hashes (docs/model.md 7), as GoldenTraceHashes does for
// version 1.
constexpr Golden kGoldenV2[] = {
#include "tests/sim/golden_hashes_v2.inc"
};

TEST(EvaluateTest, GoldenTraceHashesOfPhysicsVersion2) {
  std::string table;
  EXPECT_TRUE(MatchesGolden(kGoldenV2, DefaultSettings(2), &table))
      << "version 2's motion changed; if on purpose, the new table is:\n"
      << table;
}

// The two versions are different physics: no genome moves the same in both.
// The golden genomes of both versions through EvaluateBatch's lanes, on every
// lane path this CPU has: each gives the golden hash and displacement.
TEST(EvaluateTest, GoldenTraceHashesOnEveryLanePath) {
  const LanePath default_path = CurrentLanePath();
  int paths_run = 0;
  for (LanePath path : {LanePath::kBaseline, LanePath::kAvx2}) {
    if (!SetLanePath(path)) {
      std::printf("[ NOTE     ] %s lanes are not available here\n",
                  LanePathName(path));
      continue;
    }
    ++paths_run;
    for (int version : {1, 2}) {
      const absl::Span<const Golden> goldens =
          version == 1 ? absl::Span<const Golden>(kGolden) : kGoldenV2;
      std::vector<Model> models;
      for (const Golden& g : goldens) {
        models.push_back(CompileOrDie(**FindSpecies(g.species), GoldenGenes(g),
                                      DefaultSettings(version)));
      }
      std::vector<const Model*> pointers;
      for (const Model& m : models) pointers.push_back(&m);
      const std::vector<absl::StatusOr<Evaluation>> batch =
          EvaluateBatch(pointers);
      for (size_t i = 0; i < goldens.size(); ++i) {
        ASSERT_TRUE(batch[i].ok()) << batch[i].status();
        EXPECT_EQ(batch[i]->trace_hash, goldens[i].hash)
            << LanePathName(path) << " v" << version << " " << i;
        EXPECT_EQ(batch[i]->displacement, goldens[i].displacement)
            << LanePathName(path) << " v" << version << " " << i;
      }
    }
  }
  SetLanePath(default_path);
  EXPECT_GE(paths_run, 1);
}

// Many spatial figures, both versions and three sets of settings, one at a
// time and through EvaluateBatch: a wider net than the golden genomes for any
// change to the 3D step, whose lanes must give exactly these bits. After a
// deliberate change, the failure message holds the new
// tests/sim/golden_hashes_3d.inc.
struct Golden3d {
  int version;
  int variant;  // WideSettings3d
  uint64_t seed;
  uint64_t hash;
  double displacement;
};

constexpr Golden3d kGolden3d[] = {
#include "tests/sim/golden_hashes_3d.inc"
};

Settings WideSettings3d(int version, int variant) {
  Settings s = DefaultSettings(version);
  s.duration_s = 4;
  if (variant == 1) {
    s.friction = 0.4;
    s.restitution = 0.6;
    s.impulse_iterations = 7;
  } else if (variant == 2) {
    s.steps_per_second = 200;
    s.gravity = 5;
    s.muscle_strength = 6;
  }
  return s;
}

TEST(EvaluateTest, ManySpatialFiguresKeepTheirHashes) {
  std::vector<Model> models;
  std::string table;
  bool all_equal = true;
  for (int version : {1, 2}) {
    for (uint64_t seed = 1; seed <= 24; ++seed) {
      const int variant = static_cast<int>(seed % 3);
      models.push_back(CompileOrDie(Morph3dSpecies(),
                                    SeededGenes(Morph3dSpecies(), 3000 + seed),
                                    WideSettings3d(version, variant)));
      const Evaluation e = *Evaluate(models.back());
      char line[160];
      std::snprintf(line, sizeof line,
                    "    {%d, %d, %" PRIu64 ", 0x%016" PRIx64 "ULL, %a},\n",
                    version, variant, seed, e.trace_hash, e.displacement);
      table += line;
      const size_t i = models.size() - 1;
      all_equal = all_equal && i < std::size(kGolden3d) &&
                  kGolden3d[i].hash == e.trace_hash &&
                  kGolden3d[i].displacement == e.displacement;
    }
  }
  EXPECT_TRUE(all_equal) << "the 3D motion changed; if on purpose, the new "
                            "table is:\n"
                         << table;
  ASSERT_EQ(models.size(), std::size(kGolden3d));
  std::vector<const Model*> pointers;
  for (const Model& m : models) pointers.push_back(&m);
  const std::vector<absl::StatusOr<Evaluation>> batch = EvaluateBatch(pointers);
  for (size_t i = 0; i < models.size(); ++i) {
    ASSERT_TRUE(batch[i].ok()) << batch[i].status();
    EXPECT_EQ(batch[i]->trace_hash, kGolden3d[i].hash) << i;
    EXPECT_EQ(batch[i]->displacement, kGolden3d[i].displacement) << i;
  }
}

TEST(EvaluateTest, PhysicsVersionsGiveDifferentMotion) {
  for (const Species* species : AllSpecies()) {
    const std::vector<double> genes = SeededGenes(*species, 5);
    const Evaluation v1 = *Evaluate(species->name, genes, DefaultSettings(1));
    const Evaluation v2 = *Evaluate(species->name, genes, DefaultSettings(2));
    EXPECT_NE(v1.trace_hash, v2.trace_hash) << species->name;
    EXPECT_EQ(v1.motor_clock, 1.0);
    EXPECT_GT(v2.motor_clock, 0.0);
    EXPECT_LE(v2.motor_clock, 1.0);
  }
}

// UPRIGHT_DISPLACEMENT counts every step with a bar of 0 and no step with a
// bar above the figure; it changes no motion.
TEST(EvaluateTest, UprightDisplacementCountsStepsWithTheHeadUp) {
  const std::vector<double> genes = SeededGenes(Walker2dSpecies(), 8);
  for (int version : {1, 2}) {
    Settings all = DefaultSettings(version), none = all, half = all;
    all.upright_fraction = 0.0;
    none.upright_fraction = 1.0;
    const Evaluation a = *Evaluate("walker2d", genes, all);
    const Evaluation n = *Evaluate("walker2d", genes, none);
    const Evaluation h = *Evaluate("walker2d", genes, half);
    EXPECT_NEAR(a.upright_displacement, a.displacement, 1e-12);
    EXPECT_EQ(a.trace_hash, n.trace_hash);
    EXPECT_EQ(a.trace_hash, h.trace_hash);
    EXPECT_NE(n.upright_displacement, a.upright_displacement);
  }
}

// Locomotion is possible: some random walker moves its centre of mass over 1 m
// in 10 s.
TEST(EvaluateTest, SomeRandomWalkerTravelsOverOneMetre) {
  SplitMix64 rng(2026);
  double best = 0;
  int movers = 0;
  for (int n = 0; n < 2000; ++n) {
    const Evaluation e =
        *Evaluate("walker2d", RandomGenes(Walker2dSpecies(), &rng), Settings{});
    best = std::max(best, e.distance);
    if (e.distance > 1.0) ++movers;
  }
  RecordProperty("best_distance_m", std::to_string(best));
  RecordProperty("walkers_over_1m", std::to_string(movers));
  std::printf("best of 2000 random walker2d: %.3f m in 10 s; %d over 1 m\n",
              best, movers);
  EXPECT_GT(best, 1.0);
}

// The muscle-strength cap keeps kicking figures from launching themselves.
template <typename State, State (*Start)(const Model&),
          void (*Advance)(const Model&, State*, StepReport*)>
double HighestNode(const Model& m, double (*height)(const State&, int)) {
  State s = Start(m);
  double highest = 0;
  for (int64_t k = 0; k < m.step_count; ++k) {
    Advance(m, &s, nullptr);
    for (int i = 0; i < m.node_count; ++i)
      highest = std::max(highest, height(s, i));
  }
  return highest;
}

State2 Start2(const Model& m) { return InitialState2(m); }
State3 Start3(const Model& m) { return InitialState3(m); }

TEST(EvaluateTest, MuscleCapKeepsRandomFiguresBelowTenMetres) {
  SplitMix64 rng(77);
  double highest2 = 0, highest3 = 0;
  for (int n = 0; n < 2000; ++n) {
    const Model m2 =
        CompileOrDie(Morph2dSpecies(), RandomGenes(Morph2dSpecies(), &rng));
    highest2 = std::max(highest2, HighestNode<State2, Start2, Step2>(
                                      m2, [](const State2& s, int i) {
                                        return NodePosition(s, i).y;
                                      }));
    const Model m3 =
        CompileOrDie(Morph3dSpecies(), RandomGenes(Morph3dSpecies(), &rng));
    highest3 = std::max(highest3, HighestNode<State3, Start3, Step3>(
                                      m3, [](const State3& s, int i) {
                                        return NodePosition(s, i).z;
                                      }));
  }
  RecordProperty("highest_morph2d_m", std::to_string(highest2));
  RecordProperty("highest_morph3d_m", std::to_string(highest3));
  std::printf("highest node of 2000 morph2d: %.3f m; of 2000 morph3d: %.3f m\n",
              highest2, highest3);
  EXPECT_LT(highest2, 10.0);
  EXPECT_LT(highest3, 10.0);
}

}  // namespace
}  // namespace evo::sim

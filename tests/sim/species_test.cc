#include "server/sim/species.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/sim/evaluate.h"
#include "server/sim/math.h"
#include "server/sim/model.h"
#include "server/sim/physics3d.h"
#include "tests/sim/test_util.h"

namespace evo::sim {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(SpeciesTest, RegistryHasTheFiveSpeciesWithTheirGeneCounts) {
  ASSERT_EQ(AllSpecies().size(), 5u);
  EXPECT_EQ(AllSpecies()[0]->name, "walker2d");
  EXPECT_EQ((*FindSpecies("walker2d"))->gene_count, 17);
  EXPECT_EQ((*FindSpecies("morph2d"))->gene_count, 32);
  EXPECT_EQ((*FindSpecies("morph3d"))->gene_count, 52);
  EXPECT_EQ((*FindSpecies("morph3d"))->dims, 3);
  EXPECT_EQ((*FindSpecies("vertebrate2d"))->gene_count, 53);
  EXPECT_EQ((*FindSpecies("vertebrate2d"))->dims, 2);
  EXPECT_EQ((*FindSpecies("vertebrate3d"))->gene_count, 93);
  EXPECT_EQ((*FindSpecies("vertebrate3d"))->dims, 3);
}

TEST(SpeciesTest, UnknownSpeciesIsRejectedByName) {
  absl::StatusOr<const Species*> s = FindSpecies("vertebrate");
  EXPECT_EQ(s.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(s.status().message(), HasSubstr("\"vertebrate\""));
  EXPECT_THAT(s.status().message(),
              HasSubstr("walker2d, morph2d, morph3d, vertebrate2d, "
                        "vertebrate3d"));
  std::vector<double> genes(17, 0.5);
  absl::StatusOr<Phenotype> p = Express("Walker2d", genes);
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
}

struct BadGenome {
  const char* label;
  int length;
  int bad_index;  // -1: none
  double bad_value;
  const char* expected;
};

class InvalidGenomeTest : public ::testing::TestWithParam<BadGenome> {};

TEST_P(InvalidGenomeTest, IsRejectedWithTheOffendingIndex) {
  const BadGenome& c = GetParam();
  for (const Species* species : AllSpecies()) {
    const int length = c.length < 0 ? species->gene_count : c.length;
    std::vector<double> genes(static_cast<size_t>(length), 0.5);
    if (c.bad_index >= 0) genes[static_cast<size_t>(c.bad_index)] = c.bad_value;
    const absl::Status status = ValidateGenes(*species, genes);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << c.label;
    EXPECT_THAT(status.message(), HasSubstr(c.expected)) << c.label;
    EXPECT_EQ(Express(species->name, genes).status().code(),
              absl::StatusCode::kInvalidArgument);
  }
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

INSTANTIATE_TEST_SUITE_P(
    AllKinds, InvalidGenomeTest,
    ::testing::Values(
        BadGenome{"Empty", 0, -1, 0, "genes has 0 values"},
        BadGenome{"Short", 16, -1, 0, "genes has 16 values"},
        BadGenome{"Long", 200, -1, 0, "genes has 200 values"},
        BadGenome{"NaN", -1, 5, kNaN, "genes[5] is nan"},
        BadGenome{"PlusInf", -1, 3, kInf, "genes[3] is inf"},
        BadGenome{"MinusInf", -1, 0, -kInf, "genes[0] is -inf"},
        BadGenome{"Negative", -1, 7, -0.001, "genes[7] is -0.001"},
        BadGenome{"AboveOne", -1, 16, 1.0000001, "genes[16] is 1"},
        BadGenome{"Huge", -1, 2, 1e300, "genes[2] is 1e+300"}),
    [](const ::testing::TestParamInfo<BadGenome>& info) {
      return std::string(info.param.label);
    });

TEST(SpeciesTest, BoundaryGenesAreValid) {
  for (const Species* species : AllSpecies()) {
    std::vector<double> zeros(static_cast<size_t>(species->gene_count), 0.0);
    std::vector<double> ones(static_cast<size_t>(species->gene_count), 1.0);
    EXPECT_TRUE(Express(species->name, zeros).ok()) << species->name;
    EXPECT_TRUE(Express(species->name, ones).ok()) << species->name;
  }
}

TEST(Walker2dTest, IsAFiveLimbChainOfTwentyCentimetreLimbs) {
  std::vector<double> g(17, 0.0);
  // Joint 2 (drives limb 3): amplitude 45 deg, phase pi, on, rest +45 deg.
  g[8] = 0.5;
  g[9] = 0.5;
  g[10] = 0.5;
  g[11] = 0.75;
  g[16] = 1.0;  // rate 2.5 Hz
  const Phenotype p = *Express("walker2d", g);
  EXPECT_EQ(p.body.dims, 2);
  EXPECT_THAT(p.body.parent, ElementsAre(0, 1, 2, 3, 4));
  EXPECT_THAT(p.body.length, ElementsAre(0.2, 0.2, 0.2, 0.2, 0.2));
  EXPECT_THAT(p.body.mass, ElementsAre(0.2, 0.2, 0.2, 0.2, 0.2));
  EXPECT_DOUBLE_EQ(p.motor.rate_hz, 2.5);
  const Motor& m = p.motor.pitch[3];
  EXPECT_DOUBLE_EQ(m.amplitude, kPi / 4);
  EXPECT_DOUBLE_EQ(m.phase, kPi);
  EXPECT_TRUE(m.on);
  EXPECT_DOUBLE_EQ(m.rest, kPi / 4);
  EXPECT_FALSE(p.motor.pitch[1].on);
  EXPECT_DOUBLE_EQ(p.motor.pitch[1].rest, -kPi / 2);  // rest gene 0 -> -90 deg
  EXPECT_TRUE(p.motor.yaw.empty());
}

// A length-series value v with 0.1 + v * 0.3 == 0.2 exactly, found among the
// doubles next to 1/3.
double ValueGivingTwentyCentimetres() {
  double v = 1.0 / 3.0;
  for (int i = 0; i < 64; ++i) v = std::nextafter(v, 0.0);
  for (int i = 0; i < 128; ++i, v = std::nextafter(v, 1.0)) {
    if (0.1 + v * (0.4 - 0.1) == 0.2) return v;
  }
  ADD_FAILURE() << "no value maps to exactly 0.2 m";
  return 1.0 / 3.0;
}

// docs/model.md 3.2: walker2d's shape is the morph2d body with n = 5, chain parents
// and 0.2 m limbs. A morph2d genome built to match gives the same phenotype,
// bit for bit, and therefore the same trace hash.
TEST(Walker2dTest, EqualsTheMatchingMorph2d) {
  const double amplitude = 0.3, phase = 0.7, on = 0.8, rate = 0.35;
  std::vector<double> walker(17);
  for (int j = 0; j < 4; ++j) {
    walker[static_cast<size_t>(4 * j + 0)] = amplitude;
    walker[static_cast<size_t>(4 * j + 1)] = phase;
    walker[static_cast<size_t>(4 * j + 2)] = on;
    walker[static_cast<size_t>(4 * j + 3)] = 0.5;  // rest 0 deg
  }
  walker[16] = rate;
  std::vector<double> morph(32);
  morph[0] = 3.5 / 11.0;  // n = 2 + int(g, 11) = 5
  testing::SetConstantSeries(&morph, 1,
                             0.9);  // p_k = min(k, floor(0.9 (k+1))) = k
  testing::SetConstantSeries(&morph, 6, ValueGivingTwentyCentimetres());
  testing::SetConstantSeries(&morph, 11, 0.5);  // rest -150 + 300 * 0.5 = 0 deg
  testing::SetConstantSeries(&morph, 16, amplitude);
  testing::SetConstantSeries(&morph, 21, phase);
  testing::SetConstantSeries(&morph, 26, on);
  morph[31] = rate;

  const Phenotype w = *Express("walker2d", walker);
  const Phenotype m = *Express("morph2d", morph);
  EXPECT_EQ(w.body.parent, m.body.parent);
  EXPECT_EQ(w.body.length, m.body.length);
  EXPECT_EQ(w.body.mass, m.body.mass);
  EXPECT_EQ(w.motor.rate_hz, m.motor.rate_hz);
  for (int k = 1; k < 5; ++k) {
    const Motor& a = w.motor.pitch[static_cast<size_t>(k)];
    const Motor& b = m.motor.pitch[static_cast<size_t>(k)];
    EXPECT_EQ(a.rest, b.rest);
    EXPECT_EQ(a.amplitude, b.amplitude);
    EXPECT_EQ(a.phase, b.phase);
    EXPECT_EQ(a.on, b.on);
  }
  Settings two_seconds;
  two_seconds.duration_s = 2;
  EXPECT_EQ(Evaluate("walker2d", walker, two_seconds)->trace_hash,
            Evaluate("morph2d", morph, two_seconds)->trace_hash);
}

TEST(Morph2dTest, DecodesLimbCountParentsLengthsAndMotors) {
  std::vector<double> g(32, 0.0);
  g[0] = 1.0;  // n = 2 + int(1.0, 11) = 12
  // Parent series: period 1, value 0 -> every limb hangs from node 0.
  testing::SetConstantSeries(&g, 1, 0.0);
  // Length series: period 8, start 0, step 1, low 0, high 1: v_j = (j mod 8)
  // / 8.
  g[6] = 1.0;
  g[7] = 0.0;
  g[8] = 0.13;
  g[9] = 0.0;
  g[10] = 1.0;
  testing::SetConstantSeries(&g, 11, 1.0);   // rest 150 deg
  testing::SetConstantSeries(&g, 16, 1.0);   // amplitude 90 deg
  testing::SetConstantSeries(&g, 21, 0.25);  // phase pi/2
  testing::SetConstantSeries(&g, 26, 0.5);   // on (>= 0.5)
  g[31] = 0.0;                               // 0.25 Hz
  const Phenotype p = *Express("morph2d", g);
  ASSERT_EQ(p.body.limb_count(), 12);
  for (int k = 0; k < 12; ++k)
    EXPECT_EQ(p.body.parent[static_cast<size_t>(k)], 0);
  for (int k = 1; k < 12; ++k) {
    EXPECT_DOUBLE_EQ(p.body.length[static_cast<size_t>(k)],
                     0.1 + 0.3 * (k % 8) / 8.0);
    const Motor& m = p.motor.pitch[static_cast<size_t>(k)];
    EXPECT_DOUBLE_EQ(m.rest, 150 * kDegToRad);
    EXPECT_DOUBLE_EQ(m.amplitude, kPi / 2);
    EXPECT_DOUBLE_EQ(m.phase, kPi / 2);
    EXPECT_TRUE(m.on);
  }
  // Limb 0 takes the series value for j = n = 12: (12 mod 8) / 8 = 0.5.
  EXPECT_DOUBLE_EQ(p.body.length[0], 0.1 + 0.3 * 0.5);
  EXPECT_DOUBLE_EQ(p.motor.rate_hz, 0.25);
}

TEST(Morph2dTest, ParentsFollowTheParentRule) {
  std::vector<double> g(32, 0.5);
  g[0] = 0.99;  // 12 limbs
  // Parent series values v_j = (j mod 8) / 8: p_k = min(k, floor(v (k + 1))).
  g[1] = 1.0;
  g[2] = 0.0;
  g[3] = 0.13;
  g[4] = 0.0;
  g[5] = 1.0;
  const Phenotype p = *Express("morph2d", g);
  for (int k = 1; k < 12; ++k) {
    const double v = (k % 8) / 8.0;
    EXPECT_EQ(p.body.parent[static_cast<size_t>(k)],
              std::min(k, static_cast<int>(std::floor(v * (k + 1)))))
        << "limb " << k;
  }
}

TEST(Morph3dTest, DecodesBothAxes) {
  std::vector<double> g(52, 0.0);
  g[0] = 0.0;                                // n = 2
  testing::SetConstantSeries(&g, 11, 1.0);   // rest pitch 90 deg
  testing::SetConstantSeries(&g, 16, 0.25);  // rest yaw -90 deg
  testing::SetConstantSeries(&g, 21, 0.5);   // pitch amplitude 45 deg
  testing::SetConstantSeries(&g, 26, 1.0);   // yaw amplitude 90 deg
  testing::SetConstantSeries(&g, 31, 0.5);   // pitch phase pi
  testing::SetConstantSeries(&g, 36, 0.0);   // yaw phase 0
  testing::SetConstantSeries(&g, 41, 0.49);  // pitch off
  testing::SetConstantSeries(&g, 46, 0.5);   // yaw on
  g[51] = 0.5;                               // 1.375 Hz
  const Phenotype p = *Express("morph3d", g);
  EXPECT_EQ(p.body.dims, 3);
  ASSERT_EQ(p.body.limb_count(), 2);
  ASSERT_EQ(p.motor.yaw.size(), 2u);
  const Motor& pitch = p.motor.pitch[1];
  const Motor& yaw = p.motor.yaw[1];
  EXPECT_DOUBLE_EQ(pitch.rest, kPi / 2);
  EXPECT_DOUBLE_EQ(yaw.rest, -kPi / 2);
  EXPECT_DOUBLE_EQ(pitch.amplitude, kPi / 4);
  EXPECT_DOUBLE_EQ(yaw.amplitude, kPi / 2);
  EXPECT_DOUBLE_EQ(pitch.phase, kPi);
  EXPECT_DOUBLE_EQ(yaw.phase, 0.0);
  EXPECT_FALSE(pitch.on);
  EXPECT_TRUE(yaw.on);
  EXPECT_DOUBLE_EQ(p.motor.rate_hz, 1.375);
}

// A series stepping 1 through a period of 4 from 0 to 1: values 1/4, 2/4,
// 3/4, 0, 1/4, ... (docs/model.md 1.3).
void SetWaveSeries(std::vector<double>* g, int first) {
  (*g)[static_cast<size_t>(first)] = 0.375;    // period 1 + int(8 * 0.375) = 4
  (*g)[static_cast<size_t>(first + 1)] = 0.0;  // start 0
  (*g)[static_cast<size_t>(first + 2)] = 0.3;  // step int(4 * 0.3) = 1
  (*g)[static_cast<size_t>(first + 3)] = 0.0;  // low
  (*g)[static_cast<size_t>(first + 4)] = 1.0;  // high
}

// docs/model.md 3.4: N segments of a spine limb and two legs; the legs of
// segment s hang from the spine's far end, node 3s + 1.
TEST(VertebrateTest, IsASpineOfSegmentsEachWithAPairOfLegs) {
  for (const Species* species :
       {&Vertebrate2dSpecies(), &Vertebrate3dSpecies()}) {
    std::vector<double> g(static_cast<size_t>(species->gene_count), 0.5);
    g[0] = 0.7;                              // N = 2 + int(5 * 0.7) = 5
    testing::SetConstantSeries(&g, 1, 0.5);  // spine 0.25 m
    testing::SetConstantSeries(&g, 6, 0.0);  // legs 0.1 m
    const Phenotype p = *Express(species->name, g);
    ASSERT_EQ(p.body.limb_count(), 15) << species->name;
    EXPECT_EQ(p.body.dims, species->dims);
    for (int s = 0; s < 5; ++s) {
      const size_t k = static_cast<size_t>(3 * s);
      EXPECT_EQ(p.body.parent[k], s == 0 ? 0 : 3 * s - 2) << s;
      EXPECT_EQ(p.body.parent[k + 1], 3 * s + 1) << s;
      EXPECT_EQ(p.body.parent[k + 2], 3 * s + 1) << s;
      EXPECT_DOUBLE_EQ(p.body.length[k], 0.25);
      EXPECT_DOUBLE_EQ(p.body.length[k + 1], 0.1);
      EXPECT_DOUBLE_EQ(p.body.mass[k + 2], 0.1);
    }
    EXPECT_TRUE(ValidatePhenotype(p).ok());
  }
  std::vector<double> two(53, 0.0);  // N = 2
  EXPECT_EQ(Express("vertebrate2d", two)->body.limb_count(), 6);
  std::vector<double> six(93, 1.0);  // N = 2 + min(4, int(5)) = 6
  EXPECT_EQ(Express("vertebrate3d", six)->body.limb_count(), 18);
}

// The series run along the spine: a stepping phase series puts successive
// spine joints a quarter period apart (a travelling wave), and each pair's
// right leg is its left leg the offset gene's phase later.
TEST(VertebrateTest, SeriesRunAlongTheSpineAndTheRightLegFollowsTheLeft) {
  std::vector<double> g(53, 0.5);
  g[0] = 1.0;                                // N = 6
  testing::SetConstantSeries(&g, 11, 0.5);   // spine rest 0 deg
  testing::SetConstantSeries(&g, 16, 0.5);   // spine amplitude 15 deg
  SetWaveSeries(&g, 21);                     // spine phases
  testing::SetConstantSeries(&g, 26, 1.0);   // spine joints on
  testing::SetConstantSeries(&g, 31, 0.25);  // leg rest -120 deg
  SetWaveSeries(&g, 41);                     // leg phases
  g[51] = 0.5;                               // right legs half a period later
  const Phenotype p = *Express("vertebrate2d", g);
  ASSERT_EQ(p.body.limb_count(), 18);
  const double quarter[] = {0.25, 0.5, 0.75, 0.0, 0.25, 0.5};
  for (int s = 0; s < 6; ++s) {
    const size_t k = static_cast<size_t>(3 * s);
    if (s > 0) {
      const Motor& spine = p.motor.pitch[k];
      EXPECT_DOUBLE_EQ(spine.phase, kTwoPi * quarter[s - 1]) << s;
      EXPECT_DOUBLE_EQ(spine.amplitude, 15.0 * kDegToRad);
      EXPECT_DOUBLE_EQ(spine.rest, 0.0);
      EXPECT_TRUE(spine.on);
    }
    const Motor& left = p.motor.pitch[k + 1];
    const Motor& right = p.motor.pitch[k + 2];
    EXPECT_DOUBLE_EQ(left.phase, kTwoPi * quarter[s]) << s;
    EXPECT_DOUBLE_EQ(left.rest, -120.0 * kDegToRad);
    EXPECT_DOUBLE_EQ(right.phase, left.phase + kPi) << s;
    EXPECT_EQ(right.rest, left.rest);
    EXPECT_EQ(right.amplitude, left.amplitude);
    EXPECT_EQ(right.on, left.on);
  }
}

// In 3D the right leg is the left one mirrored through the spine's vertical
// plane: with a straight, unturning spine and no phase offset, every right
// foot is its left foot's mirror image at every instant.
TEST(VertebrateTest, The3dRightLegMirrorsTheLeft) {
  std::vector<double> g(93, 0.5);
  g[0] = 0.5;                               // N = 4
  testing::SetConstantSeries(&g, 11, 0.5);  // spine rest pitch 0
  testing::SetConstantSeries(&g, 16, 0.5);  // spine rest yaw 0
  testing::SetConstantSeries(&g, 46, 0.0);  // spine yaw off
  SetWaveSeries(&g, 31);                    // spine pitch phases: a wave
  testing::SetConstantSeries(&g, 41, 1.0);  // spine pitch on
  SetWaveSeries(&g, 71);                    // leg pitch phases
  SetWaveSeries(&g, 76);                    // leg yaw phases
  testing::SetConstantSeries(&g, 81, 1.0);  // leg pitch on
  testing::SetConstantSeries(&g, 86, 1.0);  // leg yaw on
  g[91] = 0.0;                              // no offset
  const Phenotype p = *Express("vertebrate3d", g);
  const Model m = *Compile(p, Settings{});
  double widest = 0.0;
  for (double t : {0.0, 0.13, 0.71, 1.9}) {
    Shape3 shape;
    ComputeShape3(m, t, &shape);
    // Body frame offsets from the centre of mass; the mirror is y -> 2 c_y - y
    // in body coordinates, where c_y = 0 for a symmetric figure.
    for (int s = 0; s < 4; ++s) {
      const Vec3 left = shape.node[static_cast<size_t>(3 * s + 2)];
      const Vec3 right = shape.node[static_cast<size_t>(3 * s + 3)];
      EXPECT_NEAR(right.x, left.x, 1e-12) << t << " " << s;
      EXPECT_NEAR(right.y, -left.y, 1e-12) << t << " " << s;
      EXPECT_NEAR(right.z, left.z, 1e-12) << t << " " << s;
      widest = std::max(widest, std::fabs(left.y));
    }
  }
  EXPECT_GT(widest, 0.02);  // the legs do stand apart
}

TEST(PhenotypeTest, ValidationNamesTheField) {
  Phenotype p = *Express("walker2d", std::vector<double>(17, 0.5));
  EXPECT_TRUE(ValidatePhenotype(p).ok());
  Phenotype bad = p;
  bad.body.parent[3] = 4;
  EXPECT_THAT(ValidatePhenotype(bad).message(), HasSubstr("body.parent[3]"));
  bad = p;
  bad.body.length[2] = 0;
  EXPECT_THAT(ValidatePhenotype(bad).message(), HasSubstr("body.length[2]"));
  bad = p;
  bad.body.dims = 4;
  EXPECT_THAT(ValidatePhenotype(bad).message(), HasSubstr("body.dims"));
  bad = p;
  bad.motor.pitch[1].amplitude = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ValidatePhenotype(bad).message(), HasSubstr("motor.pitch[1]"));
  bad = p;
  bad.motor.yaw.resize(5);
  EXPECT_THAT(ValidatePhenotype(bad).message(), HasSubstr("motor.yaw"));
}

}  // namespace
}  // namespace evo::sim

#include "server/evolution/transplant.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/sim/series.h"
#include "server/sim/species.h"

namespace evo::evolution {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = 3.14159265358979323846 / 180;

// SplitMix64: reproducible test genomes.
class Genes {
 public:
  explicit Genes(uint64_t seed) : state_(seed) {}
  std::vector<double> Of(const sim::Species& species) {
    std::vector<double> g(static_cast<size_t>(species.gene_count));
    for (double& v : g) v = Uniform();
    return g;
  }

 private:
  double Uniform() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }
  uint64_t state_;
};

sim::Phenotype Express(const sim::Species& s, const std::vector<double>& g) {
  absl::StatusOr<sim::Phenotype> p = sim::Express(s.name, g);
  EXPECT_TRUE(p.ok()) << p.status();
  return *p;
}

std::vector<double> Transplant(const sim::Species& body,
                               const std::vector<double>& body_genes,
                               const sim::Species& motor,
                               const std::vector<double>& motor_genes) {
  absl::StatusOr<std::vector<double>> child =
      TransplantMotor(body, body_genes, motor, motor_genes);
  EXPECT_TRUE(child.ok()) << child.status();
  return child.ok() ? *child : std::vector<double>{};
}

void ExpectSameBody(const sim::Body& a, const sim::Body& b) {
  EXPECT_EQ(a.dims, b.dims);
  EXPECT_EQ(a.parent, b.parent);
  EXPECT_EQ(a.length, b.length);
}

// Within a species the motor program comes over bit for bit: the child has
// the body's limbs and, joint for joint, the motor genome's series values, so
// the joints both bodies have move exactly as the motor genome's did.
TEST(TransplantTest, WithinASpeciesTheBodyStaysAndTheSeriesComeOver) {
  const sim::Species& morph = sim::Morph2dSpecies();
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Genes genes(seed);
    const std::vector<double> body = genes.Of(morph), motor = genes.Of(morph);
    const std::vector<double> child = Transplant(morph, body, morph, motor);
    for (int i = 0; i <= 10; ++i)
      EXPECT_EQ(child[i], body[i]) << i;  // body genes
    for (int i = 11; i <= 31; ++i) EXPECT_EQ(child[i], motor[i]) << i;  // motor
    const sim::Phenotype c = Express(morph, child), b = Express(morph, body),
                         m = Express(morph, motor);
    ExpectSameBody(c.body, b.body);
    EXPECT_EQ(c.motor.rate_hz, m.motor.rate_hz);
    const size_t shared = std::min(c.motor.pitch.size(), m.motor.pitch.size());
    for (size_t k = 1; k < shared; ++k) {
      EXPECT_EQ(c.motor.pitch[k].phase, m.motor.pitch[k].phase)
          << seed << " " << k;
      EXPECT_EQ(c.motor.pitch[k].rest, m.motor.pitch[k].rest);
      EXPECT_EQ(c.motor.pitch[k].on, m.motor.pitch[k].on);
    }
  }
}

TEST(TransplantTest, FitSeriesIsExactForASeries) {
  Genes genes(5);
  for (int trial = 0; trial < 50; ++trial) {
    const std::vector<double> g = genes.Of(sim::Morph2dSpecies());
    const int n = 3 + trial % 9;
    const std::vector<double> values = sim::GenerateSeries(&g[11], n);
    const sim::SeriesGenes fit = FitSeries(values);
    const std::vector<double> again = sim::GenerateSeries(fit, n);
    for (int j = 0; j < n; ++j) {
      EXPECT_NEAR(again[static_cast<size_t>(j)], values[static_cast<size_t>(j)],
                  1e-12)
          << trial << " " << j;
    }
  }
}

// walker2d has four joints with genes of their own and no series: onto a
// morph2d the four are fitted by a series, exactly when they are one.
TEST(TransplantTest, AWalkersJointsBecomeASeriesOnAMorph) {
  const sim::Species& walker = sim::Walker2dSpecies();
  const sim::Species& morph = sim::Morph2dSpecies();
  std::vector<double> w(17, 0.5);
  // Phases stepping by a quarter turn (a wave): 0, 0.25, 0.5, 0.75.
  for (int j = 0; j < 4; ++j) w[static_cast<size_t>(4 * j + 1)] = 0.25 * j;
  // Amplitudes 30, 60, 30, 60 degrees; every joint on; rest 45 degrees.
  for (int j = 0; j < 4; ++j) {
    w[static_cast<size_t>(4 * j)] = j % 2 == 0 ? 1.0 / 3 : 2.0 / 3;
    w[static_cast<size_t>(4 * j + 2)] = 0.9;
    w[static_cast<size_t>(4 * j + 3)] = 0.75;
  }
  w[16] = 0.3;
  Genes genes(9);
  std::vector<double> body = genes.Of(morph);
  body[0] = 1.0;  // 12 limbs: more joints than the walker has
  const std::vector<double> child = Transplant(morph, body, walker, w);
  const sim::Phenotype c = Express(morph, child), m = Express(walker, w);
  ExpectSameBody(c.body, Express(morph, body).body);
  ASSERT_EQ(c.motor.pitch.size(), 12u);
  EXPECT_EQ(c.motor.rate_hz, m.motor.rate_hz);
  for (size_t k = 1; k <= 4; ++k) {
    EXPECT_NEAR(c.motor.pitch[k].phase, m.motor.pitch[k].phase, 1e-9) << k;
    EXPECT_NEAR(c.motor.pitch[k].amplitude, m.motor.pitch[k].amplitude, 1e-9)
        << k;
    EXPECT_NEAR(c.motor.pitch[k].rest, 45 * kDeg, 1e-9) << k;
    EXPECT_TRUE(c.motor.pitch[k].on);
  }
  // Beyond the walker's joints the series goes on: the wave keeps stepping.
  EXPECT_NEAR(c.motor.pitch[5].phase, m.motor.pitch[1].phase, 1e-9);
}

// The other way: a morph's series generated for the walker's four joints,
// each angle kept where the walker's range allows and clamped where not.
TEST(TransplantTest, AMorphsSeriesDrivesAWalkersJoints) {
  const sim::Species& walker = sim::Walker2dSpecies();
  const sim::Species& morph = sim::Morph2dSpecies();
  Genes genes(3);
  std::vector<double> motor = genes.Of(morph);
  motor[0] = 0.9;
  // Rest: a constant 120 degrees (beyond the walker's 90).
  for (int i = 11; i <= 13; ++i) motor[static_cast<size_t>(i)] = 0;
  motor[14] = motor[15] = (120.0 + 150.0) / 300.0;
  const std::vector<double> body = genes.Of(walker);
  const std::vector<double> child = Transplant(walker, body, morph, motor);
  const sim::Phenotype c = Express(walker, child), m = Express(morph, motor);
  for (size_t k = 1; k <= 4; ++k) {
    EXPECT_NEAR(c.motor.pitch[k].phase, m.motor.pitch[k].phase, 1e-12) << k;
    EXPECT_NEAR(c.motor.pitch[k].amplitude, m.motor.pitch[k].amplitude, 1e-12);
    EXPECT_EQ(c.motor.pitch[k].on, m.motor.pitch[k].on);
    EXPECT_NEAR(c.motor.pitch[k].rest, 90 * kDeg, 1e-12);  // clamped
  }
  EXPECT_EQ(c.motor.rate_hz, m.motor.rate_hz);
}

// Across dimensions and body plans: a 3D figure's pitch drives a planar one
// (its yaw is dropped); a planar figure's program leaves a 3D body's yaw as
// it was; a vertebrate's legs drive a morph, and a morph drives both the
// spine and the legs of a vertebrate.
TEST(TransplantTest, ChannelsMatchByAxisAttributeAndLimbGroup) {
  const sim::Species& m2 = sim::Morph2dSpecies();
  const sim::Species& m3 = sim::Morph3dSpecies();
  const sim::Species& v2 = sim::Vertebrate2dSpecies();
  const sim::Species& v3 = sim::Vertebrate3dSpecies();
  Genes genes(11);
  const std::vector<double> a2 = genes.Of(m2), a3 = genes.Of(m3),
                            b2 = genes.Of(v2), b3 = genes.Of(v3);
  // morph3d onto morph2d: pitch phase series 31-35 -> 21-25, unchanged.
  std::vector<double> child = Transplant(m2, a2, m3, a3);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(child[21 + i], a3[31 + i]);
  EXPECT_EQ(child[31], a3[51]);  // the rate
  // morph2d onto morph3d: yaw (16-20, 26-30, 36-40, 46-50) stays the body's.
  child = Transplant(m3, a3, m2, a2);
  for (int i : {16, 26, 36, 46}) {
    for (int d = 0; d < 5; ++d) EXPECT_EQ(child[i + d], a3[i + d]) << i;
  }
  for (int d = 0; d < 5; ++d) EXPECT_EQ(child[31 + d], a2[21 + d]);
  // vertebrate2d onto morph2d: the legs' phase (41-45).
  child = Transplant(m2, a2, v2, b2);
  for (int d = 0; d < 5; ++d) EXPECT_EQ(child[21 + d], b2[41 + d]);
  // morph2d onto vertebrate2d: spine and legs both take the morph's phase.
  child = Transplant(v2, b2, m2, a2);
  for (int d = 0; d < 5; ++d) {
    EXPECT_EQ(child[21 + d], a2[21 + d]);
    EXPECT_EQ(child[41 + d], a2[21 + d]);
  }
  EXPECT_EQ(child[51], b2[51]);  // no offset to bring: the body's stays
  // vertebrate2d onto vertebrate3d: pitch from pitch, the offset comes along.
  child = Transplant(v3, b3, v2, b2);
  for (int d = 0; d < 5; ++d) EXPECT_EQ(child[71 + d], b2[41 + d]);
  EXPECT_EQ(child[91], b2[51]);
  EXPECT_EQ(child[92], b2[52]);
  // Every result is a valid genome of the body's species.
  for (const sim::Species* body : sim::AllSpecies()) {
    for (const sim::Species* motor : sim::AllSpecies()) {
      Genes g(17);
      const std::vector<double> bg = g.Of(*body), mg = g.Of(*motor);
      absl::StatusOr<std::vector<double>> c =
          TransplantMotor(*body, bg, *motor, mg);
      ASSERT_TRUE(c.ok()) << body->name << " <- " << motor->name;
      EXPECT_TRUE(sim::ValidateGenes(*body, *c).ok())
          << body->name << " <- " << motor->name;
      ExpectSameBody(Express(*body, *c).body, Express(*body, bg).body);
    }
  }
}

TEST(TransplantTest, BadGenesNameWhichGenome) {
  const sim::Species& m2 = sim::Morph2dSpecies();
  std::vector<double> good(32, 0.5), bad(32, 0.5);
  bad[4] = 2;
  EXPECT_THAT(TransplantMotor(m2, bad, m2, good).status().message(),
              HasSubstr("body: genes[4]"));
  EXPECT_THAT(TransplantMotor(m2, good, m2, std::vector<double>(17, 0.5))
                  .status()
                  .message(),
              HasSubstr("motor: genes has 17 values"));
}

}  // namespace
}  // namespace evo::evolution

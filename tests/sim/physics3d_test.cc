#include "server/sim/physics3d.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "server/sim/physics2d.h"
#include "server/sim/species.h"
#include "tests/sim/test_util.h"

namespace evo::sim {
namespace {

using testing::CompileOrDie;
using testing::RandomGenes;
using testing::SetConstantSeries;
using testing::SplitMix64;

Phenotype RandomMorph3d(SplitMix64* rng) {
  return *Express("morph3d", RandomGenes(Morph3dSpecies(), rng));
}

Phenotype JointsOff(Phenotype p) {
  for (Motor& m : p.motor.pitch) m.on = false;
  for (Motor& m : p.motor.yaw) m.on = false;
  return p;
}

double LowestNode(const Model& m, const State3& s) {
  double lowest = NodePosition(s, 0).z;
  for (int i = 1; i < m.node_count; ++i)
    lowest = std::min(lowest, NodePosition(s, i).z);
  return lowest;
}

// The angle turned between two orientations, from their quaternions.
double TurnAngle(Quat a, Quat b) {
  const double dot = std::fabs(a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z);
  return 2.0 * std::acos(std::min(1.0, dot));
}

// Kinetic energy of rotation of a rigid figure: L . w / 2, w = I_world^-1 L.
double RotationalEnergy(const State3& s) {
  const Mat3 rot = ToMatrix(s.q);
  const Vec3 w = rot * (CurrentShape(s).inv_inertia * TransposeTimes(rot, s.L));
  return 0.5 * Dot(s.L, w);
}

TEST(Physics3dTest, ForwardKinematicsFollowsTheFrameConventions) {
  // Limb 1 from node 1 (yaw 90 deg: along +y), limb 2 from node 1 (pitch 90
  // deg: along +z), limb 3 from node 0 (pitch 30 deg in the upside-down frame:
  // down).
  Phenotype p;
  p.body = Body{3, {0, 1, 1, 0}, {0.2, 0.2, 0.2, 0.2}, {0.2, 0.2, 0.2, 0.2}};
  p.motor.rate_hz = 1;
  p.motor.pitch = {Motor{}, Motor{}, Motor{kPi / 2, 0, 0, false},
                   Motor{kPi / 6, 0, 0, false}};
  p.motor.yaw = {Motor{}, Motor{kPi / 2, 0, 0, false}, Motor{}, Motor{}};
  const Model m = CompileOrDie(p);
  Shape3 shape;
  ComputeShape3(m, 0.0, &shape);
  auto limb = [&](int k) {
    return shape.node[static_cast<size_t>(k + 1)] -
           shape
               .node[static_cast<size_t>(m.start_node[static_cast<size_t>(k)])];
  };
  const Vec3 along_y = limb(1), up = limb(2), down = limb(3);
  EXPECT_NEAR(along_y.x, 0, 1e-15);
  EXPECT_NEAR(along_y.y, 0.2, 1e-15);
  EXPECT_NEAR(up.z, 0.2, 1e-15);
  EXPECT_NEAR(up.x, 0, 1e-15);
  EXPECT_NEAR(down.x, -0.2 * std::cos(kPi / 6), 1e-15);
  EXPECT_NEAR(down.y, 0, 1e-15);
  EXPECT_NEAR(down.z, -0.2 * std::sin(kPi / 6), 1e-15);
}

// docs/model.md 3.3: with rest yaw exactly 0 and yaw off, a morph3d lies in the x-z
// plane and moves as the 2D figure with the same angles: 2D (x, y) = 3D (x, z),
// 2D L = -L_y.
TEST(Physics3dTest, APlanarMorph3dMovesExactlyAsIts2dTwin) {
  SplitMix64 rng(21);
  Settings settings;
  settings.duration_s = 1;
  for (int n = 0; n < 30; ++n) {
    std::vector<double> genes = RandomGenes(Morph3dSpecies(), &rng);
    SetConstantSeries(&genes, 16,
                      0.5);  // rest yaw -180 + 360 * 0.5 = 0 exactly
    SetConstantSeries(&genes, 46, 0.1);  // yaw switches off
    const Phenotype p3 = *Express("morph3d", genes);
    Phenotype p2 = p3;
    p2.body.dims = 2;
    p2.motor.yaw.clear();
    const Model m3 = CompileOrDie(p3, settings),
                m2 = CompileOrDie(p2, settings);
    State3 s3 = InitialState3(m3);
    State2 s2 = InitialState2(m2);
    double worst = 0;
    for (int64_t k = 0; k < m3.step_count; ++k) {
      Step3(m3, &s3);
      Step2(m2, &s2);
      for (int i = 0; i < m3.node_count; ++i) {
        const Vec3 a = NodePosition(s3, i);
        const Vec2 b = NodePosition(s2, i);
        worst = std::max({worst, std::fabs(a.x - b.x), std::fabs(a.z - b.y),
                          std::fabs(a.y)});
      }
      ASSERT_NEAR(s3.L.y, -s2.L, 1e-9) << "genome " << n << " step " << k;
      ASSERT_NEAR(s3.L.x, 0.0, 1e-12);
      ASSERT_NEAR(s3.L.z, 0.0, 1e-12);
    }
    EXPECT_LT(worst, 1e-9) << "genome " << n;
  }
}

TEST(Physics3dTest, AStraightFigureEvaluatesWithoutAbsurdSpin) {
  SplitMix64 rng(22);
  for (int n = 0; n < 20; ++n) {
    std::vector<double> genes = RandomGenes(Morph3dSpecies(), &rng);
    SetConstantSeries(&genes, 11, 0.5);  // rest pitch 0
    SetConstantSeries(&genes, 16, 0.5);  // rest yaw 0
    // Half the figures keep still; the others roll their yaw joints about the
    // line.
    SetConstantSeries(&genes, 41, 0.1);
    SetConstantSeries(&genes, 46, n % 2 ? 0.9 : 0.1);
    const Model m = CompileOrDie(Morph3dSpecies(), genes);
    State3 s = InitialState3(m);
    double fastest = 0;
    for (int64_t k = 0; k < m.step_count; ++k) {
      const Quat before = s.q;
      Step3(m, &s);
      ASSERT_TRUE(IsFinite(s)) << "genome " << n << " step " << k;
      fastest = std::max(fastest, TurnAngle(before, s.q) / m.dt);
    }
    EXPECT_LT(fastest, 100.0)
        << "genome " << n << " spun at " << fastest << " rad/s";
  }
}

TEST(Physics3dTest, InFlightTheCentreOfMassIsBallisticAndMomentumConstant) {
  Settings settings;
  settings.angular_damping = 0;
  SplitMix64 rng(23);
  for (int n = 0; n < 20; ++n) {
    const Phenotype p = RandomMorph3d(&rng);
    const Model on = CompileOrDie(p, settings),
                off = CompileOrDie(JointsOff(p), settings);
    State3 a = InitialState3(on), b = InitialState3(off);
    const Vec3 l0{0.2, -0.3, 0.4};
    for (State3* s : {&a, &b}) {
      s->c = {0.3, -0.2, 30.0};
      s->v = {1.5, -0.5, 2.0};
      s->L = l0;
    }
    for (int k = 0; k < 180; ++k) {
      Step3(on, &a);
      Step3(off, &b);
      ASSERT_GT(LowestNode(on, a), 0.0);
      ASSERT_EQ(a.c.x, b.c.x);
      ASSERT_EQ(a.c.y, b.c.y);
      ASSERT_EQ(a.c.z, b.c.z);
      ASSERT_EQ(a.v.z, b.v.z);
      ASSERT_NEAR(a.L.x, l0.x, 1e-12);
      ASSERT_NEAR(a.L.y, l0.y, 1e-12);
      ASSERT_NEAR(a.L.z, l0.z, 1e-12);
      ASSERT_NEAR(a.q.w * a.q.w + a.q.x * a.q.x + a.q.y * a.q.y + a.q.z * a.q.z,
                  1.0, 1e-14);
    }
  }
}

// The midpoint rotation keeps a freely tumbling rigid figure's energy (a
// first-order update gains over 20 % in 10 s).
TEST(Physics3dTest, AFreelyTumblingFigureKeepsItsEnergy) {
  Settings settings;
  settings.gravity = 0;
  settings.linear_damping = 0;
  settings.angular_damping = 0;
  SplitMix64 rng(24);
  for (int n = 0; n < 10; ++n) {
    const Model m = CompileOrDie(JointsOff(RandomMorph3d(&rng)), settings);
    State3 s = InitialState3(m);
    s.c.z = 10;
    // Spin about a skew axis at 3 rad/s: L = I_world w.
    const Vec3 w0 = (3.0 / Length(Vec3{0.3, 0.8, -0.5})) * Vec3{0.3, 0.8, -0.5};
    s.L = CurrentShape(s).inertia * w0;
    const double e0 = RotationalEnergy(s);
    double drift = 0;
    for (int64_t k = 0; k < m.step_count; ++k) {
      Step3(m, &s);
      drift = std::max(drift, std::fabs(RotationalEnergy(s) - e0) / e0);
    }
    EXPECT_LT(drift, 1e-3) << "figure " << n;
    RecordProperty("drift" + std::to_string(n), std::to_string(drift));
  }
}

TEST(Physics3dTest, NoNodeEndsAStepBelowTheGround) {
  SplitMix64 rng(25);
  double lowest = 0;
  for (int n = 0; n < 100; ++n) {
    const Model m = CompileOrDie(RandomMorph3d(&rng));
    State3 s = InitialState3(m);
    for (int64_t k = 0; k < m.step_count; ++k) {
      Step3(m, &s);
      lowest = std::min(lowest, LowestNode(m, s));
    }
  }
  EXPECT_GE(lowest, -1e-12);
}

TEST(Physics3dTest, AFigureWithEveryJointOffComesToRest) {
  for (int version : {1, 2}) {
  SCOPED_TRACE(version);
  SplitMix64 rng(26);
  for (int n = 0; n < 30; ++n) {
    const Model m = CompileOrDie(JointsOff(RandomMorph3d(&rng)),
                                 DefaultSettings(version));
    State3 s = InitialState3(m);
    std::vector<Vec3> at_nine_seconds(static_cast<size_t>(m.node_count));
    double moved = 0;
    for (int64_t k = 1; k <= m.step_count; ++k) {
      Step3(m, &s);
      for (int i = 0; i < m.node_count; ++i) {
        Vec3& ref = at_nine_seconds[static_cast<size_t>(i)];
        if (k == m.step_count - 120) ref = NodePosition(s, i);
        if (k > m.step_count - 120)
          moved = std::max(moved, Length(NodePosition(s, i) - ref));
      }
    }
    EXPECT_LE(moved, 0.01) << "figure " << n;
  }
  }
}

// Version 2 (docs/model.md 7), as Physics2dTest's test of the same name: the
// ground gives back no more than the limbs' work, the push stays within the
// muscles' strength whenever the clock moves, and nodes sink under 2 cm.
TEST(Physics3dTest, Version2GroundGivesBackOnlyWhatTheLimbsPutIn) {
  SplitMix64 rng(28);
  int64_t gains = 0, weak = 0, yielded = 0, steps = 0;
  double deepest = 0;
  for (int n = 0; n < 20; ++n) {
    const Model m = CompileOrDie(RandomMorph3d(&rng), DefaultSettings(2));
    const double tolerance = 1e-9 * m.total_mass * m.settings.gravity;
    State3 s = InitialState3(m);
    for (int64_t k = 0; k < m.step_count; ++k, ++steps) {
      StepReport r;
      Step3(m, &s, &r);
      ASSERT_TRUE(IsFinite(s));
      if (r.ground_energy > std::max(0.0, r.muscle_work) + tolerance) ++gains;
      if (r.motor_ticks > 0 && r.push_impulse > m.max_push_impulse) ++weak;
      if (r.motor_ticks < kMotorTicksPerStep) ++yielded;
      deepest = std::max(deepest, r.deepest);
    }
  }
  EXPECT_EQ(gains, 0);
  EXPECT_EQ(weak, 0);
  EXPECT_LT(deepest, 0.02);
  EXPECT_GT(yielded, steps / 100);
  RecordProperty("deepest_m", std::to_string(deepest));
}

// In flight version 2 is version 1: the same ballistic path.
TEST(Physics3dTest, Version2InFlightMatchesVersion1) {
  SplitMix64 rng(29);
  for (int n = 0; n < 10; ++n) {
    const Phenotype p = RandomMorph3d(&rng);
    const Model a = CompileOrDie(p, DefaultSettings(1));
    const Model b = CompileOrDie(p, DefaultSettings(2));
    State3 sa = InitialState3(a), sb = InitialState3(b);
    sa.c.z += 30.0;
    sb.c.z += 30.0;
    for (int k = 0; k < 120; ++k) {
      Step3(a, &sa);
      Step3(b, &sb);
      ASSERT_EQ(sa.c.z, sb.c.z);
      ASSERT_EQ(sa.v.z, sb.v.z);
    }
  }
}

TEST(Physics3dTest, WithoutFrictionNoFigureGainsHorizontalMomentum) {
  Settings settings;
  settings.friction = 0;
  SplitMix64 rng(27);
  for (int n = 0; n < 30; ++n) {
    const Model m = CompileOrDie(RandomMorph3d(&rng), settings);
    State3 s = InitialState3(m);
    for (int64_t k = 0; k < m.step_count; ++k) {
      Step3(m, &s);
      ASSERT_LE(std::fabs(m.total_mass * s.v.x), 1e-12) << "figure " << n;
      ASSERT_LE(std::fabs(m.total_mass * s.v.y), 1e-12) << "figure " << n;
    }
  }
}

}  // namespace
}  // namespace evo::sim

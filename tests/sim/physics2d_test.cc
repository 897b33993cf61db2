#include "server/sim/physics2d.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "gtest/gtest.h"
#include "server/sim/species.h"
#include "tests/sim/test_util.h"

namespace evo::sim {
namespace {

using testing::CompileOrDie;
using testing::RandomGenes;
using testing::SplitMix64;

Phenotype RandomPhenotype(const Species& species, SplitMix64* rng) {
  return *Express(species.name, RandomGenes(species, rng));
}

Phenotype JointsOff(Phenotype p) {
  for (Motor& m : p.motor.pitch) m.on = false;
  for (Motor& m : p.motor.yaw) m.on = false;
  return p;
}

double LowestNode(const Model& m, const State2& s) {
  double lowest = NodePosition(s, 0).y;
  for (int i = 1; i < m.node_count; ++i)
    lowest = std::min(lowest, NodePosition(s, i).y);
  return lowest;
}

TEST(Physics2dTest, StartsStandingOnTheGroundAtRest) {
  SplitMix64 rng(7);
  for (int n = 0; n < 20; ++n) {
    const Model m = CompileOrDie(RandomPhenotype(Morph2dSpecies(), &rng));
    const State2 s = InitialState2(m);
    EXPECT_EQ(s.c.x, 0.0);
    EXPECT_NEAR(LowestNode(m, s), 0.0, 1e-15);
    EXPECT_EQ(s.v.x, 0.0);
    EXPECT_EQ(s.v.y, 0.0);
    EXPECT_EQ(s.a, 0.0);
    EXPECT_EQ(s.L, 0.0);
    EXPECT_EQ(s.step, 0);
  }
}

// Without damping, step k of a fall from h ends at h - g dt^2 k (k + 1) / 2
// (the symplectic Euler parabola), whatever the joints do.
TEST(Physics2dTest, FreeFallFollowsTheStepwiseParabola) {
  for (int version : {1, 2}) {
    SCOPED_TRACE(version);
    Settings settings = DefaultSettings(version);
    settings.linear_damping = 0;
    settings.angular_damping = 0;
    SplitMix64 rng(11);
    const Model m =
        CompileOrDie(RandomPhenotype(Walker2dSpecies(), &rng), settings);
    State2 s = InitialState2(m);
    s.c.y += 10.0;
    const double h = s.c.y;
    const double g = settings.gravity, dt = m.dt;
    for (int k = 1; k <= 120; ++k) {
      Step2(m, &s);
      ASSERT_GT(LowestNode(m, s), 0.0) << "touched the ground at step " << k;
      EXPECT_NEAR(s.c.y, h - g * dt * dt * k * (k + 1) / 2.0, 1e-9)
          << "step " << k;
      EXPECT_EQ(s.c.x, 0.0);
    }
  }
}

// In flight, shape changes move neither the centre of mass nor the total
// angular momentum; they can only turn the body (a falling cat).
TEST(Physics2dTest, InFlightTheCentreOfMassIsBallisticAndMomentumConstant) {
  for (int version : {1, 2}) {
    SCOPED_TRACE(version);
    Settings settings = DefaultSettings(version);
    settings.angular_damping = 0;
    SplitMix64 rng(12);
    int turned = 0;
    for (int n = 0; n < 20; ++n) {
      const Phenotype p =
          RandomPhenotype(n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng);
      const Model on = CompileOrDie(p, settings);
      const Model off = CompileOrDie(JointsOff(p), settings);
      State2 a = InitialState2(on), b = InitialState2(off);
      for (State2* s : {&a, &b}) {
        s->c = {0.3, 30.0};
        s->v = {1.5, 2.0};
        s->L = 0.37;
      }
      for (int k = 0; k < 180; ++k) {
        Step2(on, &a);
        Step2(off, &b);
        ASSERT_GT(LowestNode(on, a), 0.0);
        ASSERT_EQ(a.c.x, b.c.x);
        ASSERT_EQ(a.c.y, b.c.y);
        ASSERT_EQ(a.v.x, b.v.x);
        ASSERT_EQ(a.v.y, b.v.y);
        ASSERT_NEAR(a.L, 0.37, 1e-12);
      }
      if (std::fabs(a.a - b.a) > 1e-3) ++turned;
    }
    EXPECT_GT(turned, 10) << "shape changes should turn most figures in flight";
  }
}

// Version 1: after every step the lift has left every node at or above the
// ground.
TEST(Physics2dTest, NoNodeEndsAStepBelowTheGround) {
  SplitMix64 rng(13);
  double lowest = 0;
  for (int n = 0; n < 200; ++n) {
    const Model m = CompileOrDie(
        RandomPhenotype(n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng));
    State2 s = InitialState2(m);
    for (int64_t k = 0; k < m.step_count; ++k) {
      Step2(m, &s);
      lowest = std::min(lowest, LowestNode(m, s));
    }
  }
  EXPECT_GE(lowest, -1e-12);
}

// A figure with every joint off is a rigid body: it falls over and settles.
TEST(Physics2dTest, AFigureWithEveryJointOffComesToRest) {
  for (int version : {1, 2}) {
    SCOPED_TRACE(version);
    Settings settings = DefaultSettings(version);
    SplitMix64 rng(14);
    for (int n = 0; n < 40; ++n) {
      const Model m = CompileOrDie(
          JointsOff(RandomPhenotype(
              n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng)),
          settings);
      State2 s = InitialState2(m);
      std::vector<Vec2> at_nine_seconds(static_cast<size_t>(m.node_count));
      double moved = 0;
      for (int64_t k = 1; k <= m.step_count; ++k) {
        Step2(m, &s);
        for (int i = 0; i < m.node_count; ++i) {
          Vec2& ref = at_nine_seconds[static_cast<size_t>(i)];
          if (k == m.step_count - 120) ref = NodePosition(s, i);
          if (k > m.step_count - 120) {
            const Vec2 d = NodePosition(s, i) - ref;
            moved = std::max(moved, std::sqrt(Dot(d, d)));
          }
        }
      }
      // Version 2's contacts only ever slow a node, so a resting figure
      // jitters a little more.
      EXPECT_LE(moved, version == 1 ? 0.005 : 0.01) << "figure " << n;
    }
  }
}

// Version 2 (docs/model.md 7) over random figures: no step's ground gives the
// rigid motion more energy than the limbs' work on it; whenever the motor
// clock moved, the push stayed within the muscles' strength; and without a
// lift no node sinks as much as 2 cm.
TEST(Physics2dTest, Version2GroundGivesBackOnlyWhatTheLimbsPutIn) {
  SplitMix64 rng(21);
  int64_t gains = 0, weak = 0, yielded = 0, steps = 0;
  double deepest = 0;
  for (int n = 0; n < 60; ++n) {
    const Model m = CompileOrDie(
        RandomPhenotype(n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng),
        DefaultSettings(2));
    const double tolerance = 1e-9 * m.total_mass * m.settings.gravity;
    State2 s = InitialState2(m);
    for (int64_t k = 0; k < m.step_count; ++k, ++steps) {
      StepReport r;
      Step2(m, &s, &r);
      ASSERT_TRUE(IsFinite(s));
      ASSERT_GE(r.motor_ticks, 0);
      ASSERT_LE(r.motor_ticks, kMotorTicksPerStep);
      if (r.ground_energy > std::max(0.0, r.muscle_work) + tolerance) ++gains;
      if (r.motor_ticks > 0 && r.push_impulse > m.max_push_impulse) ++weak;
      if (r.motor_ticks < kMotorTicksPerStep) ++yielded;
      deepest = std::max(deepest, r.deepest);
    }
  }
  EXPECT_EQ(gains, 0) << "steps in which the ground gave more than the limbs";
  EXPECT_EQ(weak, 0) << "steps that pushed beyond the muscles' strength";
  EXPECT_LT(deepest, 0.02);
  EXPECT_GT(yielded, steps / 100) << "the muscles' limits should bind";
  RecordProperty("deepest_m", std::to_string(deepest));
}

// Version 1 has no such bound: its lift adds potential energy for nothing.
TEST(Physics2dTest, Version1LiftGivesEnergyTheLimbsNeverPutIn) {
  SplitMix64 rng(21);
  int64_t gains = 0;
  for (int n = 0; n < 10; ++n) {
    const Model m = CompileOrDie(
        RandomPhenotype(n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng));
    const double tolerance = 1e-9 * m.total_mass * m.settings.gravity;
    State2 s = InitialState2(m);
    for (int64_t k = 0; k < m.step_count; ++k) {
      StepReport r;
      Step2(m, &s, &r);
      if (r.ground_energy > std::max(0.0, r.muscle_work) + tolerance) ++gains;
    }
  }
  EXPECT_GT(gains, 100);
}

// Weaker muscles yield more: the motor clock runs slower on average.
TEST(Physics2dTest, Version2WeakerMusclesRunTheMotorClockSlower) {
  SplitMix64 rng(22);
  int64_t strong_ticks = 0, weak_ticks = 0;
  for (int n = 0; n < 20; ++n) {
    const Phenotype p = RandomPhenotype(Walker2dSpecies(), &rng);
    Settings weak = DefaultSettings(2);
    weak.muscle_strength = 1.2;
    weak.muscle_power = 0.2;
    const Model a = CompileOrDie(p, DefaultSettings(2));
    const Model b = CompileOrDie(p, weak);
    State2 sa = InitialState2(a), sb = InitialState2(b);
    for (int64_t k = 0; k < a.step_count; ++k) {
      Step2(a, &sa);
      Step2(b, &sb);
    }
    strong_ticks += sa.motor_ticks;
    weak_ticks += sb.motor_ticks;
  }
  EXPECT_LT(weak_ticks, strong_ticks);
}

// Without friction the ground can push only vertically.
TEST(Physics2dTest, WithoutFrictionNoFigureGainsHorizontalMomentum) {
  for (int version : {1, 2}) {
    SCOPED_TRACE(version);
    Settings settings = DefaultSettings(version);
    settings.friction = 0;
    SplitMix64 rng(15);
    for (int n = 0; n < 40; ++n) {
      const Model m = CompileOrDie(
          RandomPhenotype(n % 2 ? Morph2dSpecies() : Walker2dSpecies(), &rng),
          settings);
      State2 s = InitialState2(m);
      for (int64_t k = 0; k < m.step_count; ++k) {
        Step2(m, &s);
        ASSERT_LE(std::fabs(m.total_mass * s.v.x), 1e-12) << "figure " << n;
      }
    }
  }
}

// The mirror image of a walker2d (rest -> -rest, phase -> phase + pi, started
// turned half a turn) travels the mirror-image distance.
TEST(Physics2dTest, AWalkerAndItsMirrorImageTravelMirrorImageDistances) {
  for (int version : {1, 2}) {
    SCOPED_TRACE(version);
    Settings settings = DefaultSettings(version);
    settings.duration_s = 2;
    SplitMix64 rng(16);
    double largest = 0;
    for (int n = 0; n < 50; ++n) {
      std::vector<double> genes = RandomGenes(Walker2dSpecies(), &rng);
      std::vector<double> mirror = genes;
      for (int j = 0; j < 4; ++j) {
        double& phase = mirror[static_cast<size_t>(4 * j + 1)];
        phase = std::fmod(phase + 0.5, 1.0);
        double& rest = mirror[static_cast<size_t>(4 * j + 3)];
        rest = 1.0 - rest;
      }
      const Model a = CompileOrDie(Walker2dSpecies(), genes, settings);
      const Model b = CompileOrDie(Walker2dSpecies(), mirror, settings);
      State2 sa = InitialState2(a), sb = InitialState2(b, kPi);
      const double xa = sa.c.x, xb = sb.c.x;
      for (int64_t k = 0; k < a.step_count; ++k) {
        Step2(a, &sa);
        Step2(b, &sb);
      }
      const double d = sa.c.x - xa, d_mirror = sb.c.x - xb;
      largest = std::max(largest, std::fabs(d));
      EXPECT_LT(std::fabs(d + d_mirror), 1e-9)
          << "genome " << n << ": " << d << " vs " << d_mirror;
    }
    EXPECT_GT(largest, 0.1) << "some walkers should move";
  }
}

TEST(Physics2dTest, ShapeMatchesForwardKinematicsByHand) {
  // Two limbs: limb 1 from node 1 at +90 deg: an L shape.
  Phenotype p;
  p.body = Body{2, {0, 1}, {0.2, 0.4}, {0.2, 0.4}};
  p.motor.rate_hz = 1;
  p.motor.pitch = {Motor{}, Motor{kPi / 2, 0, 0, false}};
  const Model m = CompileOrDie(p);
  Shape2 shape;
  ComputeShape2(m, 0.0, &shape);
  // Nodes (0, 0), (0.2, 0), (0.2, 0.4); rod centres (0.1, 0) m 0.2, (0.2, 0.2)
  // m 0.4.
  const double cx = (0.2 * 0.1 + 0.4 * 0.2) / 0.6, cy = (0.4 * 0.2) / 0.6;
  EXPECT_NEAR(shape.com.x, cx, 1e-15);
  EXPECT_NEAR(shape.com.y, cy, 1e-15);
  EXPECT_NEAR(shape.node[2].x, 0.2 - cx, 1e-15);
  EXPECT_NEAR(shape.node[2].y, 0.4 - cy, 1e-15);
  const double inertia =
      0.2 * 0.04 / 12 + 0.4 * 0.16 / 12 +
      0.2 * ((0.1 - cx) * (0.1 - cx) + cy * cy) +
      0.4 * ((0.2 - cx) * (0.2 - cx) + (0.2 - cy) * (0.2 - cy));
  EXPECT_NEAR(shape.inertia, inertia, 1e-15);
}

TEST(Physics2dTest, ALimbFromTheHeadStartsReversed) {
  // Limb 1 hangs from node 0 with rest 0: it carries straight on outward, along
  // -x.
  Phenotype p;
  p.body = Body{2, {0, 0}, {0.2, 0.3}, {0.2, 0.3}};
  p.motor.rate_hz = 1;
  p.motor.pitch = {Motor{}, Motor{0.0, 0, 0, false}};
  const Model m = CompileOrDie(p);
  Shape2 shape;
  ComputeShape2(m, 0.0, &shape);
  EXPECT_NEAR(shape.node[2].x - shape.node[0].x, -0.3, 1e-15);
  EXPECT_NEAR(shape.node[2].y - shape.node[0].y, 0.0, 1e-15);
}

}  // namespace
}  // namespace evo::sim

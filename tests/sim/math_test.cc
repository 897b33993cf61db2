#include "server/sim/math.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "gtest/gtest.h"
#include "server/sim/simd_pack.h"

namespace evo::sim {

// The packed transcendentals as the 3D step compiles them (physics3d.cc).
namespace packs {
using P = Pack2;
#include "server/sim/sincos_lanes.inc"
}  // namespace packs

namespace {

uint64_t BitsOf(double d) {
  uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

// Our SinCos must agree with a correctly rounded libm to within ~2 ulp on the range a
// simulation uses (motor clocks reach ~2,000 rad, orientations more).
TEST(SinCosTest, MatchesLibmClosely) {
  double worst = 0;
  for (int i = -200000; i <= 200000; ++i) {
    const double x = i * 0.01;
    const SinCosResult r = SinCos(x);
    worst = std::max(worst, std::fabs(r.sin - std::sin(x)));
    worst = std::max(worst, std::fabs(r.cos - std::cos(x)));
  }
  EXPECT_LT(worst, 4e-16);
  for (double x : {1e4 + 0.3, -7.7e4, 3e5 + 0.123, 1e6}) {
    EXPECT_NEAR(Sin(x), std::sin(x), 1e-15) << x;
    EXPECT_NEAR(Cos(x), std::cos(x), 1e-15) << x;
  }
}

TEST(SinCosTest, ExactWhereItMatters) {
  EXPECT_EQ(Sin(0.0), 0.0);
  EXPECT_EQ(Cos(0.0), 1.0);
  EXPECT_EQ(Sin(-0.5), -Sin(0.5));  // odd
  EXPECT_EQ(Cos(-0.5), Cos(0.5));   // even
  EXPECT_NEAR(Sin(kPi / 2), 1.0, 1e-16);
  EXPECT_NEAR(Cos(kPi), -1.0, 1e-16);
}

TEST(Atan2Test, MatchesLibmInEveryQuadrant) {
  double worst = 0;
  for (int i = -300; i <= 300; ++i) {
    for (int j = -300; j <= 300; ++j) {
      const double y = i * 0.0137, x = j * 0.0113;
      worst = std::max(worst, std::fabs(Atan2(y, x) - std::atan2(y, x)));
    }
  }
  EXPECT_LT(worst, 5e-16);
  EXPECT_EQ(Atan2(0.0, 0.0), 0.0);
  EXPECT_EQ(Atan2(0.0, 1.0), 0.0);
  EXPECT_NEAR(Atan2(1.0, 0.0), kPi / 2, 1e-16);
  EXPECT_NEAR(Atan2(0.0, -1.0), kPi, 1e-15);
  EXPECT_NEAR(Atan2(1e-300, 1.0), 1e-300, 1e-310);
}

// Atan2Pack and SinCosMany give Atan2's and SinCos's bits, argument by
// argument: both signs of zero, the axes, |y| = |x|, tan(pi/8) on either side,
// tiny and huge ratios, and random arguments in every quadrant.
TEST(PackedTranscendentalsTest, GiveTheScalarFunctionsBits) {
  std::vector<double> ys, xs;
  const double special[] = {0.0,
                            -0.0,
                            1.0,
                            -1.0,
                            0.41421356237309503,
                            0.41421356237309509,
                            0.41421356237309498,
                            1e-300,
                            -1e-300,
                            1e300,
                            3.0,
                            -0.5,
                            2.5e-8};
  for (double y : special) {
    for (double x : special) {
      ys.push_back(y);
      xs.push_back(x);
    }
  }
  uint64_t state = 12345;
  for (int i = 0; i < 20000; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double u = static_cast<double>(state >> 11) * 0x1.0p-53;
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double v = static_cast<double>(state >> 11) * 0x1.0p-53;
    ys.push_back((u - 0.5) * 40.0);
    xs.push_back((v - 0.5) * (i % 2 == 0 ? 40.0 : 1e-3));
  }
  for (size_t i = 0; i + 1 < ys.size(); i += 2) {
    double a[2];
    packs::P::StoreU(
        a, packs::Atan2Pack(packs::P::LoadU(&ys[i]), packs::P::LoadU(&xs[i])));
    for (size_t j = 0; j < 2; ++j) {
      ASSERT_EQ(BitsOf(a[j]), BitsOf(Atan2(ys[i + j], xs[i + j])))
          << "atan2(" << ys[i + j] << ", " << xs[i + j] << ")";
    }
  }
  std::vector<double> s(ys.size() + 2), c(ys.size() + 2), x = ys;
  x.resize(ys.size() + 2, 0.0);
  packs::SinCosMany(x.data(), static_cast<int>(ys.size()), s.data(), c.data());
  for (size_t i = 0; i < ys.size(); ++i) {
    if (!(std::fabs(ys[i]) < 1e6)) continue;  // outside SinCos's domain
    const SinCosResult r = SinCos(ys[i]);
    ASSERT_EQ(BitsOf(s[i]), BitsOf(r.sin)) << "sin " << ys[i];
    ASSERT_EQ(BitsOf(c[i]), BitsOf(r.cos)) << "cos " << ys[i];
  }
}

TEST(QuatTest, RotationVectorRoundTripsThroughTheMatrix) {
  const Vec3 theta{0.3, -0.4, 1.2};
  const Quat q = FromRotationVector(theta);
  EXPECT_NEAR(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-15);
  const Mat3 r = ToMatrix(q);
  // The axis is fixed by the rotation; a perpendicular vector turns by |theta|.
  const Vec3 axis = (1.0 / Length(theta)) * theta;
  const Vec3 turned = r * axis;
  EXPECT_NEAR(turned.x, axis.x, 1e-15);
  EXPECT_NEAR(turned.y, axis.y, 1e-15);
  EXPECT_NEAR(turned.z, axis.z, 1e-15);
  const Vec3 perp = Cross(axis, Vec3{1, 0, 0});
  const Vec3 p = (1.0 / Length(perp)) * perp;
  EXPECT_NEAR(Dot(p, r * p), std::cos(Length(theta)), 1e-15);
  // Hamilton product: rotating by a then b equals rotating by (b * a).
  const Quat a = FromRotationVector({0.1, 0.2, 0.3});
  const Quat b = FromRotationVector({-0.5, 0.0, 0.25});
  const Vec3 v{0.7, -0.2, 0.4};
  const Vec3 twice = ToMatrix(b) * (ToMatrix(a) * v);
  const Vec3 once = ToMatrix(b * a) * v;
  EXPECT_NEAR(twice.x, once.x, 1e-15);
  EXPECT_NEAR(twice.y, once.y, 1e-15);
  EXPECT_NEAR(twice.z, once.z, 1e-15);
  EXPECT_EQ(FromRotationVector({0, 0, 0}).w, 1.0);
}

TEST(Mat3Test, InverseSymmetricInverts) {
  const Mat3 a{{{2.0, 0.3, -0.1}, {0.3, 1.5, 0.2}, {-0.1, 0.2, 0.8}}};
  const Mat3 p = a * InverseSymmetric(a);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(p.m[i][j], i == j ? 1.0 : 0.0, 1e-15);
  }
  const Vec3 v{1, 2, 3};
  const Vec3 t = TransposeTimes(a, v), u = Transpose(a) * v;
  EXPECT_EQ(t.x, u.x);
  EXPECT_EQ(t.y, u.y);
  EXPECT_EQ(t.z, u.z);
}

}  // namespace
}  // namespace evo::sim

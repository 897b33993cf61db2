#include "server/sim/math.h"

#include <cstdint>

namespace evo::sim {
namespace {

// atan(z) for |z| <= tan(pi/16) ~ 0.199 by its Taylor series through z^23: the
// first omitted term, z^25 / 25, is below 1e-19.
inline double AtanKernel(double z) {
  const double z2 = z * z;
  double p = -1.0 / 23.0;
  p = 1.0 / 21.0 + z2 * p;
  p = -1.0 / 19.0 + z2 * p;
  p = 1.0 / 17.0 + z2 * p;
  p = -1.0 / 15.0 + z2 * p;
  p = 1.0 / 13.0 + z2 * p;
  p = -1.0 / 11.0 + z2 * p;
  p = 1.0 / 9.0 + z2 * p;
  p = -1.0 / 7.0 + z2 * p;
  p = 1.0 / 5.0 + z2 * p;
  p = -1.0 / 3.0 + z2 * p;
  return z + z * z2 * p;
}

// atan(t) for t in [0, 1].
inline double AtanUnit(double t) {
  constexpr double kTanPiOver8 = 0.41421356237309503;  // sqrt(2) - 1
  double base = 0.0;
  double z = t;
  if (t > kTanPiOver8) {
    // atan(t) = pi/4 + atan((t - 1) / (t + 1)), and |(t - 1)/(t + 1)| <=
    // tan(pi/8).
    base = kPi / 4.0;
    z = (t - 1.0) / (t + 1.0);
  }
  // Half-angle: atan(z) = 2 atan(z / (1 + sqrt(1 + z^2))), |z| <= tan(pi/16)
  // after.
  const double half = z / (1.0 + Sqrt(1.0 + z * z));
  return base + 2.0 * AtanKernel(half);
}

}  // namespace

double Atan2(double y, double x) {
  const double ax = std::fabs(x);
  const double ay = std::fabs(y);
  if (ax == 0.0 && ay == 0.0) return 0.0;
  double a;
  if (ay <= ax) {
    a = AtanUnit(ay / ax);
  } else {
    a = kPi / 2.0 - AtanUnit(ax / ay);
  }
  if (x < 0.0) a = kPi - a;
  return y < 0.0 ? -a : a;
}

Vec3 operator*(const Mat3& a, Vec3 v) {
  return {a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
          a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
          a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z};
}

Vec3 TransposeTimes(const Mat3& a, Vec3 v) {
  return {a.m[0][0] * v.x + a.m[1][0] * v.y + a.m[2][0] * v.z,
          a.m[0][1] * v.x + a.m[1][1] * v.y + a.m[2][1] * v.z,
          a.m[0][2] * v.x + a.m[1][2] * v.y + a.m[2][2] * v.z};
}

Mat3 operator*(const Mat3& a, const Mat3& b) {
  Mat3 r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r.m[i][j] =
          a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
    }
  }
  return r;
}

Mat3 Transpose(const Mat3& a) {
  Mat3 r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[j][i];
  }
  return r;
}

Mat3 InverseSymmetric(const Mat3& a) {
  const auto& m = a.m;
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double c11 = m[0][0] * m[2][2] - m[0][2] * m[2][0];
  const double c12 = m[0][1] * m[2][0] - m[0][0] * m[2][1];
  const double c22 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
  const double inv_det = 1.0 / (m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02);
  Mat3 r;
  r.m[0][0] = c00 * inv_det;
  r.m[1][1] = c11 * inv_det;
  r.m[2][2] = c22 * inv_det;
  r.m[0][1] = r.m[1][0] = c01 * inv_det;
  r.m[0][2] = r.m[2][0] = c02 * inv_det;
  r.m[1][2] = r.m[2][1] = c12 * inv_det;
  return r;
}

Quat operator*(Quat a, Quat b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
          a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Quat Normalize(Quat q) {
  const double inv = 1.0 / Sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w * inv, q.x * inv, q.y * inv, q.z * inv};
}

Quat FromRotationVector(Vec3 theta) {
  const double angle = Length(theta);
  if (angle == 0.0) return Quat{};
  const SinCosResult h = SinCos(0.5 * angle);
  const double k = h.sin / angle;
  return {h.cos, k * theta.x, k * theta.y, k * theta.z};
}

Mat3 ToMatrix(Quat q) {
  const double xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
  const double xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
  const double wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
  Mat3 r;
  r.m[0][0] = 1.0 - 2.0 * (yy + zz);
  r.m[0][1] = 2.0 * (xy - wz);
  r.m[0][2] = 2.0 * (xz + wy);
  r.m[1][0] = 2.0 * (xy + wz);
  r.m[1][1] = 1.0 - 2.0 * (xx + zz);
  r.m[1][2] = 2.0 * (yz - wx);
  r.m[2][0] = 2.0 * (xz - wy);
  r.m[2][1] = 2.0 * (yz + wx);
  r.m[2][2] = 1.0 - 2.0 * (xx + yy);
  return r;
}

}  // namespace evo::sim

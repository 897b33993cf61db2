// Small fixed-size vector algebra and the simulation's own transcendental
// functions.
//
// Every trace hash depends on the exact bits these functions return, so they
// never call the C library's sin, cos or atan2 (which differ between libm
// versions). sqrt is IEEE-754 correctly rounded everywhere, so std::sqrt is
// used as is. All angles are in radians. Everything here is pure,
// allocation-free and thread-compatible.
#ifndef EVO_SERVER_SIM_MATH_H_
#define EVO_SERVER_SIM_MATH_H_

#include <cmath>
#include <cstdint>

namespace evo::sim {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kDegToRad = kPi / 180.0;

// Sine and cosine of `x` (radians), accurate to about 1 ulp for |x| < 1e6.
// Precondition: x is finite. Deterministic on every IEEE-754 double platform.
// Inline: it is the innermost call of every simulation step.
struct SinCosResult {
  double sin;
  double cos;
};
inline SinCosResult SinCos(double x);
inline double Sin(double x) { return SinCos(x).sin; }
inline double Cos(double x) { return SinCos(x).cos; }

// atan2(y, x) in [-pi, pi], accurate to a few ulp; Atan2(0, 0) is 0.
double Atan2(double y, double x);

inline double Sqrt(double x) { return std::sqrt(x); }  // IEEE-exact.

// Plain aggregates, like Box2D's b2Vec2: a default-constructed vector is
// uninitialised (so scratch arrays cost nothing); write Vec2{} for zero.
struct Vec2 {
  double x, y;
};
inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
inline double Dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
// The z component of the 3D cross product of (a, 0) and (b, 0).
inline double Cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
// w x r for an angular velocity w about +z.
inline Vec2 CrossSV(double w, Vec2 r) { return {-w * r.y, w * r.x}; }
// `v` turned by the rotation whose cosine and sine are c and s.
inline Vec2 Rotate(Vec2 v, double c, double s) {
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

struct Vec3 {
  double x, y, z;
};
inline Vec3 operator+(Vec3 a, Vec3 b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Vec3 operator-(Vec3 a, Vec3 b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 Cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Length(Vec3 a) { return Sqrt(Dot(a, a)); }

// Row-major 3x3 matrix: m[row][col]. Uninitialised by default, like Vec3.
struct Mat3 {
  double m[3][3];
  static Mat3 Zero() { return Mat3{{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}; }
  static Mat3 Identity() { return Mat3{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}; }
};
inline Vec3 operator*(const Mat3& a, Vec3 v);
inline Mat3 operator*(const Mat3& a, const Mat3& b);
inline Mat3 Transpose(const Mat3& a);
// Inverse of a symmetric positive-definite matrix (an inertia tensor) by
// cofactors. Precondition: det(a) != 0.
inline Mat3 InverseSymmetric(const Mat3& a);
// a^T v without forming the transpose.
inline Vec3 TransposeTimes(const Mat3& a, Vec3 v);

// Hamilton quaternion (w, x, y, z); a unit quaternion maps body axes to world
// axes.
struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};
inline Quat operator*(Quat a, Quat b);  // Hamilton product: rotation b, then a.
inline Quat Normalize(Quat q);
// Q(theta): the rotation by the rotation vector theta (angle |theta| about its
// axis); the identity when theta is exactly zero.
inline Quat FromRotationVector(Vec3 theta);
inline Mat3 ToMatrix(Quat q);

namespace math_internal {

// pi/2 = kPio2Hi + kPio2Mid + kPio2Lo to about 140 bits. kPio2Hi has 33
// significant bits, so q * kPio2Hi is exact for |q| < 2^20 (|x| < 1.6e6).
inline constexpr double kPio2Hi = 0x1.921fb54400000p+0;
inline constexpr double kPio2Mid = 0x1.0b4611a626331p-34;
inline constexpr double kPio2Lo = 0x1.1701b839a2520p-88;
inline constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;

// Taylor coefficients 1/n! with alternating signs. On |r| <= pi/4 the first
// omitted term is below 1e-19, far under half an ulp, so no minimax fit is
// needed.
//   sin r = r + r^3 (s3 + s5 r^2 + ... + s17 r^14)
//   cos r = 1 + r^2 (c2 + c4 r^2 + ... + c16 r^14)
inline constexpr double kS3 = -1.0 / 6.0;
inline constexpr double kS5 = 1.0 / 120.0;
inline constexpr double kS7 = -1.0 / 5040.0;
inline constexpr double kS9 = 1.0 / 362880.0;
inline constexpr double kS11 = -1.0 / 39916800.0;
inline constexpr double kS13 = 1.0 / 6227020800.0;
inline constexpr double kS15 = -1.0 / 1307674368000.0;
inline constexpr double kS17 = 1.0 / 355687428096000.0;
inline constexpr double kC2 = -1.0 / 2.0;
inline constexpr double kC4 = 1.0 / 24.0;
inline constexpr double kC6 = -1.0 / 720.0;
inline constexpr double kC8 = 1.0 / 40320.0;
inline constexpr double kC10 = -1.0 / 3628800.0;
inline constexpr double kC12 = 1.0 / 479001600.0;
inline constexpr double kC14 = -1.0 / 87178291200.0;
inline constexpr double kC16 = 1.0 / 20922789888000.0;

// Both kernels evaluate their polynomial in z = r^2 by Estrin's scheme rather
// than Horner's: the same accuracy, but a dependency chain of ~6 operations
// instead of ~16, and the chain, not the operation count, bounds a simulation
// step.
//   p(z) = (a0 + a1 z) + z^2 (a2 + a3 z) + z^4 [(a4 + a5 z) + z^2 (a6 + a7 z)]
inline double Estrin8(double z, double a0, double a1, double a2, double a3,
                      double a4, double a5, double a6, double a7) {
  const double z2 = z * z;
  const double z4 = z2 * z2;
  const double p03 = (a0 + a1 * z) + z2 * (a2 + a3 * z);
  const double p47 = (a4 + a5 * z) + z2 * (a6 + a7 * z);
  return p03 + z4 * p47;
}

inline double SinKernel(double r) {
  const double z = r * r;
  return r + (r * z) * Estrin8(z, kS3, kS5, kS7, kS9, kS11, kS13, kS15, kS17);
}

inline double CosKernel(double r) {
  const double z = r * r;
  return 1.0 + z * Estrin8(z, kC2, kC4, kC6, kC8, kC10, kC12, kC14, kC16);
}

}  // namespace math_internal

// Cody-Waite reduction: x = q (pi/2) + r with |r| <= pi/4, then the quadrant q
// mod 4 picks (+-sin r, +-cos r).
inline SinCosResult SinCos(double x) {
  // Adding and subtracting 1.5 * 2^52 rounds to the nearest integer (ties to
  // even) without a libm call; exact for |x * 2/pi| < 2^51.
  constexpr double kRoundMagic = 0x1.8p52;
  const double q = (x * math_internal::kTwoOverPi + kRoundMagic) - kRoundMagic;
  const double r =
      ((x - q * math_internal::kPio2Hi) - q * math_internal::kPio2Mid) -
      q * math_internal::kPio2Lo;
  const double s = math_internal::SinKernel(r);
  const double c = math_internal::CosKernel(r);
  // q is an integer below 2^21 in magnitude; & 3 of its two's complement gives
  // q mod 4.
  switch (static_cast<int64_t>(q) & 3) {
    case 0:
      return {s, c};
    case 1:
      return {c, -s};
    case 2:
      return {-s, -c};
    default:
      return {-c, s};
  }
}

// Inline: the 3D step calls these hundreds of times a step.
inline Vec3 operator*(const Mat3& a, Vec3 v) {
  return {a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
          a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
          a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z};
}

inline Vec3 TransposeTimes(const Mat3& a, Vec3 v) {
  return {a.m[0][0] * v.x + a.m[1][0] * v.y + a.m[2][0] * v.z,
          a.m[0][1] * v.x + a.m[1][1] * v.y + a.m[2][1] * v.z,
          a.m[0][2] * v.x + a.m[1][2] * v.y + a.m[2][2] * v.z};
}

inline Mat3 operator*(const Mat3& a, const Mat3& b) {
  Mat3 r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r.m[i][j] =
          a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
    }
  }
  return r;
}

inline Mat3 Transpose(const Mat3& a) {
  Mat3 r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[j][i];
  }
  return r;
}

inline Mat3 InverseSymmetric(const Mat3& a) {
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

inline Quat operator*(Quat a, Quat b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
          a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Quat Normalize(Quat q) {
  const double inv = 1.0 / Sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w * inv, q.x * inv, q.y * inv, q.z * inv};
}

inline Quat FromRotationVector(Vec3 theta) {
  const double angle = Length(theta);
  if (angle == 0.0) return Quat{};
  const SinCosResult h = SinCos(0.5 * angle);
  const double k = h.sin / angle;
  return {h.cos, k * theta.x, k * theta.y, k * theta.z};
}

inline Mat3 ToMatrix(Quat q) {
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

#endif  // EVO_SERVER_SIM_MATH_H_

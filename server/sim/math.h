// Small fixed-size vector algebra and the simulation's own transcendental functions.
//
// Every trace hash depends on the exact bits these functions return, so they never
// call the C library's sin, cos or atan2 (which differ between libm versions). sqrt is
// IEEE-754 correctly rounded everywhere, so std::sqrt is used as is. All angles are in
// radians. Everything here is pure, allocation-free and thread-compatible.
#ifndef EVO_SERVER_SIM_MATH_H_
#define EVO_SERVER_SIM_MATH_H_

#include <cmath>

namespace evo::sim {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kDegToRad = kPi / 180.0;

// Sine and cosine of `x` (radians), accurate to about 1 ulp for |x| < 1e6.
// Precondition: x is finite. Deterministic on every IEEE-754 double platform.
struct SinCosResult {
  double sin;
  double cos;
};
SinCosResult SinCos(double x);
inline double Sin(double x) { return SinCos(x).sin; }
inline double Cos(double x) { return SinCos(x).cos; }

// atan2(y, x) in [-pi, pi], accurate to a few ulp; Atan2(0, 0) is 0.
double Atan2(double y, double x);

inline double Sqrt(double x) { return std::sqrt(x); }  // IEEE-exact.

struct Vec2 {
  double x = 0, y = 0;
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
  double x = 0, y = 0, z = 0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 Cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Length(Vec3 a) { return Sqrt(Dot(a, a)); }

// Row-major 3x3 matrix: m[row][col].
struct Mat3 {
  double m[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  static Mat3 Identity() {
    Mat3 r;
    r.m[0][0] = r.m[1][1] = r.m[2][2] = 1;
    return r;
  }
};
Vec3 operator*(const Mat3& a, Vec3 v);
Mat3 operator*(const Mat3& a, const Mat3& b);
Mat3 Transpose(const Mat3& a);
// Inverse of a symmetric positive-definite matrix (an inertia tensor) by cofactors.
// Precondition: det(a) != 0.
Mat3 InverseSymmetric(const Mat3& a);
// a^T v without forming the transpose.
Vec3 TransposeTimes(const Mat3& a, Vec3 v);

// Hamilton quaternion (w, x, y, z); a unit quaternion maps body axes to world axes.
struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};
Quat operator*(Quat a, Quat b);  // Hamilton product: rotation b, then a.
Quat Normalize(Quat q);
// Q(theta): the rotation by the rotation vector theta (angle |theta| about its axis);
// the identity when theta is exactly zero.
Quat FromRotationVector(Vec3 theta);
Mat3 ToMatrix(Quat q);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_MATH_H_

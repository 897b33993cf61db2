#include "server/sim/body.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace evo::sim {
namespace {

absl::Status CheckMotors(const std::vector<Motor>& motors, const char* axis) {
  for (size_t k = 0; k < motors.size(); ++k) {
    const Motor& m = motors[k];
    if (!std::isfinite(m.rest) || !std::isfinite(m.phase) ||
        !std::isfinite(m.amplitude) || m.amplitude < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "motor.", axis, "[", k,
          "] needs finite rest and phase and a finite amplitude >= 0"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidatePhenotype(const Phenotype& p) {
  const Body& b = p.body;
  if (b.dims != 2 && b.dims != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("body.dims is ", b.dims, "; it must be 2 or 3"));
  }
  const int n = b.limb_count();
  if (n < 1 || n > kMaxLimbs) {
    return absl::InvalidArgumentError(absl::StrCat(
        "body has ", n, " limbs; it must have between 1 and ", kMaxLimbs));
  }
  if (b.length.size() != b.parent.size() || b.mass.size() != b.parent.size()) {
    return absl::InvalidArgumentError(
        "body.parent, body.length and body.mass must have one entry per limb");
  }
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    const int lo = 0, hi = k;
    if (b.parent[i] < lo || b.parent[i] > hi || (k == 0 && b.parent[i] != 0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("body.parent[", k, "] is ", b.parent[i],
                       "; it must be in [0, ", hi, "]"));
    }
    if (!(b.length[i] > 0 && std::isfinite(b.length[i]))) {
      return absl::InvalidArgumentError(
          absl::StrCat("body.length[", k, "] must be finite and > 0"));
    }
    if (!(b.mass[i] > 0 && std::isfinite(b.mass[i]))) {
      return absl::InvalidArgumentError(
          absl::StrCat("body.mass[", k, "] must be finite and > 0"));
    }
  }
  const MotorProgram& m = p.motor;
  if (!(m.rate_hz > 0 && std::isfinite(m.rate_hz))) {
    return absl::InvalidArgumentError("motor.rate_hz must be finite and > 0");
  }
  if (static_cast<int>(m.pitch.size()) != n) {
    return absl::InvalidArgumentError(
        "motor.pitch must have one entry per limb");
  }
  const size_t yaw_size = b.dims == 3 ? static_cast<size_t>(n) : 0;
  if (m.yaw.size() != yaw_size) {
    return absl::InvalidArgumentError(
        "motor.yaw must have one entry per limb in 3D and none in 2D");
  }
  absl::Status s = CheckMotors(m.pitch, "pitch");
  if (!s.ok()) return s;
  return CheckMotors(m.yaw, "yaw");
}

}  // namespace evo::sim

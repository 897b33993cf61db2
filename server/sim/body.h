// The expressed form of a genome: a body (nodes joined by rigid limbs) and the
// motor program that swings its joints (docs/model.md sections 2 and 3).
#ifndef EVO_SERVER_SIM_BODY_H_
#define EVO_SERVER_SIM_BODY_H_

#include <vector>

#include "absl/status/status.h"

namespace evo::sim {

// Bodies have at most this many limbs (so kMaxLimbs + 1 nodes). morph2d and
// morph3d reach 12, the vertebrates 18; the headroom is for future body
// plans.
inline constexpr int kMaxLimbs = 32;
inline constexpr int kMaxNodes = kMaxLimbs + 1;

// Limb k joins node parent[k] to node k + 1; limb 0 (the root) joins nodes 0
// and 1 and parent[0] is 0 by convention. Node 0 is the head. Units: metres and
// kilograms.
struct Body {
  int dims = 2;                // 2 (planar) or 3.
  std::vector<int> parent;     // parent[k] in [0, k]; one entry per limb.
  std::vector<double> length;  // metres, > 0.
  std::vector<double>
      mass;  // kilograms, > 0 (1 kg/m times length for our species).

  int limb_count() const { return static_cast<int>(parent.size()); }
  int node_count() const { return limb_count() + 1; }
};

// One rotation axis of one joint:
//   theta(t) = rest + (on ? amplitude : 0) * sin(2 pi rate t + phase) (radians)
struct Motor {
  double rest = 0;       // radians
  double amplitude = 0;  // radians, >= 0
  double phase = 0;      // radians
  bool on = false;
};

// Limb k >= 1 is turned from its reference direction by its own joint; entry 0
// is unused (the root limb defines the body frame). In 2D only `pitch` is used
// (the planar angle); in 3D a joint turns by yaw about the reference z, then by
// pitch.
struct MotorProgram {
  double rate_hz = 1;        // The figure's one global rate, > 0.
  std::vector<Motor> pitch;  // One per limb.
  std::vector<Motor> yaw;    // One per limb in 3D; empty in 2D.
};

struct Phenotype {
  Body body;
  MotorProgram motor;
};

// OK, or INVALID_ARGUMENT naming the offending field: dims, limb count,
// parents, lengths, masses, motor sizes and finiteness.
absl::Status ValidatePhenotype(const Phenotype& phenotype);

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_BODY_H_

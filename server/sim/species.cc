#include "server/sim/species.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/sim/exact_number.h"
#include "server/sim/math.h"
#include "server/sim/series.h"

namespace evo::sim {
namespace {

constexpr double kLinearDensity = 1.0;  // kg per metre of limb.

// An attribute's range: a normalised value v maps to lo + v * (hi - lo). Angles
// are mapped in degrees first and then converted, so the documented ranges are
// exact.
struct Range {
  double lo, hi;
  double Map(double v) const { return lo + v * (hi - lo); }
  double MapDegrees(double v) const { return Map(v) * kDegToRad; }
};
constexpr Range kAmplitudeDeg{0, 90};
constexpr Range kPhase{0, kTwoPi};
constexpr Range kLength{0.1, 0.4};
constexpr double kSwitchOn = 0.5;  // A switch is on when its value is >= 0.5.

double Rate(double gene) { return 0.25 + 2.25 * gene; }

void AddLimb(int parent, double length, Body* body) {
  body->parent.push_back(parent);
  body->length.push_back(length);
  body->mass.push_back(length * kLinearDensity);
}

// docs/model.md 3.1: a chain of five 0.2 m limbs; joint j (at node j + 1) drives
// limb j + 1 from genes 4j .. 4j+3 (amplitude, phase, switch, rest); gene 16 is
// the rate.
Phenotype ExpressWalker2d(absl::Span<const double> g) {
  constexpr Range kRestDeg{-90, 90};
  Phenotype p;
  p.body.dims = 2;
  p.motor.pitch.resize(5);
  for (int k = 0; k < 5; ++k) AddLimb(k, 0.2, &p.body);
  for (int j = 0; j < 4; ++j) {
    Motor& m = p.motor.pitch[static_cast<size_t>(j + 1)];
    m.amplitude = kAmplitudeDeg.MapDegrees(g[4 * j + 0]);
    m.phase = kPhase.Map(g[4 * j + 1]);
    m.on = g[4 * j + 2] >= kSwitchOn;
    m.rest = kRestDeg.MapDegrees(g[4 * j + 3]);
  }
  p.motor.rate_hz = Rate(g[16]);
  return p;
}

// The limb count, parents and lengths shared by morph2d and morph3d
// (docs/model.md 3.2): gene 0 the limb count, genes 1-5 the parent series, 6-10 the
// length series (limb 0 takes the length series' value for j = n).
int ExpressMorphBody(absl::Span<const double> g, Body* body) {
  const int n = 2 + DecodeInt(g[0], 11);
  const std::vector<double> parent_v = GenerateSeries(&g[1], n);
  const std::vector<double> length_v = GenerateSeries(&g[6], n);
  AddLimb(0, kLength.Map(length_v[static_cast<size_t>(n - 1)]), body);
  for (int k = 1; k < n; ++k) {
    const double v = parent_v[static_cast<size_t>(k - 1)];
    const int parent = std::min(k, static_cast<int>(std::floor(v * (k + 1))));
    AddLimb(parent, kLength.Map(length_v[static_cast<size_t>(k - 1)]), body);
  }
  return n;
}

// Fills one motor axis of limbs 1..n-1 from four series (rest, amplitude,
// phase, switch) whose first genes are at the given indices.
void ExpressMotorAxis(absl::Span<const double> g, int n, Range rest_deg,
                      int rest_gene, int amplitude_gene, int phase_gene,
                      int switch_gene, std::vector<Motor>* motors) {
  const std::vector<double> rest = GenerateSeries(&g[rest_gene], n);
  const std::vector<double> amplitude = GenerateSeries(&g[amplitude_gene], n);
  const std::vector<double> phase = GenerateSeries(&g[phase_gene], n);
  const std::vector<double> on = GenerateSeries(&g[switch_gene], n);
  motors->assign(static_cast<size_t>(n), Motor{});
  for (int k = 1; k < n; ++k) {
    const size_t j = static_cast<size_t>(k - 1);  // Series index j = k.
    Motor& m = (*motors)[static_cast<size_t>(k)];
    m.rest = rest_deg.MapDegrees(rest[j]);
    m.amplitude = kAmplitudeDeg.MapDegrees(amplitude[j]);
    m.phase = kPhase.Map(phase[j]);
    m.on = on[j] >= kSwitchOn;
  }
}

// docs/model.md 3.2: rest 11-15 in [-150, 150] deg, amplitude 16-20, phase 21-25,
// switch 26-30, rate 31.
Phenotype ExpressMorph2d(absl::Span<const double> g) {
  Phenotype p;
  p.body.dims = 2;
  const int n = ExpressMorphBody(g, &p.body);
  ExpressMotorAxis(g, n, Range{-150, 150}, 11, 16, 21, 26, &p.motor.pitch);
  p.motor.rate_hz = Rate(g[31]);
  return p;
}

// docs/model.md 3.3: rest pitch 11-15 [-90, 90] deg, rest yaw 16-20 [-180, 180] deg,
// pitch amplitude 21-25, yaw amplitude 26-30, pitch phase 31-35, yaw phase
// 36-40, pitch switch 41-45, yaw switch 46-50, rate 51.
Phenotype ExpressMorph3d(absl::Span<const double> g) {
  Phenotype p;
  p.body.dims = 3;
  const int n = ExpressMorphBody(g, &p.body);
  ExpressMotorAxis(g, n, Range{-90, 90}, 11, 21, 31, 41, &p.motor.pitch);
  ExpressMotorAxis(g, n, Range{-180, 180}, 16, 26, 36, 46, &p.motor.yaw);
  p.motor.rate_hz = Rate(g[51]);
  return p;
}

// Vertebrates (docs/model.md 3.4): a spine of N segments, each a spine limb
// and a pair of legs at its far end. Segment s is limbs 3s (the spine: node
// 3s - 2, or the head for s = 0, to node 3s + 1), 3s + 1 (the left leg) and
// 3s + 2 (the right leg), both from node 3s + 1, whose reference is segment
// s's spine. Series run along the spine: a spine attribute's value j goes to
// segment j (segments 1..N-1 have spine joints), a leg attribute's value j to
// segment j - 1, so a phase series' step turns into a wave travelling down the
// spine.
struct VertebrateLayout {
  int segments;
  std::vector<double> spine_length, leg_length;  // one value per segment
};

// Genes 0-10, shared by both vertebrates: N = 2 + int(g_0, 5), the spine
// lengths 1-5 and the leg lengths 6-10.
VertebrateLayout ExpressVertebrateBody(absl::Span<const double> g, Body* body) {
  VertebrateLayout layout;
  layout.segments = 2 + DecodeInt(g[0], 5);
  const int n = layout.segments;
  layout.spine_length = GenerateSeries(&g[1], n);
  layout.leg_length = GenerateSeries(&g[6], n);
  for (int s = 0; s < n; ++s) {
    const size_t j = static_cast<size_t>(s);
    const int spine_start = s == 0 ? 0 : 3 * s - 2;
    AddLimb(spine_start, kLength.Map(layout.spine_length[j]), body);
    for (int side = 0; side < 2; ++side) {
      AddLimb(3 * s + 1, kLength.Map(layout.leg_length[j]), body);
    }
  }
  return layout;
}

// One motor axis's four series (rest, amplitude, phase, switch) starting at
// `first` and five genes apart, generated for `count` values.
struct AxisSeries {
  std::vector<double> rest, amplitude, phase, on;
};
AxisSeries AxisSeriesAt(absl::Span<const double> g, int first, int stride,
                        int count) {
  return {GenerateSeries(&g[static_cast<size_t>(first)], count),
          GenerateSeries(&g[static_cast<size_t>(first + stride)], count),
          GenerateSeries(&g[static_cast<size_t>(first + 2 * stride)], count),
          GenerateSeries(&g[static_cast<size_t>(first + 3 * stride)], count)};
}

Motor MotorFrom(const AxisSeries& a, size_t j, Range rest_deg,
                Range amplitude_deg = kAmplitudeDeg) {
  Motor m;
  m.rest = rest_deg.MapDegrees(a.rest[j]);
  m.amplitude = amplitude_deg.MapDegrees(a.amplitude[j]);
  m.phase = kPhase.Map(a.phase[j]);
  m.on = a.on[j] >= kSwitchOn;
  return m;
}

// A backbone bends little: the legs carry and push the body.
constexpr Range kSpineRestDeg{-30, 30};
constexpr Range kSpineAmplitudeDeg{0, 30};

// docs/model.md 3.4: spine rest 11-15 in [-30, 30] deg, amplitude 16-20 in
// [0, 30] deg, phase 21-25, switch 26-30; leg rest 31-35 in [-150, -30] deg,
// amplitude 36-40, phase 41-45, switch 46-50; the right leg's phase offset 51;
// rate 52. The right leg is the left one a phase offset later.
Phenotype ExpressVertebrate2d(absl::Span<const double> g) {
  constexpr Range kLegRestDeg{-150, -30};
  Phenotype p;
  p.body.dims = 2;
  const VertebrateLayout layout = ExpressVertebrateBody(g, &p.body);
  const int n = layout.segments;
  const AxisSeries spine = AxisSeriesAt(g, 11, 5, n - 1);
  const AxisSeries leg = AxisSeriesAt(g, 31, 5, n);
  const double offset = kPhase.Map(g[51]);
  p.motor.pitch.assign(static_cast<size_t>(3 * n), Motor{});
  for (int s = 0; s < n; ++s) {
    const size_t k = static_cast<size_t>(3 * s);
    if (s > 0) {
      p.motor.pitch[k] = MotorFrom(spine, static_cast<size_t>(s - 1),
                                   kSpineRestDeg, kSpineAmplitudeDeg);
    }
    Motor left = MotorFrom(leg, static_cast<size_t>(s), kLegRestDeg);
    Motor right = left;
    right.phase = left.phase + offset;
    p.motor.pitch[k + 1] = left;
    p.motor.pitch[k + 2] = right;
  }
  p.motor.rate_hz = Rate(g[52]);
  return p;
}

// docs/model.md 3.4: the spine's pitch and yaw axes from genes 11-50 (rest
// pitch, rest yaw, amplitudes, phases, switches, as morph3d's 11-50 with rests
// in [-30, 30] deg and amplitudes in [0, 30] deg), the legs' from 51-90 (rest
// pitch [-90, 0] deg: level to straight down; rest yaw [0, 180] deg: the left
// side), the right leg's phase offset 91 and the rate 92. The right leg is the
// left one mirrored through the spine's vertical plane (yaw rest negated, yaw
// swing reversed: phase + pi) and a phase offset later.
Phenotype ExpressVertebrate3d(absl::Span<const double> g) {
  constexpr Range kLegPitchDeg{-90, 0};
  constexpr Range kLegYawDeg{0, 180};
  Phenotype p;
  p.body.dims = 3;
  const VertebrateLayout layout = ExpressVertebrateBody(g, &p.body);
  const int n = layout.segments;
  const AxisSeries spine_pitch = AxisSeriesAt(g, 11, 10, n - 1);
  const AxisSeries spine_yaw = AxisSeriesAt(g, 16, 10, n - 1);
  const AxisSeries leg_pitch = AxisSeriesAt(g, 51, 10, n);
  const AxisSeries leg_yaw = AxisSeriesAt(g, 56, 10, n);
  const double offset = kPhase.Map(g[91]);
  p.motor.pitch.assign(static_cast<size_t>(3 * n), Motor{});
  p.motor.yaw.assign(static_cast<size_t>(3 * n), Motor{});
  for (int s = 0; s < n; ++s) {
    const size_t k = static_cast<size_t>(3 * s);
    const size_t j = static_cast<size_t>(s);
    if (s > 0) {
      p.motor.pitch[k] =
          MotorFrom(spine_pitch, j - 1, kSpineRestDeg, kSpineAmplitudeDeg);
      p.motor.yaw[k] =
          MotorFrom(spine_yaw, j - 1, kSpineRestDeg, kSpineAmplitudeDeg);
    }
    const Motor pitch = MotorFrom(leg_pitch, j, kLegPitchDeg);
    const Motor yaw = MotorFrom(leg_yaw, j, kLegYawDeg);
    p.motor.pitch[k + 1] = pitch;
    p.motor.yaw[k + 1] = yaw;
    Motor right_pitch = pitch, right_yaw = yaw;
    right_pitch.phase = pitch.phase + offset;
    right_yaw.rest = -yaw.rest;
    right_yaw.phase = yaw.phase + offset + kPi;
    p.motor.pitch[k + 2] = right_pitch;
    p.motor.yaw[k + 2] = right_yaw;
  }
  p.motor.rate_hz = Rate(g[92]);
  return p;
}

// The motor layouts: the gene indices and ranges of the expressions above.
using A = MotorAttribute;
using G = LimbGroup;
constexpr MotorAxis kP = MotorAxis::kPitch, kY = MotorAxis::kYaw;
constexpr MotorChannel kWalker2dChannels[] = {
    {kP, A::kAmplitude, G::kAll, 0, 4, 4, 0, 90},
    {kP, A::kPhase, G::kAll, 1, 4, 4},
    {kP, A::kSwitch, G::kAll, 2, 4, 4},
    {kP, A::kRest, G::kAll, 3, 4, 4, -90, 90},
};
constexpr MotorChannel kMorph2dChannels[] = {
    {kP, A::kRest, G::kAll, 11, 0, 0, -150, 150},
    {kP, A::kAmplitude, G::kAll, 16, 0, 0, 0, 90},
    {kP, A::kPhase, G::kAll, 21},
    {kP, A::kSwitch, G::kAll, 26},
};
constexpr MotorChannel kMorph3dChannels[] = {
    {kP, A::kRest, G::kAll, 11, 0, 0, -90, 90},
    {kY, A::kRest, G::kAll, 16, 0, 0, -180, 180},
    {kP, A::kAmplitude, G::kAll, 21, 0, 0, 0, 90},
    {kY, A::kAmplitude, G::kAll, 26, 0, 0, 0, 90},
    {kP, A::kPhase, G::kAll, 31},
    {kY, A::kPhase, G::kAll, 36},
    {kP, A::kSwitch, G::kAll, 41},
    {kY, A::kSwitch, G::kAll, 46},
};
constexpr MotorChannel kVertebrate2dChannels[] = {
    {kP, A::kRest, G::kSpine, 11, 0, 0, -30, 30},
    {kP, A::kAmplitude, G::kSpine, 16, 0, 0, 0, 30},
    {kP, A::kPhase, G::kSpine, 21},
    {kP, A::kSwitch, G::kSpine, 26},
    {kP, A::kRest, G::kLegs, 31, 0, 0, -150, -30},
    {kP, A::kAmplitude, G::kLegs, 36, 0, 0, 0, 90},
    {kP, A::kPhase, G::kLegs, 41},
    {kP, A::kSwitch, G::kLegs, 46},
};
constexpr MotorChannel kVertebrate3dChannels[] = {
    {kP, A::kRest, G::kSpine, 11, 0, 0, -30, 30},
    {kY, A::kRest, G::kSpine, 16, 0, 0, -30, 30},
    {kP, A::kAmplitude, G::kSpine, 21, 0, 0, 0, 30},
    {kY, A::kAmplitude, G::kSpine, 26, 0, 0, 0, 30},
    {kP, A::kPhase, G::kSpine, 31},
    {kY, A::kPhase, G::kSpine, 36},
    {kP, A::kSwitch, G::kSpine, 41},
    {kY, A::kSwitch, G::kSpine, 46},
    {kP, A::kRest, G::kLegs, 51, 0, 0, -90, 0},
    {kY, A::kRest, G::kLegs, 56, 0, 0, 0, 180},
    {kP, A::kAmplitude, G::kLegs, 61, 0, 0, 0, 90},
    {kY, A::kAmplitude, G::kLegs, 66, 0, 0, 0, 90},
    {kP, A::kPhase, G::kLegs, 71},
    {kY, A::kPhase, G::kLegs, 76},
    {kP, A::kSwitch, G::kLegs, 81},
    {kY, A::kSwitch, G::kLegs, 86},
};
const MotorLayout kWalker2dMotor{kWalker2dChannels, 16};
const MotorLayout kMorph2dMotor{kMorph2dChannels, 31};
const MotorLayout kMorph3dMotor{kMorph3dChannels, 51};
const MotorLayout kVertebrate2dMotor{kVertebrate2dChannels, 52, 51};
const MotorLayout kVertebrate3dMotor{kVertebrate3dChannels, 92, 91};

const Species kWalker2d{
    "walker2d",
    17,
    2,
    "the seed's five-limb planar chain: 4 joints x (amplitude, "
    "phase, switch, rest) + rate",
    &ExpressWalker2d,
    &kWalker2dMotor};
const Species kMorph2d{
    "morph2d",
    32,
    2,
    "planar tree of 2-12 limbs from periodic series generators",
    &ExpressMorph2d,
    &kMorph2dMotor};
const Species kMorph3d{
    "morph3d",
    52,
    3,
    "3D tree of 2-12 limbs, pitch and yaw joints, from series "
    "generators",
    &ExpressMorph3d,
    &kMorph3dMotor};
const Species kVertebrate2d{
    "vertebrate2d",
    53,
    2,
    "planar spine of 2-6 segments, each with a pair of legs; series "
    "along the spine",
    &ExpressVertebrate2d,
    &kVertebrate2dMotor};
const Species kVertebrate3d{
    "vertebrate3d",
    93,
    3,
    "3D spine of 2-6 segments, each with a mirrored pair of legs; "
    "series along the spine",
    &ExpressVertebrate3d,
    &kVertebrate3dMotor};
const Species* const kAllSpecies[] = {&kWalker2d, &kMorph2d, &kMorph3d,
                                      &kVertebrate2d, &kVertebrate3d};

std::string KnownNames() {
  std::vector<absl::string_view> names;
  for (const Species* s : kAllSpecies) names.push_back(s->name);
  return absl::StrJoin(names, ", ");
}

}  // namespace

const Species& Walker2dSpecies() { return kWalker2d; }
const Species& Morph2dSpecies() { return kMorph2d; }
const Species& Morph3dSpecies() { return kMorph3d; }
const Species& Vertebrate2dSpecies() { return kVertebrate2d; }
const Species& Vertebrate3dSpecies() { return kVertebrate3d; }

absl::Span<const Species* const> AllSpecies() { return kAllSpecies; }

absl::StatusOr<const Species*> FindSpecies(absl::string_view name) {
  for (const Species* s : kAllSpecies) {
    if (s->name == name) return s;
  }
  return absl::NotFoundError(
      absl::StrCat("species \"", absl::CHexEscape(name),
                   "\" is unknown; known species: ", KnownNames()));
}

absl::Status ValidateGenes(const Species& species,
                           absl::Span<const double> genes) {
  if (static_cast<int>(genes.size()) != species.gene_count) {
    return absl::InvalidArgumentError(
        absl::StrCat("genes has ", genes.size(), " values; species ",
                     species.name, " takes exactly ", species.gene_count));
  }
  for (size_t i = 0; i < genes.size(); ++i) {
    const double g = genes[i];
    if (!(g >= 0.0 && g <= 1.0)) {  // Also rejects NaN.
      return absl::InvalidArgumentError(
          absl::StrCat("genes[", i, "] is ", ExactNumber(g),
                       "; every gene must be a finite number in [0, 1]"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Phenotype> Express(absl::string_view species,
                                  absl::Span<const double> genes) {
  absl::StatusOr<const Species*> found = FindSpecies(species);
  if (!found.ok()) return absl::InvalidArgumentError(found.status().message());
  absl::Status valid = ValidateGenes(**found, genes);
  if (!valid.ok()) return valid;
  return (*found)->express(genes);
}

}  // namespace evo::sim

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

const Species kWalker2d{
    "walker2d", 17, 2,
    "the seed's five-limb planar chain: 4 joints x (amplitude, "
    "phase, switch, rest) + rate",
    &ExpressWalker2d};
const Species kMorph2d{
    "morph2d", 32, 2,
    "planar tree of 2-12 limbs from periodic series generators",
    &ExpressMorph2d};
const Species kMorph3d{
    "morph3d", 52, 3,
    "3D tree of 2-12 limbs, pitch and yaw joints, from series "
    "generators",
    &ExpressMorph3d};
const Species* const kAllSpecies[] = {&kWalker2d, &kMorph2d, &kMorph3d};

std::string KnownNames() {
  std::vector<absl::string_view> names;
  for (const Species* s : kAllSpecies) names.push_back(s->name);
  return absl::StrJoin(names, ", ");
}

}  // namespace

const Species& Walker2dSpecies() { return kWalker2d; }
const Species& Morph2dSpecies() { return kMorph2d; }
const Species& Morph3dSpecies() { return kMorph3d; }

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

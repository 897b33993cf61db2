// Clip behaviours (docs/model.md 6.8): one genome's motor program moved onto
// another genome's body, of the same species or another, through the
// periodic series generator's mapping. The series genes that spread a joint
// attribute over a body's joints spread it over any other body too, so the
// pattern (a travelling wave, a rest pose, which joints move) comes along.
//
// Pure and deterministic: no randomness, no I/O. Thread-safe.
#ifndef EVO_SERVER_EVOLUTION_TRANSPLANT_H_
#define EVO_SERVER_EVOLUTION_TRANSPLANT_H_

#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "server/sim/series.h"
#include "server/sim/species.h"

namespace evo::evolution {

// The body's genes with the motor program of `motor_genes` in place of its
// own: for every motor channel of the body's species, the motor species'
// matching channel (the same axis and attribute; the same limb group, else
// every-limb, else the legs, else the spine), its values moved from the
// motor species' range to the body's (rest and amplitude, in degrees,
// clamped to the body's range). Series are copied gene for gene (their low
// and high mapped); a series onto per-joint genes (walker2d) is generated for
// its joints; per-joint genes onto a series are fitted by the series that
// comes closest (least squares over every period, start and step). The rate
// always comes along, the vertebrates' phase offset between vertebrates. A
// channel with no match (yaw from a planar figure) keeps the body's genes.
// INVALID_ARGUMENT naming "body" or "motor" when genes fail ValidateGenes.
absl::StatusOr<std::vector<double>> TransplantMotor(
    const sim::Species& body_species, absl::Span<const double> body_genes,
    const sim::Species& motor_species, absl::Span<const double> motor_genes);

// The series genes (size, start, step, low, high) whose values at joints
// 1..values.size() come closest to `values` (each in [0, 1]) in squared
// error; ties go to the smallest period, then start, then step. Exact when
// the values are a series. Precondition: values is not empty.
sim::SeriesGenes FitSeries(absl::Span<const double> values);

}  // namespace evo::evolution

#endif  // EVO_SERVER_EVOLUTION_TRANSPLANT_H_

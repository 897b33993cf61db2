// The species registry: each species names a gene layout and how a genome of it
// is expressed into a Phenotype (docs/model.md sections 1-3). Adding a body plan
// means adding one Species entry; nothing else in the simulation knows species
// by name.
#ifndef EVO_SERVER_SIM_SPECIES_H_
#define EVO_SERVER_SIM_SPECIES_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "server/sim/body.h"

namespace evo::sim {

// Where a species keeps its motor program (docs/model.md 6.8): the genes of
// each joint attribute, so that a motor program can be moved from one body or
// species to another (evolution/transplant.h).
enum class MotorAxis { kPitch, kYaw };
enum class MotorAttribute { kRest, kAmplitude, kPhase, kSwitch };
// Which limbs a channel drives: every jointed limb (walker2d, the morphs), or
// a vertebrate's spine or legs.
enum class LimbGroup { kAll, kSpine, kLegs };

struct MotorChannel {
  MotorAxis axis;
  MotorAttribute attribute;
  LimbGroup group;
  // A series (joints == 0): the five genes first_gene .. first_gene + 4. Else
  // one gene per joint, joint j's at first_gene + j * stride.
  int first_gene;
  int joints = 0;
  int stride = 0;
  // Rest and amplitude: a normalised value v is lo + v (hi - lo) degrees.
  // Phase and switch: 0 and 1 (their meaning is the same in every species).
  double lo = 0, hi = 1;
};

struct MotorLayout {
  absl::Span<const MotorChannel> channels;
  int rate_gene;               // rate = 0.25 + 2.25 g Hz in every species
  int phase_offset_gene = -1;  // vertebrates: the right leg's offset; else -1
};

struct Species {
  absl::string_view name;  // Stable identifier stored with every genome.
  int gene_count;          // Every genome of the species has exactly this many.
  int dims;                // 2 or 3.
  absl::string_view description;  // One line for humans.
  // Expresses a genome that has already passed ValidateGenes.
  Phenotype (*express)(absl::Span<const double> genes);
  const MotorLayout* motor;  // never null; lives forever
};

// Every registered species, in a fixed order. The pointers live forever.
absl::Span<const Species* const> AllSpecies();

// The species called `name`, or NOT_FOUND (listing the known names).
absl::StatusOr<const Species*> FindSpecies(absl::string_view name);

// OK, or INVALID_ARGUMENT when the length is wrong or some gene is NaN,
// infinite or outside [0, 1]; the message names the first offending index and
// its value.
absl::Status ValidateGenes(const Species& species,
                           absl::Span<const double> genes);

// FindSpecies + ValidateGenes + express. Unknown species give INVALID_ARGUMENT
// (the caller asked for something that cannot exist), bad genes as
// ValidateGenes.
absl::StatusOr<Phenotype> Express(absl::string_view species,
                                  absl::Span<const double> genes);

// The species of docs/model.md, for callers that need them directly.
const Species& Walker2dSpecies();
const Species& Morph2dSpecies();
const Species& Morph3dSpecies();
const Species& Vertebrate2dSpecies();
const Species& Vertebrate3dSpecies();

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_SPECIES_H_

// The one place where generated evo.v1 types meet the domain types of sim,
// evolution and storage. Nothing below server/service includes a .pb.h.
#ifndef EVO_SERVER_SERVICE_CONVERT_H_
#define EVO_SERVER_SERVICE_CONVERT_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "evo/v1/evo.pb.h"
#include "server/evolution/breeding.h"
#include "server/sim/evaluate.h"
#include "server/sim/path.h"
#include "server/sim/settings.h"
#include "server/storage/store.h"

namespace evo::service {

namespace v1 = ::evo::v1;

// Unset fields take the physics version's defaults (docs/model.md 4, 7; an
// unset version is the latest, 2); the result is validated (INVALID_ARGUMENT
// naming "settings.<field>").
absl::StatusOr<sim::Settings> SettingsFromProto(
    const v1::SimulationSettings& proto);
void SettingsToProto(const sim::Settings& settings,
                     v1::SimulationSettings* proto);

// Unset fields and UNSPECIFIED enums take `base`'s values. Not validated here
// (the population size matters): see evolution::ValidateBreedingSettings.
absl::StatusOr<evolution::BreedingSettings> BreedingFromProto(
    const v1::BreedingSettings& proto, const evolution::BreedingSettings& base);
void BreedingToProto(const evolution::BreedingSettings& settings,
                     v1::BreedingSettings* proto);

absl::StatusOr<storage::FitnessMetric> FitnessFromProto(
    v1::FitnessMetric metric);
v1::FitnessMetric FitnessToProto(storage::FitnessMetric metric);
// UNSPECIFIED means PRIVATE; an unknown value is INVALID_ARGUMENT.
absl::StatusOr<storage::Visibility> VisibilityFromProto(
    v1::Visibility visibility);
v1::Visibility VisibilityToProto(storage::Visibility visibility);
v1::Origin OriginToProto(evolution::Origin origin);
v1::EvaluationState StateToProto(storage::GenomeState state);
absl::StatusOr<storage::GenomeState> StateFromProto(v1::EvaluationState state);

void MetricsToProto(const sim::Evaluation& evaluation, v1::Metrics* proto);
// The inverse of MetricsToProto, bit for bit (doubles travel as IEEE 754
// binary64), without a trace. Not validated.
sim::Evaluation MetricsFromProto(const v1::Metrics& proto);
// A fitness path as given, and back (bit-exact).
sim::TargetPath PathFromProto(const v1::FitnessPath& proto);
void PathToProto(const sim::TargetPath& path, v1::FitnessPath* proto);
// The path compiled for a species' figures. INVALID_ARGUMENT naming
// `field`.points[i] or `field`.times[i] for a bad path; the species' own
// error for an unknown species.
absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> CompilePathFor(
    const sim::TargetPath& path, const std::string& species,
    absl::string_view field);
// A MAP-Elites grid from the API, unset fields defaulted (MapElitesSettings
// in evo.proto) and validated: INVALID_ARGUMENT naming map_elites.x.measure,
// map_elites.y.bins, map_elites.x (min >= max) and so on. And back, every
// field set.
absl::StatusOr<storage::MapElitesGrid> MapElitesFromProto(
    const v1::MapElitesSettings& proto);
void MapElitesToProto(const storage::MapElitesGrid& grid,
                      v1::MapElitesSettings* proto);
void TraceToProto(const sim::MotionTrace& trace, v1::MotionTrace* proto);

std::vector<double> GenesFromProto(
    const google::protobuf::RepeatedField<double>& genes);

// `state` is the population's evolution state as the engine sees it.
void PopulationToProto(const storage::PopulationRecord& population,
                       const storage::GenerationSummary& latest,
                       v1::EvolutionState state, v1::Population* proto);
// `population` is the genome's own (for its species and the evaluation's step
// count).
void GenomeToProto(const storage::GenomeRecord& genome,
                   const storage::PopulationRecord& population,
                   v1::Genome* proto);
void SummaryToProto(const storage::GenerationSummary& summary,
                    v1::GenerationStats* proto);

v1::SessionRole RoleToProto(storage::SessionRole role);
// A stored event (never SNAPSHOT or PROGRESS, which are not stored).
void SessionEventToProto(const storage::SessionEvent& event,
                         v1::SessionEvent* proto);
// `population` is the entry's genome's own.
void GalleryEntryToProto(const storage::GalleryEntry& entry,
                         const storage::PopulationRecord& population,
                         v1::GalleryEntry* proto);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_CONVERT_H_

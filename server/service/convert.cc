#include "server/service/convert.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "google/protobuf/util/time_util.h"
#include "server/service/names.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

template <typename T, typename P>
void Take(bool has, P value, T* out) {
  if (has) *out = static_cast<T>(value);
}

google::protobuf::Timestamp TimestampFromMs(int64_t ms) {
  return google::protobuf::util::TimeUtil::MillisecondsToTimestamp(ms);
}

}  // namespace

absl::StatusOr<sim::Settings> SettingsFromProto(
    const v1::SimulationSettings& p) {
  // Unset means the latest physics; each version brings its own defaults.
  const int version =
      p.has_physics_version() ? p.physics_version() : sim::kLatestPhysicsVersion;
  if (version != 1 && version != 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("settings.physics_version is ", version,
                     "; it must be 1 or 2 (or unset, meaning 2)"));
  }
  sim::Settings s = sim::DefaultSettings(version);
  Take(p.has_duration_s(), p.duration_s(), &s.duration_s);
  Take(p.has_frame_rate(), p.frame_rate(), &s.frame_rate);
  Take(p.has_steps_per_second(), p.steps_per_second(), &s.steps_per_second);
  Take(p.has_gravity(), p.gravity(), &s.gravity);
  Take(p.has_restitution(), p.restitution(), &s.restitution);
  Take(p.has_restitution_threshold(), p.restitution_threshold(),
       &s.restitution_threshold);
  Take(p.has_friction(), p.friction(), &s.friction);
  Take(p.has_linear_damping(), p.linear_damping(), &s.linear_damping);
  Take(p.has_angular_damping(), p.angular_damping(), &s.angular_damping);
  Take(p.has_impulse_iterations(), p.impulse_iterations(),
       &s.impulse_iterations);
  Take(p.has_muscle_strength(), p.muscle_strength(), &s.muscle_strength);
  Take(p.has_muscle_power(), p.muscle_power(), &s.muscle_power);
  Take(p.has_upright_fraction(), p.upright_fraction(), &s.upright_fraction);
  absl::Status valid = sim::ValidateSettings(s);
  if (!valid.ok()) return valid;
  return s;
}

void SettingsToProto(const sim::Settings& s, v1::SimulationSettings* p) {
  p->set_duration_s(s.duration_s);
  p->set_frame_rate(s.frame_rate);
  p->set_steps_per_second(s.steps_per_second);
  p->set_gravity(s.gravity);
  p->set_restitution(s.restitution);
  p->set_restitution_threshold(s.restitution_threshold);
  p->set_friction(s.friction);
  p->set_linear_damping(s.linear_damping);
  p->set_angular_damping(s.angular_damping);
  p->set_impulse_iterations(s.impulse_iterations);
  p->set_muscle_strength(s.muscle_strength);
  p->set_physics_version(s.physics_version);
  p->set_muscle_power(s.muscle_power);
  p->set_upright_fraction(s.upright_fraction);
}

absl::StatusOr<evolution::BreedingSettings> BreedingFromProto(
    const v1::BreedingSettings& p, const evolution::BreedingSettings& base) {
  using evolution::CrossoverMode;
  using evolution::ReproductionMode;
  using evolution::SelectionMode;
  evolution::BreedingSettings b = base;
  Take(p.has_mutation_rate(), p.mutation_rate(), &b.mutation_rate);
  Take(p.has_mutation_sigma(), p.mutation_sigma(), &b.mutation_sigma);
  Take(p.has_tournament_size(), p.tournament_size(), &b.tournament_size);
  Take(p.has_elitism(), p.elitism(), &b.elitism);
  Take(p.has_vote_weight(), p.vote_weight(), &b.vote_weight);
  switch (p.crossover()) {
    case v1::CROSSOVER_MODE_UNSPECIFIED:
      break;
    case v1::UNIFORM:
      b.crossover = CrossoverMode::kUniform;
      break;
    case v1::ONE_POINT:
      b.crossover = CrossoverMode::kOnePoint;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "breeding.crossover ", p.crossover(), " is not a known mode"));
  }
  switch (p.reproduction()) {
    case v1::REPRODUCTION_MODE_UNSPECIFIED:
      break;
    case v1::SEXUAL:
      b.reproduction = ReproductionMode::kSexual;
      break;
    case v1::ASEXUAL:
      b.reproduction = ReproductionMode::kAsexual;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "breeding.reproduction ", p.reproduction(), " is not a known mode"));
  }
  switch (p.selection()) {
    case v1::SELECTION_MODE_UNSPECIFIED:
      break;
    case v1::TOURNAMENT:
      b.selection = SelectionMode::kTournament;
      break;
    case v1::FITNESS_PROPORTIONAL:
      b.selection = SelectionMode::kFitnessProportional;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "breeding.selection ", p.selection(), " is not a known mode"));
  }
  return b;
}

void BreedingToProto(const evolution::BreedingSettings& b,
                     v1::BreedingSettings* p) {
  using evolution::CrossoverMode;
  using evolution::ReproductionMode;
  using evolution::SelectionMode;
  p->set_mutation_rate(b.mutation_rate);
  p->set_mutation_sigma(b.mutation_sigma);
  p->set_crossover(b.crossover == CrossoverMode::kOnePoint ? v1::ONE_POINT
                                                           : v1::UNIFORM);
  p->set_reproduction(
      b.reproduction == ReproductionMode::kAsexual ? v1::ASEXUAL : v1::SEXUAL);
  p->set_selection(b.selection == SelectionMode::kFitnessProportional
                       ? v1::FITNESS_PROPORTIONAL
                       : v1::TOURNAMENT);
  p->set_tournament_size(b.tournament_size);
  p->set_elitism(b.elitism);
  p->set_vote_weight(b.vote_weight);
}

absl::StatusOr<storage::FitnessMetric> FitnessFromProto(
    v1::FitnessMetric metric) {
  switch (metric) {
    case v1::FITNESS_METRIC_UNSPECIFIED:
    case v1::DISPLACEMENT:
      return storage::FitnessMetric::kDisplacement;
    case v1::DISTANCE:
      return storage::FitnessMetric::kDistance;
    case v1::HEAD_HEIGHT:
      return storage::FitnessMetric::kHeadHeight;
    case v1::UPRIGHT_DISPLACEMENT:
      return storage::FitnessMetric::kUprightDisplacement;
    case v1::FOLLOW_PATH:
      return storage::FitnessMetric::kFollowPath;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "fitness ", static_cast<int>(metric), " is not a known metric"));
  }
}

v1::FitnessMetric FitnessToProto(storage::FitnessMetric metric) {
  switch (metric) {
    case storage::FitnessMetric::kDistance:
      return v1::DISTANCE;
    case storage::FitnessMetric::kHeadHeight:
      return v1::HEAD_HEIGHT;
    case storage::FitnessMetric::kUprightDisplacement:
      return v1::UPRIGHT_DISPLACEMENT;
    case storage::FitnessMetric::kFollowPath:
      return v1::FOLLOW_PATH;
    default:
      return v1::DISPLACEMENT;
  }
}

absl::StatusOr<storage::Visibility> VisibilityFromProto(
    v1::Visibility visibility) {
  switch (visibility) {
    case v1::VISIBILITY_UNSPECIFIED:
    case v1::PRIVATE:
      return storage::Visibility::kPrivate;
    case v1::PUBLIC:
      return storage::Visibility::kPublic;
    case v1::MEMBERS:
      return storage::Visibility::kMembers;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("visibility ", static_cast<int>(visibility),
                       " is not PRIVATE (1), PUBLIC (2) or MEMBERS (3)"));
  }
}

v1::Visibility VisibilityToProto(storage::Visibility visibility) {
  switch (visibility) {
    case storage::Visibility::kPublic:
      return v1::PUBLIC;
    case storage::Visibility::kMembers:
      return v1::MEMBERS;
    default:
      return v1::PRIVATE;
  }
}

v1::SessionRole RoleToProto(storage::SessionRole role) {
  return role == storage::SessionRole::kWatcher ? v1::WATCHER : v1::BREEDER;
}

void SessionEventToProto(const storage::SessionEvent& event,
                         v1::SessionEvent* proto) {
  static constexpr v1::SessionEventKind kKinds[] = {
      v1::SESSION_EVENT_KIND_UNSPECIFIED,
      v1::CREATED,
      v1::JOINED,
      v1::ROLE_CHANGED,
      v1::LEFT,
      v1::VOTE,
      v1::PICK,
      v1::ADVANCED};
  const int kind = static_cast<int>(event.kind);
  proto->set_id(event.id);
  proto->set_kind(kind >= 1 && kind <= 7 ? kKinds[kind]
                                         : v1::SESSION_EVENT_KIND_UNSPECIFIED);
  *proto->mutable_time() = TimestampFromMs(event.time_ms);
  proto->set_actor(event.actor);
  proto->set_subject(event.subject);
  if (event.role.has_value()) proto->set_role(RoleToProto(*event.role));
  if (event.genome_id != 0) proto->set_genome(GenomeName(event.genome_id));
  proto->set_value(event.value);
  proto->set_generation(event.generation);
}

v1::Origin OriginToProto(evolution::Origin origin) {
  switch (origin) {
    case evolution::Origin::kRandom:
      return v1::RANDOM;
    case evolution::Origin::kSubmitted:
      return v1::SUBMITTED;
    case evolution::Origin::kMutation:
      return v1::MUTATION;
    case evolution::Origin::kCrossover:
      return v1::CROSSOVER;
    case evolution::Origin::kElite:
      return v1::ELITE;
    case evolution::Origin::kUser:
      return v1::USER;
    case evolution::Origin::kTransplant:
      return v1::TRANSPLANT;
  }
  return v1::ORIGIN_UNSPECIFIED;
}

v1::EvaluationState StateToProto(storage::GenomeState state) {
  switch (state) {
    case storage::GenomeState::kPending:
      return v1::PENDING;
    case storage::GenomeState::kRunning:
      return v1::RUNNING;
    case storage::GenomeState::kDone:
      return v1::DONE;
    case storage::GenomeState::kFailed:
      return v1::FAILED;
  }
  return v1::EVALUATION_STATE_UNSPECIFIED;
}

absl::StatusOr<storage::GenomeState> StateFromProto(v1::EvaluationState state) {
  switch (state) {
    case v1::PENDING:
      return storage::GenomeState::kPending;
    case v1::RUNNING:
      return storage::GenomeState::kRunning;
    case v1::DONE:
      return storage::GenomeState::kDone;
    case v1::FAILED:
      return storage::GenomeState::kFailed;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "state ", static_cast<int>(state), " is not a known state"));
  }
}

void MetricsToProto(const sim::Evaluation& e, v1::Metrics* p) {
  p->set_displacement(e.displacement);
  p->set_distance(e.distance);
  p->set_head_height(e.head_height);
  p->set_trace_hash(e.trace_hash);
  p->set_steps(e.steps);
  p->set_upright_displacement(e.upright_displacement);
  p->set_motor_clock(e.motor_clock);
  p->set_path_error(e.path_error);
}

sim::Evaluation MetricsFromProto(const v1::Metrics& p) {
  sim::Evaluation e;
  e.displacement = p.displacement();
  e.distance = p.distance();
  e.head_height = p.head_height();
  e.trace_hash = p.trace_hash();
  e.steps = p.steps();
  e.upright_displacement = p.upright_displacement();
  e.motor_clock = p.motor_clock();
  e.path_error = p.path_error();
  return e;
}

sim::TargetPath PathFromProto(const v1::FitnessPath& proto) {
  sim::TargetPath path;
  path.points.assign(proto.points().begin(), proto.points().end());
  path.times.assign(proto.times().begin(), proto.times().end());
  return path;
}

void PathToProto(const sim::TargetPath& path, v1::FitnessPath* proto) {
  proto->mutable_points()->Add(path.points.begin(), path.points.end());
  proto->mutable_times()->Add(path.times.begin(), path.times.end());
}

absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> CompilePathFor(
    const sim::TargetPath& path, const std::string& species,
    absl::string_view field) {
  absl::StatusOr<const sim::Species*> found = sim::FindSpecies(species);
  if (!found.ok()) return found.status();
  absl::StatusOr<std::shared_ptr<const sim::CompiledPath>> compiled =
      sim::CompiledPath::Compile(path, (*found)->dims);
  if (!compiled.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".", compiled.status().message(), " (", species,
                     " is ", (*found)->dims, "D)"));
  }
  return compiled;
}

namespace {

// The default range of a measure over which a MAP-Elites grid spreads.
std::pair<double, double> DefaultRange(storage::GaitMeasure measure) {
  switch (measure) {
    case storage::GaitMeasure::kDistance:
      return {0.0, 15.0};
    case storage::GaitMeasure::kHeadHeight:
      return {0.0, 1.5};
    case storage::GaitMeasure::kMotorClock:
      return {0.0, 1.0};
    default:
      return {-5.0, 15.0};
  }
}

absl::StatusOr<storage::GaitAxisRecord> GridAxisFromProto(
    const v1::GaitMapAxis& p, v1::GaitMeasure otherwise,
    const std::string& field) {
  const v1::GaitMeasure measure =
      p.measure() == v1::GAIT_MEASURE_UNSPECIFIED ? otherwise : p.measure();
  if (!v1::GaitMeasure_IsValid(measure)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".measure ",
                                                   static_cast<int>(measure),
                                                   " is not a known measure"));
  }
  storage::GaitAxisRecord axis;
  axis.measure = static_cast<storage::GaitMeasure>(measure);
  const auto [lo, hi] = DefaultRange(axis.measure);
  axis.min = p.has_min() ? p.min() : lo;
  axis.max = p.has_max() ? p.max() : hi;
  axis.bins = p.bins() == 0 ? 10 : p.bins();
  if (axis.bins < 1 || axis.bins > 100) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".bins is ", p.bins(), "; it must be in [1, 100]"));
  }
  if (!std::isfinite(axis.min) || !std::isfinite(axis.max) ||
      !(axis.min < axis.max)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": min ", axis.min, " and max ", axis.max,
                     " must be finite, min below max"));
  }
  return axis;
}

void GridAxisToProto(const storage::GaitAxisRecord& axis, v1::GaitMapAxis* p) {
  p->set_measure(static_cast<v1::GaitMeasure>(axis.measure));
  p->set_min(axis.min);
  p->set_max(axis.max);
  p->set_bins(axis.bins);
}

}  // namespace

absl::StatusOr<storage::MapElitesGrid> MapElitesFromProto(
    const v1::MapElitesSettings& proto) {
  storage::MapElitesGrid grid;
  absl::StatusOr<storage::GaitAxisRecord> x =
      GridAxisFromProto(proto.x(), v1::MEASURE_DISPLACEMENT, "map_elites.x");
  if (!x.ok()) return x.status();
  absl::StatusOr<storage::GaitAxisRecord> y =
      GridAxisFromProto(proto.y(), v1::MEASURE_HEAD_HEIGHT, "map_elites.y");
  if (!y.ok()) return y.status();
  grid.x = *x;
  grid.y = *y;
  return grid;
}

void MapElitesToProto(const storage::MapElitesGrid& grid,
                      v1::MapElitesSettings* proto) {
  GridAxisToProto(grid.x, proto->mutable_x());
  GridAxisToProto(grid.y, proto->mutable_y());
}

void TraceToProto(const sim::MotionTrace& t, v1::MotionTrace* p) {
  p->set_dims(t.dims);
  p->set_node_count(t.node_count);
  for (const auto& [from, to] : t.limbs) {
    v1::Limb* limb = p->add_limbs();
    limb->set_from_node(from);
    limb->set_to_node(to);
  }
  p->set_frame_rate(t.frame_rate);
  p->mutable_times()->Add(t.times.begin(), t.times.end());
  p->mutable_positions()->Add(t.positions.begin(), t.positions.end());
}

std::vector<double> GenesFromProto(
    const google::protobuf::RepeatedField<double>& genes) {
  return std::vector<double>(genes.begin(), genes.end());
}

void SummaryToProto(const storage::GenerationSummary& s,
                    v1::GenerationStats* p) {
  p->set_generation(s.generation);
  p->set_members(s.members);
  p->set_evaluated(s.done + s.failed);
  p->set_failed(s.failed);
  p->set_best_fitness(s.best_fitness);
  p->set_mean_fitness(s.mean_fitness);
  if (s.best_genome_id > 0) p->set_best_genome(GenomeName(s.best_genome_id));
  p->set_worst_fitness(s.worst_fitness);
  p->set_q1_fitness(s.q1_fitness);
  p->set_median_fitness(s.median_fitness);
  p->set_q3_fitness(s.q3_fitness);
}

void PopulationToProto(const storage::PopulationRecord& r,
                       const storage::GenerationSummary& latest,
                       v1::EvolutionState state, v1::Population* p) {
  p->set_name(PopulationName(r.id));
  p->set_display_name(r.display_name);
  p->set_species(r.species);
  p->set_size(r.size);
  p->set_seed(r.seed);
  SettingsToProto(r.settings, p->mutable_settings());
  BreedingToProto(r.breeding, p->mutable_breeding());
  p->set_fitness(FitnessToProto(r.fitness));
  p->set_generation(r.generation);
  p->set_target_generation(r.target_generation);
  p->set_state(state);
  SummaryToProto(latest, p->mutable_latest());
  *p->mutable_create_time() = TimestampFromMs(r.create_time_ms);
  p->set_owner(r.owner);
  p->set_visibility(VisibilityToProto(r.visibility));
  if (!r.fitness_path.empty())
    PathToProto(r.fitness_path, p->mutable_fitness_path());
  if (r.map_elites.has_value()) {
    MapElitesToProto(*r.map_elites, p->mutable_map_elites());
  }
}

void GenomeToProto(const storage::GenomeRecord& g,
                   const storage::PopulationRecord& population, v1::Genome* p) {
  p->set_name(GenomeName(g.id));
  p->set_population(PopulationName(g.population_id));
  p->set_generation(g.generation);
  p->set_index(g.index);
  p->set_species(population.species);
  p->mutable_genes()->Add(g.genes.begin(), g.genes.end());
  p->set_origin(OriginToProto(g.origin));
  for (int64_t parent : g.parents) p->add_parents(GenomeName(parent));
  p->set_seed(g.seed);
  p->set_creator(g.creator);
  p->set_state(StateToProto(g.state));
  if (g.state == storage::GenomeState::kDone) {
    p->set_fitness(g.fitness);
    v1::Metrics* m = p->mutable_metrics();
    m->set_displacement(g.displacement);
    m->set_distance(g.distance);
    m->set_head_height(g.head_height);
    m->set_trace_hash(g.trace_hash);
    m->set_steps(population.settings.step_count());
    m->set_upright_displacement(g.upright_displacement);
    m->set_motor_clock(g.motor_clock);
    m->set_path_error(g.path_error);
  }
  if (g.state == storage::GenomeState::kFailed) p->set_error(g.error);
  *p->mutable_create_time() = TimestampFromMs(g.create_time_ms);
}

void GalleryEntryToProto(const storage::GalleryEntry& entry,
                         const storage::PopulationRecord& population,
                         v1::GalleryEntry* proto) {
  proto->set_name(GalleryName(entry.id));
  proto->set_title(entry.title);
  proto->set_publisher(entry.publisher);
  *proto->mutable_publish_time() = TimestampFromMs(entry.publish_time_ms);
  proto->set_species(entry.species);
  GenomeToProto(entry.genome, population, proto->mutable_genome());
}

}  // namespace evo::service

// EvoService's map of gaits (GetGaitMap): a thin handler over
// evolution::BuildGaitMap, reading the population's evaluated genomes page by
// page and keeping only their measures.
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/evolution/gait_map.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/engine.h"
#include "server/service/evo_service.h"
#include "server/service/names.h"

namespace evo::service {
namespace {

constexpr int64_t kMostMapped = 200000;
constexpr int kPage = 1000;

v1::GaitMeasure MeasureOr(v1::GaitMeasure measure, v1::GaitMeasure otherwise) {
  return measure == v1::GAIT_MEASURE_UNSPECIFIED ? otherwise : measure;
}

absl::Status CheckMeasure(v1::GaitMeasure measure, const char* field) {
  if (measure >= v1::MEASURE_DISPLACEMENT &&
      measure <= v1::MEASURE_MOTOR_CLOCK) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(absl::StrCat(field, ".measure ",
                                                 static_cast<int>(measure),
                                                 " is not a known measure"));
}

// Whether an axis asks for no more than a MAP-Elites grid's own axis: no
// bounds, no bins, and no measure or the grid's.
bool WantsGridAxis(const v1::GaitMapAxis& a, const storage::GaitAxisRecord& g) {
  return !a.has_min() && !a.has_max() && a.bins() == 0 &&
         (a.measure() == v1::GAIT_MEASURE_UNSPECIFIED ||
          a.measure() == static_cast<v1::GaitMeasure>(g.measure));
}

void AxisToProto(v1::GaitMeasure measure, const evolution::GaitAxis& axis,
                 v1::GaitMapAxis* proto) {
  proto->set_measure(measure);
  proto->set_min(axis.min);
  proto->set_max(axis.max);
  proto->set_bins(axis.bins);
}

}  // namespace

grpc::Status EvoService::GetGaitMap(grpc::ServerContext* context,
                                    const v1::GetGaitMapRequest* request,
                                    v1::GaitMap* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  if (request->has_through_generation() && request->through_generation() < 0) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("through_generation is ", request->through_generation(),
                     "; it must be >= 0")));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord population,
                            ReadablePopulation(store_, caller, id));
  const auto& grid = population.map_elites;
  const bool grid_x = grid.has_value() && WantsGridAxis(request->x(), grid->x);
  const bool grid_y = grid.has_value() && WantsGridAxis(request->y(), grid->y);
  const v1::GaitMeasure mx =
      grid_x ? static_cast<v1::GaitMeasure>(grid->x.measure)
             : MeasureOr(request->x().measure(), v1::MEASURE_DISPLACEMENT);
  const v1::GaitMeasure my =
      grid_y ? static_cast<v1::GaitMeasure>(grid->y.measure)
             : MeasureOr(request->y().measure(), v1::MEASURE_HEAD_HEIGHT);
  EVO_GRPC_RETURN_IF_ERROR(CheckMeasure(mx, "x"));
  EVO_GRPC_RETURN_IF_ERROR(CheckMeasure(my, "y"));
  // Every evaluated genome up to the generation, by id, as (id, fitness, x, y).
  std::vector<evolution::GaitSample> samples;
  std::vector<double> xs, ys;
  storage::GenomeQuery query;
  query.population_id = id;
  query.state = storage::GenomeState::kDone;
  query.limit = kPage;
  EVO_GRPC_ASSIGN_OR_RETURN(query.through_id, store_->NewestGenomeId());
  for (;;) {
    EVO_GRPC_ASSIGN_OR_RETURN(std::vector<storage::GenomeRecord> page,
                              store_->ListGenomes(query));
    for (const storage::GenomeRecord& g : page) {
      if (request->has_through_generation() &&
          g.generation > request->through_generation()) {
        continue;
      }
      const double x = MeasureOf(g, static_cast<storage::GaitMeasure>(mx));
      const double y = MeasureOf(g, static_cast<storage::GaitMeasure>(my));
      samples.push_back({g.id, g.fitness, x, y});
      xs.push_back(x);
      ys.push_back(y);
      if (static_cast<int64_t>(samples.size()) > kMostMapped) {
        return ToGrpc(absl::ResourceExhaustedError(absl::StrCat(
            "the map takes at most ", kMostMapped,
            " evaluated genomes; ask for fewer with through_generation")));
      }
    }
    if (static_cast<int>(page.size()) < kPage) break;
    query.after_id = page.back().id;
  }
  const auto& rx = request->x();
  const auto& ry = request->y();
  EVO_GRPC_ASSIGN_OR_RETURN(
      evolution::GaitAxis x,
      grid_x
          ? absl::StatusOr<evolution::GaitAxis>(GaitAxisOf(grid->x))
          : evolution::ResolveGaitAxis(
                xs,
                rx.has_min() ? std::optional<double>(rx.min()) : std::nullopt,
                rx.has_max() ? std::optional<double>(rx.max()) : std::nullopt,
                rx.bins(), "x"));
  EVO_GRPC_ASSIGN_OR_RETURN(
      evolution::GaitAxis y,
      grid_y
          ? absl::StatusOr<evolution::GaitAxis>(GaitAxisOf(grid->y))
          : evolution::ResolveGaitAxis(
                ys,
                ry.has_min() ? std::optional<double>(ry.min()) : std::nullopt,
                ry.has_max() ? std::optional<double>(ry.max()) : std::nullopt,
                ry.bins(), "y"));
  response->set_population(PopulationName(population.id));
  AxisToProto(mx, x, response->mutable_x());
  AxisToProto(my, y, response->mutable_y());
  response->set_genomes(static_cast<int64_t>(samples.size()));
  for (const evolution::GaitCell& c : evolution::BuildGaitMap(samples, x, y)) {
    v1::GaitMapCell* cell = response->add_cells();
    cell->set_x(c.x);
    cell->set_y(c.y);
    cell->set_count(c.count);
    cell->set_best_genome(GenomeName(c.best_id));
    cell->set_best_fitness(c.best_fitness);
    cell->set_best_x(c.best_x);
    cell->set_best_y(c.best_y);
  }
  return grpc::Status::OK;
}

}  // namespace evo::service

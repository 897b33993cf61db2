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

// One axis of a requested map: its measure, and the MAP-Elites grid's axis
// when the request asks for no more than that (no bounds, no bins, and no
// measure or the grid's own), else null.
struct AxisChoice {
  v1::GaitMeasure measure = v1::GAIT_MEASURE_UNSPECIFIED;
  const storage::GaitAxisRecord* grid = nullptr;
};

absl::StatusOr<AxisChoice> ChooseAxis(
    const v1::GaitMapAxis& a, const std::optional<storage::MapElitesGrid>& grid,
    const storage::GaitAxisRecord storage::MapElitesGrid::*member,
    v1::GaitMeasure otherwise, const char* field) {
  AxisChoice choice;
  const storage::GaitAxisRecord* own =
      grid.has_value() ? &((*grid).*member) : nullptr;
  if (own != nullptr && !a.has_min() && !a.has_max() && a.bins() == 0 &&
      (a.measure() == v1::GAIT_MEASURE_UNSPECIFIED ||
       a.measure() == static_cast<v1::GaitMeasure>(own->measure))) {
    choice.grid = own;
    choice.measure = static_cast<v1::GaitMeasure>(own->measure);
    return choice;
  }
  choice.measure =
      a.measure() == v1::GAIT_MEASURE_UNSPECIFIED ? otherwise : a.measure();
  if (choice.measure < v1::MEASURE_DISPLACEMENT ||
      choice.measure > v1::MEASURE_MOTOR_CLOCK) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".measure ", static_cast<int>(choice.measure),
                     " is not a known measure"));
  }
  return choice;
}

// The axis's bins and range: the grid's, or as asked over the values' range.
absl::StatusOr<evolution::GaitAxis> ResolveAxis(
    const AxisChoice& choice, const v1::GaitMapAxis& a,
    const std::vector<double>& values, const char* field) {
  if (choice.grid != nullptr) return GaitAxisOf(*choice.grid);
  return evolution::ResolveGaitAxis(
      values, a.has_min() ? std::optional<double>(a.min()) : std::nullopt,
      a.has_max() ? std::optional<double>(a.max()) : std::nullopt, a.bins(),
      field);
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
  EVO_GRPC_ASSIGN_OR_RETURN(
      const AxisChoice cx,
      ChooseAxis(request->x(), population.map_elites,
                 &storage::MapElitesGrid::x, v1::MEASURE_DISPLACEMENT, "x"));
  EVO_GRPC_ASSIGN_OR_RETURN(
      const AxisChoice cy,
      ChooseAxis(request->y(), population.map_elites,
                 &storage::MapElitesGrid::y, v1::MEASURE_HEAD_HEIGHT, "y"));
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
      const double x =
          MeasureOf(g, static_cast<storage::GaitMeasure>(cx.measure));
      const double y =
          MeasureOf(g, static_cast<storage::GaitMeasure>(cy.measure));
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
  EVO_GRPC_ASSIGN_OR_RETURN(const evolution::GaitAxis x,
                            ResolveAxis(cx, request->x(), xs, "x"));
  EVO_GRPC_ASSIGN_OR_RETURN(const evolution::GaitAxis y,
                            ResolveAxis(cy, request->y(), ys, "y"));
  response->set_population(PopulationName(population.id));
  AxisToProto(cx.measure, x, response->mutable_x());
  AxisToProto(cy.measure, y, response->mutable_y());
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

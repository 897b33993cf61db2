// EvoService: populations and server status. Direct evaluation is in
// evo_service_evaluate.cc, genomes in evo_service_genomes.cc, evolution
// streams in evo_service_evolution.cc.
#include "server/service/evo_service.h"

#include <algorithm>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/evaluator.h"
#include "server/service/names.h"
#include "server/service/offspring.h"
#include "server/service/page_token.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

// ListGenerationStats: the genomes (population size times generations) one
// page may summarise.
constexpr int64_t kMaxStatsGenomes = 200000;

}  // namespace

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      std::string(status.message()));
}

absl::StatusOr<std::vector<storage::GenomeRecord>> ListGeneration(
    storage::Store* store, int64_t population_id, int64_t generation) {
  std::vector<storage::GenomeRecord> all;
  storage::GenomeQuery query;
  query.population_id = population_id;
  query.generation = generation;
  query.limit = kMaxPageSize;
  for (;;) {
    absl::StatusOr<std::vector<storage::GenomeRecord>> page =
        store->ListGenomes(query);
    if (!page.ok()) return page.status();
    for (storage::GenomeRecord& g : *page) all.push_back(std::move(g));
    if (page->size() < static_cast<size_t>(kMaxPageSize)) return all;
    query.after_id = all.back().id;
  }
}

absl::StatusOr<int> PageSize(int requested, int default_size) {
  if (requested < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size is ", requested, "; it must be >= 0"));
  }
  if (requested == 0) return default_size;
  return std::min(requested, kMaxPageSize);
}

EvoService::EvoService(storage::Store* store, Engine* engine,
                       ServiceOptions options)
    : store_(store),
      engine_(engine),
      options_(options),
      gate_(options.evaluations),
      start_time_(absl::Now()) {}

storage::Quota EvoService::WriteQuota() const {
  return {.max_unfinished = options_.max_queued_per_user,
          .unfinished_setting = "evod --max-queued-per-user",
          .max_populations = options_.max_populations_per_user,
          .populations_setting = "evod --max-populations-per-user"};
}

absl::Status EvoService::CheckQueue(const std::string& owner, int64_t adding) {
  absl::StatusOr<int64_t> queued = store_->CountUnfinishedByOwner(owner);
  if (!queued.ok()) return queued.status();
  if (*queued + adding <= options_.max_queued_per_user) {
    return absl::OkStatus();
  }
  return absl::ResourceExhaustedError(absl::StrCat(
      "user ", owner.empty() ? "\"\" (no authentication)" : owner, " has ",
      *queued, " evaluations queued and this request adds ", adding,
      "; the limit is ", options_.max_queued_per_user,
      " (evod --max-queued-per-user)"));
}

absl::Status EvoService::FillPopulation(const storage::PopulationRecord& record,
                                        v1::Population* proto) {
  absl::StatusOr<storage::GenerationSummary> latest =
      store_->SummarizeGeneration(record.id, record.generation);
  if (!latest.ok()) return latest.status();
  v1::EvolutionState state = v1::IDLE;
  if (record.target_generation > record.generation) {
    state = v1::EVOLVING;
  } else if (latest->unfinished > 0) {
    state = v1::FINISHING;
  }
  PopulationToProto(record, *latest, state, proto);
  return absl::OkStatus();
}

// INVALID_ARGUMENT below 2, RESOURCE_EXHAUSTED above the quota.
absl::Status CheckSize(int size, int max_size) {
  if (size < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("size is ", size, "; it must be at least 2"));
  }
  if (size > max_size) {
    return absl::ResourceExhaustedError(
        absl::StrCat("size is ", size, "; the limit is ", max_size,
                     " (evod --max-population-size)"));
  }
  return absl::OkStatus();
}

grpc::Status EvoService::CreatePopulation(
    grpc::ServerContext* context, const v1::CreatePopulationRequest* request,
    v1::Population* response) {
  EVO_AUTHENTICATE(caller, context);
  absl::StatusOr<const sim::Species*> species =
      sim::FindSpecies(request->species());
  if (!species.ok()) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("species: ", species.status().message())));
  }
  absl::Status size = CheckSize(request->size(), options_.max_population_size);
  if (!size.ok()) return ToGrpc(size);
  if (request->display_name().size() > kMaxDisplayName) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("display_name is ", request->display_name().size(),
                     " bytes; at most ", kMaxDisplayName, " are allowed")));
  }
  storage::PopulationRecord record;
  record.display_name = request->display_name();
  record.species = request->species();
  record.size = request->size();
  record.seed = request->seed();
  EVO_GRPC_ASSIGN_OR_RETURN(record.settings,
                            SettingsFromProto(request->settings()));
  EVO_GRPC_ASSIGN_OR_RETURN(
      record.breeding,
      BreedingFromProto(request->breeding(), evolution::BreedingSettings{}));
  EVO_GRPC_RETURN_IF_ERROR(
      evolution::ValidateBreedingSettings(record.breeding, record.size));
  EVO_GRPC_ASSIGN_OR_RETURN(record.fitness,
                            FitnessFromProto(request->fitness()));
  const bool follows = record.fitness == storage::FitnessMetric::kFollowPath;
  if (follows != request->has_fitness_path()) {
    return ToGrpc(absl::InvalidArgumentError(
        follows ? "fitness_path: FOLLOW_PATH needs the path to follow"
                : "fitness_path: only a FOLLOW_PATH population follows a "
                  "path (set fitness to FOLLOW_PATH, or leave the path out)"));
  }
  if (follows) {
    record.fitness_path = PathFromProto(request->fitness_path());
    EVO_GRPC_RETURN_IF_ERROR(
        CompilePathFor(record.fitness_path, record.species, "fitness_path")
            .status());
  }
  if (request->has_map_elites()) {
    EVO_GRPC_ASSIGN_OR_RETURN(record.map_elites,
                              MapElitesFromProto(request->map_elites()));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(record.visibility,
                            VisibilityFromProto(request->visibility()));
  record.owner = caller.user;
  const std::vector<storage::NewGenome> generation0 =
      RandomMembers((*species)->gene_count, record.size, record.seed);
  return ToGrpc(StartPopulation(record, generation0, response));
}

absl::Status EvoService::StartPopulation(
    const storage::PopulationRecord& record,
    const std::vector<storage::NewGenome>& generation0,
    v1::Population* response) {
  absl::StatusOr<storage::PopulationRecord> created =
      store_->CreatePopulation(record, generation0, WriteQuota());
  if (!created.ok()) return created.status();
  absl::StatusOr<std::vector<storage::GenomeRecord>> members =
      ListGeneration(store_, created->id, 0);
  if (!members.ok()) return members.status();
  engine_->Enqueue(*created, *members);
  return FillPopulation(*created, response);
}

grpc::Status EvoService::GetPopulation(grpc::ServerContext* context,
                                       const v1::GetPopulationRequest* request,
                                       v1::Population* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParsePopulationName(request->name(), "name"));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord record,
                            ReadablePopulation(store_, caller, id));
  return ToGrpc(FillPopulation(record, response));
}

grpc::Status EvoService::ListPopulations(
    grpc::ServerContext* context, const v1::ListPopulationsRequest* request,
    v1::ListPopulationsResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int page_size, PageSize(request->page_size()));
  constexpr absl::string_view kQuery = "populations";
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t after,
                            PageStartId(request->page_token(), kQuery));
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::PopulationRecord> page,
      store_->ListPopulations(after, page_size + 1, caller.user));
  const bool more = page.size() > static_cast<size_t>(page_size);
  if (more) page.pop_back();
  for (const storage::PopulationRecord& record : page) {
    EVO_GRPC_RETURN_IF_ERROR(
        FillPopulation(record, response->add_populations()));
  }
  if (more) {
    response->set_next_page_token(EncodePageToken(kQuery, {page.back().id, 0}));
  }
  return grpc::Status::OK;
}

grpc::Status EvoService::ListGenerationStats(
    grpc::ServerContext* context, const v1::ListGenerationStatsRequest* request,
    v1::ListGenerationStatsResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  const int64_t start = request->start_generation();
  if (start < 0) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("start_generation is ", start, "; it must be >= 0")));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(int page_size,
                            PageSize(request->page_size(), kMaxPageSize));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord record,
                            ReadablePopulation(store_, caller, id));
  // A page reads every genome of its generations: at most about
  // kMaxStatsGenomes of them (a few tenths of a second), so large
  // populations get fewer generations.
  const int64_t per_page = kMaxStatsGenomes / std::max(1, record.size);
  const int generations =
      static_cast<int>(std::clamp<int64_t>(per_page, 1, page_size));
  // One more than the page, to see whether another page follows.
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::GenerationSummary> page,
      store_->SummarizeGenerations(id, start, generations + 1));
  if (page.size() > static_cast<size_t>(generations)) {
    page.pop_back();
    response->set_next_start_generation(page.back().generation + 1);
  }
  for (const storage::GenerationSummary& summary : page) {
    SummaryToProto(summary, response->add_generations());
  }
  return grpc::Status::OK;
}

grpc::Status EvoService::DeletePopulation(
    grpc::ServerContext* context, const v1::DeletePopulationRequest* request,
    v1::DeletePopulationResponse*) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParsePopulationName(request->name(), "name"));
  EVO_GRPC_RETURN_IF_ERROR(
      WritablePopulation(store_, caller, id, "delete").status());
  EVO_GRPC_RETURN_IF_ERROR(store_->DeletePopulation(id));
  engine_->Forget(id);
  return grpc::Status::OK;
}

grpc::Status EvoService::GetServerStatus(grpc::ServerContext* context,
                                         const v1::GetServerStatusRequest*,
                                         v1::ServerStatus* response) {
  EVO_REQUIRE_AUTH(context);
  const EngineStats stats = engine_->Stats();
  response->set_workers(stats.workers);
  response->set_busy_workers(stats.busy_workers);
  response->set_queue_depth(stats.queued);
  response->set_evaluations_per_second(stats.evaluations_per_second);
  response->set_evaluations_total(stats.evaluations_total);
  if (stats.fleet.has_value()) {
    v1::EvaluatorFleet* fleet = response->mutable_fleet();
    fleet->set_ready(stats.fleet->ready);
    fleet->set_batches_total(stats.fleet->batches);
    fleet->set_retries_total(stats.fleet->retries);
    fleet->set_failed_attempts_total(stats.fleet->failed_attempts);
  }
  if (stats.shared.has_value()) {
    response->mutable_shared()->set_coordinator(stats.shared->first);
    response->mutable_shared()->set_leases_held(
        static_cast<int32_t>(stats.shared->second));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t bytes, store_->DatabaseSizeBytes());
  response->set_database_bytes(bytes);
  int evolving = 0;
  for (int64_t after = 0;;) {
    EVO_GRPC_ASSIGN_OR_RETURN(std::vector<storage::PopulationRecord> page,
                              store_->ListPopulations(after, kMaxPageSize));
    for (const storage::PopulationRecord& p : page) {
      if (p.target_generation > p.generation) ++evolving;
    }
    if (page.size() < static_cast<size_t>(kMaxPageSize)) break;
    after = page.back().id;
  }
  response->set_evolving_populations(evolving);
  response->set_uptime_s(absl::ToDoubleSeconds(absl::Now() - start_time_));
  response->set_version(options_.version);
  return grpc::Status::OK;
}

grpc::Status EvoService::ListSpecies(grpc::ServerContext* context,
                                     const v1::ListSpeciesRequest*,
                                     v1::ListSpeciesResponse* response) {
  EVO_REQUIRE_AUTH(context);
  for (const sim::Species* species : sim::AllSpecies()) {
    v1::SpeciesInfo* info = response->add_species();
    info->set_name(std::string(species->name));
    info->set_gene_count(species->gene_count);
    info->set_dims(species->dims);
    info->set_description(std::string(species->description));
  }
  return grpc::Status::OK;
}

}  // namespace evo::service

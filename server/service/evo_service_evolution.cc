// EvoService: Evolve, WatchEvolution and CancelEvolution.
//
// A run is state in the store (the population's target generation), not a
// stream: the engine advances every population whose target lies ahead, whoever
// is watching. Streams only report. Each wakes when the engine bumps the
// population's version (or once a second) and sends the latest state, so a slow
// client skips states rather than slowing anyone down.
#include <algorithm>

#include "absl/strings/str_cat.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/evo_service.h"
#include "server/service/names.h"

namespace evo::service {
namespace {

constexpr int kMaxGenerations = 10000;
constexpr absl::Duration kProgressPoll = absl::Seconds(1);
// At most ten progress messages a second per stream: each costs two store
// reads, and a client cannot watch faster anyway.
constexpr absl::Duration kMinProgressInterval = absl::Milliseconds(100);
// A progress read summarises the whole newest generation, O(members): about
// 100 ms for 100,000 genomes, which at ten a second took a third of evod's CPU
// from the evaluations (scale_bench). So a stream also waits this many times
// as long as its last read took, which keeps its reads under a tenth of one
// thread whatever the population size.
constexpr int kProgressCostFactor = 10;

bool Finished(const v1::EvolutionProgress& p) {
  return p.generation() >= p.target_generation() &&
         p.evaluated() >= p.members();
}

}  // namespace

absl::StatusOr<v1::EvolutionProgress> EvoService::Progress(
    int64_t population_id) {
  absl::StatusOr<storage::PopulationRecord> record =
      store_->GetPopulation(population_id);
  if (!record.ok()) return record.status();
  v1::Population population;
  absl::Status filled = FillPopulation(*record, &population);
  if (!filled.ok()) return filled;
  v1::EvolutionProgress p;
  p.set_population(population.name());
  p.set_generation(population.generation());
  p.set_target_generation(population.target_generation());
  p.set_state(population.state());
  p.set_evaluated(population.latest().evaluated());
  p.set_members(population.latest().members());
  p.set_best_fitness(population.latest().best_fitness());
  p.set_mean_fitness(population.latest().mean_fitness());
  p.set_best_genome(population.latest().best_genome());
  return p;
}

// Sends progress whenever it changes, until the population is idle at its
// target, the client goes away, the population is deleted, the caller loses
// access (`recheck`) or the server stops.
grpc::Status EvoService::StreamProgress(
    grpc::ServerContext* context, int64_t population_id, StreamRecheck* recheck,
    grpc::ServerWriter<v1::EvolutionProgress>* writer) {
  std::string last_sent;
  absl::Time last_time = absl::InfinitePast();
  absl::Duration interval = kMinProgressInterval;
  for (;;) {
    // Intermediate states at most once an interval; but once nothing of the
    // population is left to evaluate, the state is read at once, so that the
    // last one (the run's end) is not held back by the rate limit.
    const absl::Duration since = absl::Now() - last_time;
    if (since < interval) engine_->WaitForIdle(population_id, interval - since);
    const uint64_t version = engine_->Version(population_id);
    // Checked before the read, so that a deletion is reported as such below.
    const absl::Status allowed = recheck->Due();
    const absl::Time read_start = absl::Now();
    absl::StatusOr<v1::EvolutionProgress> progress = Progress(population_id);
    interval = std::max(kMinProgressInterval,
                        kProgressCostFactor * (absl::Now() - read_start));
    if (absl::IsNotFound(progress.status())) {
      return grpc::Status(grpc::StatusCode::ABORTED,
                          absl::StrCat(PopulationName(population_id),
                                       " was deleted while evolving"));
    }
    if (!progress.ok()) return ToGrpc(progress.status());
    if (!allowed.ok()) return ToGrpc(allowed);
    const std::string serialized = progress->SerializeAsString();
    if (serialized != last_sent) {
      if (!recheck->Write(writer, *progress)) return grpc::Status::CANCELLED;
      last_sent = serialized;
      last_time = absl::Now();
    }
    if (Finished(*progress)) return grpc::Status::OK;
    while (!engine_->WaitForChange(
        population_id, version, std::min(kProgressPoll, recheck->UntilDue()))) {
      if (context->IsCancelled()) return grpc::Status::CANCELLED;
      if (engine_->stopping()) {
        return grpc::Status(
            grpc::StatusCode::UNAVAILABLE,
            "the server is shutting down; the run resumes when it "
            "restarts");
      }
      // A lost access is returned by the read above (it stays lost).
      if (!recheck->Due().ok()) break;
    }
  }
}

grpc::Status EvoService::Evolve(
    grpc::ServerContext* context, const v1::EvolveRequest* request,
    grpc::ServerWriter<v1::EvolutionProgress>* writer) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  if (request->generations() < 1 || request->generations() > kMaxGenerations) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("generations is ", request->generations(),
                     "; it must be in [1, ", kMaxGenerations, "]")));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord population,
                            WritablePopulation(store_, caller, id, "evolve"));
  // The next generation's members join the owner's queue.
  EVO_GRPC_RETURN_IF_ERROR(CheckQueue(population.owner, population.size));
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::PopulationRecord record,
      store_->AddTargetGenerations(id, request->generations()));
  EVO_GRPC_RETURN_IF_ERROR(engine_->Kick(id));
  if (request->detach()) {
    EVO_GRPC_ASSIGN_OR_RETURN(v1::EvolutionProgress progress, Progress(id));
    writer->Write(progress);
    return grpc::Status::OK;
  }
  StreamRecheck recheck =
      Recheck(context, [this, id = id](const Caller& again) {
        return WritablePopulation(store_, again, id, "evolve").status();
      });
  return StreamProgress(context, id, &recheck, writer);
}

grpc::Status EvoService::WatchEvolution(
    grpc::ServerContext* context, const v1::WatchEvolutionRequest* request,
    grpc::ServerWriter<v1::EvolutionProgress>* writer) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord record,
                            ReadablePopulation(store_, caller, id));
  StreamRecheck recheck =
      Recheck(context, [this, id = id](const Caller& again) {
        return ReadablePopulation(store_, again, id).status();
      });
  return StreamProgress(context, id, &recheck, writer);
}

grpc::Status EvoService::CancelEvolution(
    grpc::ServerContext* context, const v1::CancelEvolutionRequest* request,
    v1::Population* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  EVO_GRPC_RETURN_IF_ERROR(
      WritablePopulation(store_, caller, id, "cancel the evolution of")
          .status());
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord record,
                            store_->CancelEvolution(id));
  engine_->Kick(id).IgnoreError();
  return ToGrpc(FillPopulation(record, response));
}

}  // namespace evo::service

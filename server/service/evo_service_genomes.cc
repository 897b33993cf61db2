// EvoService: genomes, their children and their traces.
#include <algorithm>
#include <map>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/evolution/transplant.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/evaluator.h"
#include "server/service/evo_service.h"
#include "server/service/names.h"
#include "server/service/offspring.h"
#include "server/service/page_token.h"
#include "server/service/rounding.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

constexpr int kMaxSubmitted = 1000;
constexpr int kMaxChildren = 100;
constexpr int kDefaultLineageDepth = 3;
constexpr int kMaxLineageDepth = 100;
constexpr int kDefaultFramesPerChunk = 60;
constexpr int kMaxFramesPerChunk = 1000;

absl::Status Prefixed(absl::string_view prefix, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat(prefix, status.message()));
}

absl::StatusOr<int> ChildCount(int requested) {
  if (requested == 0) return 1;
  if (requested < 0 || requested > kMaxChildren) {
    return absl::InvalidArgumentError(absl::StrCat(
        "count is ", requested, "; it must be in [1, ", kMaxChildren, "]"));
  }
  return requested;
}

// The breeding settings of a Mutate or Crossover call: the request's over the
// population's, validated.
absl::StatusOr<evolution::BreedingSettings> ChildBreeding(
    const v1::BreedingSettings& requested,
    const storage::PopulationRecord& population) {
  absl::StatusOr<evolution::BreedingSettings> breeding =
      BreedingFromProto(requested, population.breeding);
  if (!breeding.ok()) return breeding.status();
  absl::Status valid =
      evolution::ValidateBreedingSettings(*breeding, population.size);
  if (!valid.ok()) return valid;
  return breeding;
}

// The canonical query a ListGenomes page token is bound to.
std::string GenomeQueryKey(const v1::ListGenomesRequest& r) {
  return absl::StrCat("genomes|", r.population(), "|",
                      r.has_generation() ? absl::StrCat(r.generation()) : "*",
                      "|", static_cast<int>(r.order()), "|", r.after(), "|",
                      static_cast<int>(r.state()));
}

}  // namespace

// A server-chosen seed for Mutate/Crossover without one: unpredictable but
// recorded.
uint64_t FreshSeed(std::atomic<uint64_t>* counter) {
  return evolution::Mix64(
      static_cast<uint64_t>(absl::ToUnixNanos(absl::Now())) ^
      evolution::Mix64(counter->fetch_add(1)));
}

grpc::Status EvoService::SubmitGenomes(grpc::ServerContext* context,
                                       const v1::SubmitGenomesRequest* request,
                                       v1::SubmitGenomesResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  if (request->genomes_size() < 1 || request->genomes_size() > kMaxSubmitted) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("genomes has ", request->genomes_size(),
                     " entries; send 1 to ", kMaxSubmitted)));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(
      storage::PopulationRecord population,
      WritablePopulation(store_, caller, id, "submit genomes to"));
  const sim::Species& species = **sim::FindSpecies(population.species);
  std::vector<storage::NewGenome> genomes;
  for (int i = 0; i < request->genomes_size(); ++i) {
    std::vector<double> genes = GenesFromProto(request->genomes(i).genes());
    absl::Status valid = sim::ValidateGenes(species, genes);
    if (!valid.ok())
      return ToGrpc(Prefixed(absl::StrCat("genomes[", i, "]."), valid));
    genomes.push_back({0,
                       0,
                       std::move(genes),
                       evolution::Origin::kSubmitted,
                       {},
                       0,
                       caller.user});
  }
  EVO_GRPC_ASSIGN_OR_RETURN(std::vector<storage::GenomeRecord> stored,
                            store_->AddGenomes(id, genomes, WriteQuota()));
  engine_->Enqueue(population, stored);
  for (const storage::GenomeRecord& g : stored) {
    GenomeToProto(g, population, response->add_genomes());
  }
  return grpc::Status::OK;
}

grpc::Status EvoService::GetGenome(grpc::ServerContext* context,
                                   const v1::GetGenomeRequest* request,
                                   v1::Genome* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParseGenomeName(request->name(), "name"));
  EVO_GRPC_ASSIGN_OR_RETURN(auto genome, ReadableGenome(store_, caller, id));
  GenomeToProto(genome.first, genome.second, response);
  return grpc::Status::OK;
}

namespace {

// The store query of a ListGenomes request (page size and token excluded).
absl::StatusOr<storage::GenomeQuery> GenomeQueryFrom(
    const v1::ListGenomesRequest& request, int64_t population_id) {
  storage::GenomeQuery query;
  query.population_id = population_id;
  if (request.has_generation()) query.generation = request.generation();
  if (request.state() != v1::EVALUATION_STATE_UNSPECIFIED) {
    absl::StatusOr<storage::GenomeState> state =
        StateFromProto(request.state());
    if (!state.ok()) return state.status();
    query.state = *state;
  }
  switch (request.order()) {
    case v1::GENOME_ORDER_UNSPECIFIED:
    case v1::BY_ID:
      query.order = storage::GenomeOrder::kById;
      break;
    case v1::BY_FITNESS:
      query.order = storage::GenomeOrder::kByFitnessDesc;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "order ", static_cast<int>(request.order()), " is not known"));
  }
  if (!request.after().empty()) {
    if (query.order != storage::GenomeOrder::kById) {
      return absl::InvalidArgumentError("after needs order BY_ID");
    }
    absl::StatusOr<int64_t> after = ParseGenomeName(request.after(), "after");
    if (!after.ok()) return after.status();
    query.after_id = *after;
  }
  return query;
}

}  // namespace

namespace {

// A ListGenomes or StreamGenomes request, checked: the store query of its
// first page (the token's position applied) and what its pages need.
struct GenomeListing {
  int64_t population_id = 0;
  storage::GenomeQuery query;  // limit = page_size + 1, to see if there is more
  int page_size = 0;
  std::string key;  // what its page tokens are bound to (GenomeQueryKey)
};

// Moves `query` past a page's last genome (the position of its token).
void StartAfter(const PagePosition& position, storage::GenomeQuery* query) {
  query->after_id = position.last_id;
  if (query->order == storage::GenomeOrder::kByFitnessDesc) {
    query->after_fitness = position.last_fitness;
  }
}

absl::StatusOr<GenomeListing> ListingOf(const v1::ListGenomesRequest& request,
                                        int default_page_size) {
  GenomeListing listing;
  EVO_ASSIGN_OR_RETURN(listing.population_id,
                       ParsePopulationName(request.population(), "population"));
  EVO_ASSIGN_OR_RETURN(listing.page_size,
                       PageSize(request.page_size(), default_page_size));
  EVO_ASSIGN_OR_RETURN(listing.query,
                       GenomeQueryFrom(request, listing.population_id));
  listing.key = GenomeQueryKey(request);
  if (!request.page_token().empty()) {
    EVO_ASSIGN_OR_RETURN(PagePosition position,
                         DecodePageToken(request.page_token(), listing.key));
    StartAfter(position, &listing.query);
  }
  listing.query.limit = listing.page_size + 1;
  return listing;
}

// Reads the listing's next page into `response` (with a next_page_token when
// more follow) and moves the listing's query past it. True when more follow.
absl::StatusOr<bool> ReadGenomePage(storage::Store* store,
                                    const storage::PopulationRecord& population,
                                    GenomeListing* listing,
                                    v1::ListGenomesResponse* response) {
  EVO_ASSIGN_OR_RETURN(std::vector<storage::GenomeRecord> page,
                       store->ListGenomes(listing->query));
  const bool more = page.size() > static_cast<size_t>(listing->page_size);
  if (more) page.pop_back();
  response->mutable_genomes()->Reserve(static_cast<int>(page.size()));
  for (const storage::GenomeRecord& g : page) {
    GenomeToProto(g, population, response->add_genomes());
  }
  if (more) {
    const PagePosition last{page.back().id, page.back().fitness};
    response->set_next_page_token(EncodePageToken(listing->key, last));
    StartAfter(last, &listing->query);
  }
  return more;
}

// A listing the caller may read: its query, and the population it lists.
struct ReadableListing {
  GenomeListing listing;
  storage::PopulationRecord population;
};

absl::StatusOr<ReadableListing> OpenListing(
    storage::Store* store, const Caller& caller,
    const v1::ListGenomesRequest& request, int default_page_size) {
  ReadableListing open;
  EVO_ASSIGN_OR_RETURN(open.listing, ListingOf(request, default_page_size));
  EVO_ASSIGN_OR_RETURN(
      open.population,
      ReadablePopulation(store, caller, open.listing.population_id));
  return open;
}

}  // namespace

grpc::Status EvoService::ListGenomes(grpc::ServerContext* context,
                                     const v1::ListGenomesRequest* request,
                                     v1::ListGenomesResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      ReadableListing open,
      OpenListing(store_, caller, *request, kDefaultPageSize));
  EVO_GRPC_RETURN_IF_ERROR(
      ReadGenomePage(store_, open.population, &open.listing, response)
          .status());
  return grpc::Status::OK;
}

// The pages of one listing, read and written in turn: a page is read while
// the one before is on its way to the client and being parsed there. Bounded
// to the genomes that exist at the start, so that it ends even while an
// evolution adds genomes faster than the client reads.
grpc::Status EvoService::StreamGenomes(
    grpc::ServerContext* context, const v1::ListGenomesRequest* request,
    grpc::ServerWriter<v1::ListGenomesResponse>* writer) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(ReadableListing open,
                            OpenListing(store_, caller, *request, kMaxPageSize));
  GenomeListing& listing = open.listing;
  EVO_GRPC_ASSIGN_OR_RETURN(listing.query.through_id, store_->NewestGenomeId());
  EVO_GRPC_ASSIGN_OR_RETURN(const int64_t total,
                            store_->CountGenomes(listing.query));
  StreamRecheck recheck =
      Recheck(context, [this, id = listing.population_id](const Caller& again) {
        return ReadablePopulation(store_, again, id).status();
      });
  bool first = true;
  while (true) {
    if (context->IsCancelled()) return grpc::Status::CANCELLED;
    // A clock read per page; the store only about once a second.
    EVO_GRPC_RETURN_IF_ERROR(recheck.Due());
    v1::ListGenomesResponse page;
    if (first) page.set_total_size(total);
    first = false;
    EVO_GRPC_ASSIGN_OR_RETURN(
        const bool more,
        ReadGenomePage(store_, open.population, &listing, &page));
    if (!recheck.Write(writer, page)) return grpc::Status::CANCELLED;
    if (!more) return grpc::Status::OK;
  }
}

grpc::Status EvoService::GetLineage(grpc::ServerContext* context,
                                    const v1::GetLineageRequest* request,
                                    v1::GetLineageResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParseGenomeName(request->genome(), "genome"));
  const int depth =
      request->depth() == 0 ? kDefaultLineageDepth : request->depth();
  if (depth < 1 || depth > kMaxLineageDepth) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("depth is ", request->depth(), "; it must be in [1, ",
                     kMaxLineageDepth, "]")));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(auto genome, ReadableGenome(store_, caller, id));
  EVO_GRPC_ASSIGN_OR_RETURN(std::vector<storage::GenomeRecord> ancestors,
                            store_->ListAncestors(id, depth));
  // Ancestors may belong to other populations (and users: Branch); a deleted
  // one leaves its genomes' population fields empty. Those the caller cannot
  // read (neither their population nor the genome itself, if published) are
  // left out.
  std::map<int64_t, std::pair<storage::PopulationRecord, bool>> populations;
  auto population_of = [&](int64_t population_id)
      -> const std::pair<storage::PopulationRecord, bool>& {
    auto it = populations.find(population_id);
    if (it != populations.end()) return it->second;
    absl::StatusOr<storage::PopulationRecord> p =
        store_->GetPopulation(population_id);
    if (!p.ok()) return populations[population_id] = {{}, true};
    absl::StatusOr<bool> readable = ReadableBy(store_, caller, *p);
    return populations[population_id] = {*p, readable.ok() && *readable};
  };
  GenomeToProto(genome.first, genome.second, response->mutable_genome());
  for (const storage::GenomeRecord& a : ancestors) {
    const auto& [p, readable] = population_of(a.population_id);
    if (!readable) {
      absl::StatusOr<std::optional<int64_t>> entry =
          store_->FindGalleryEntry(a.id);
      if (!entry.ok() || !entry->has_value()) continue;
    }
    GenomeToProto(a, p, response->add_ancestors());
  }
  return grpc::Status::OK;
}

absl::Status EvoService::StoreChildren(
    const storage::GenomeRecord& first_parent,
    std::vector<storage::NewGenome> children,
    google::protobuf::RepeatedPtrField<v1::Genome>* out) {
  absl::StatusOr<storage::PopulationRecord> population =
      store_->GetPopulation(first_parent.population_id);
  if (!population.ok()) return population.status();
  absl::StatusOr<std::vector<storage::GenomeRecord>> stored =
      store_->AddGenomes(population->id, children, WriteQuota());
  if (!stored.ok()) return stored.status();
  engine_->Enqueue(*population, *stored);
  for (const storage::GenomeRecord& g : *stored) {
    GenomeToProto(g, *population, out->Add());
  }
  return absl::OkStatus();
}

// Child i: stream seeded seed + i; genes = parent's, mutated.
grpc::Status EvoService::Mutate(grpc::ServerContext* context,
                                const v1::MutateRequest* request,
                                v1::MutateResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParseGenomeName(request->parent(), "parent"));
  EVO_GRPC_ASSIGN_OR_RETURN(int count, ChildCount(request->count()));
  EVO_GRPC_ASSIGN_OR_RETURN(auto found, ReadableGenome(store_, caller, id));
  const auto& [parent, population] = found;
  EVO_GRPC_RETURN_IF_ERROR(
      CanWrite(caller, population, "add children to", true));
  EVO_GRPC_ASSIGN_OR_RETURN(evolution::BreedingSettings breeding,
                            ChildBreeding(request->breeding(), population));
  const uint64_t seed =
      request->has_seed() ? request->seed() : FreshSeed(&seed_counter_);
  std::vector<storage::NewGenome> children =
      MutantChildren(parent, breeding, count, seed, caller.user);
  return ToGrpc(
      StoreChildren(parent, std::move(children), response->mutable_children()));
}

// Child i: stream seeded seed + i; genes = crossover of the parents, then
// mutated.
grpc::Status EvoService::Crossover(grpc::ServerContext* context,
                                   const v1::CrossoverRequest* request,
                                   v1::CrossoverResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  if (request->parents_size() != 2) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("parents has ", request->parents_size(),
                     " entries; it needs exactly 2")));
  }
  EVO_GRPC_ASSIGN_OR_RETURN(int count, ChildCount(request->count()));
  std::vector<storage::GenomeRecord> parents;
  std::vector<storage::PopulationRecord> populations;
  for (int p = 0; p < 2; ++p) {
    const std::string field = absl::StrCat("parents[", p, "]");
    EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                              ParseGenomeName(request->parents(p), field));
    EVO_GRPC_ASSIGN_OR_RETURN(auto found, ReadableGenome(store_, caller, id));
    parents.push_back(std::move(found.first));
    populations.push_back(std::move(found.second));
  }
  if (populations[0].species != populations[1].species) {
    return ToGrpc(absl::InvalidArgumentError(absl::StrCat(
        "parents are of different species (", populations[0].species, ", ",
        populations[1].species, ")")));
  }
  EVO_GRPC_RETURN_IF_ERROR(
      CanWrite(caller, populations[0], "add children to", true));
  EVO_GRPC_ASSIGN_OR_RETURN(evolution::BreedingSettings breeding,
                            ChildBreeding(request->breeding(), populations[0]));
  const uint64_t seed =
      request->has_seed() ? request->seed() : FreshSeed(&seed_counter_);
  std::vector<storage::NewGenome> children = CrossoverChildren(
      parents[0], parents[1], breeding, count, seed, caller.user);
  return ToGrpc(StoreChildren(parents[0], std::move(children),
                              response->mutable_children()));
}

// The child's genes from the two species' motor layouts
// (evolution/transplant.h); no randomness, so its seed is 0.
grpc::Status EvoService::Transplant(grpc::ServerContext* context,
                                    const v1::TransplantRequest* request,
                                    v1::TransplantResponse* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t body_id,
                            ParseGenomeName(request->body(), "body"));
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t motor_id,
                            ParseGenomeName(request->motor(), "motor"));
  EVO_GRPC_ASSIGN_OR_RETURN(auto body, ReadableGenome(store_, caller, body_id));
  EVO_GRPC_ASSIGN_OR_RETURN(auto motor,
                            ReadableGenome(store_, caller, motor_id));
  EVO_GRPC_RETURN_IF_ERROR(
      CanWrite(caller, body.second, "add children to", true));
  EVO_GRPC_ASSIGN_OR_RETURN(const sim::Species* body_species,
                            sim::FindSpecies(body.second.species));
  EVO_GRPC_ASSIGN_OR_RETURN(const sim::Species* motor_species,
                            sim::FindSpecies(motor.second.species));
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<double> genes,
      evolution::TransplantMotor(*body_species, body.first.genes,
                                 *motor_species, motor.first.genes));
  std::vector<storage::NewGenome> child = {{0,
                                            0,
                                            std::move(genes),
                                            evolution::Origin::kTransplant,
                                            {body.first.id, motor.first.id},
                                            0,
                                            caller.user}};
  google::protobuf::RepeatedPtrField<v1::Genome> stored;
  EVO_GRPC_RETURN_IF_ERROR(
      StoreChildren(body.first, std::move(child), &stored));
  *response->mutable_child() = stored.Get(0);
  return grpc::Status::OK;
}

namespace {

// Appends values [first, last) of `from`, each rounded when `rounding` is set.
void AddValues(const std::vector<double>& from, size_t first, size_t last,
               const std::optional<Rounding>& rounding,
               google::protobuf::RepeatedField<double>* to) {
  const auto begin = from.begin() + static_cast<std::ptrdiff_t>(first);
  const auto end = from.begin() + static_cast<std::ptrdiff_t>(last);
  if (!rounding.has_value()) {
    to->Add(begin, end);
    return;
  }
  to->Reserve(to->size() + static_cast<int>(last - first));
  for (auto it = begin; it != end; ++it) to->Add((*rounding)(*it));
}

// Streams a replayed evaluation's trace: a header (exact), then chunks of
// `per_chunk` frames, their times and positions rounded when `rounding` is
// set; ends early when the caller loses access (`recheck`).
grpc::Status StreamTrace(const std::string& genome, const sim::Evaluation& e,
                         int per_chunk, const std::optional<Rounding>& rounding,
                         grpc::ServerContext* context, StreamRecheck* recheck,
                         grpc::ServerWriter<v1::TraceChunk>* writer) {
  const sim::MotionTrace& t = *e.trace;
  v1::TraceChunk head;
  v1::TraceHeader* header = head.mutable_header();
  header->set_genome(genome);
  header->set_dims(t.dims);
  header->set_node_count(t.node_count);
  for (const auto& [from, to] : t.limbs) {
    v1::Limb* limb = header->add_limbs();
    limb->set_from_node(from);
    limb->set_to_node(to);
  }
  header->set_frame_rate(t.frame_rate);
  header->set_frame_count(t.frame_count());
  MetricsToProto(e, header->mutable_metrics());
  const absl::Status still = recheck->Due();  // the replay may have been long
  if (!still.ok()) return ToGrpc(still);
  if (!recheck->Write(writer, head)) return grpc::Status::CANCELLED;
  const size_t per_frame = static_cast<size_t>((t.node_count + 1) * t.dims);
  for (int first = 0; first < t.frame_count(); first += per_chunk) {
    if (context->IsCancelled()) return grpc::Status::CANCELLED;
    // A clock read per chunk; the store only about once a second.
    EVO_GRPC_RETURN_IF_ERROR(recheck->Due());
    const int last = std::min(t.frame_count(), first + per_chunk);
    v1::TraceChunk chunk;
    v1::TraceFrames* frames = chunk.mutable_frames();
    frames->set_first_frame(first);
    AddValues(t.times, static_cast<size_t>(first), static_cast<size_t>(last),
              rounding, frames->mutable_times());
    AddValues(t.positions, static_cast<size_t>(first) * per_frame,
              static_cast<size_t>(last) * per_frame, rounding,
              frames->mutable_positions());
    if (!recheck->Write(writer, chunk)) return grpc::Status::CANCELLED;
  }
  return grpc::Status::OK;
}

}  // namespace

// Replays the genome with a trace and streams it: a header, then frame chunks.
grpc::Status EvoService::GetTrace(grpc::ServerContext* context,
                                  const v1::GetTraceRequest* request,
                                  grpc::ServerWriter<v1::TraceChunk>* writer) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParseGenomeName(request->genome(), "genome"));
  const int per_chunk = request->frames_per_chunk() == 0
                            ? kDefaultFramesPerChunk
                            : request->frames_per_chunk();
  if (per_chunk < 1 || per_chunk > kMaxFramesPerChunk) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("frames_per_chunk is ", request->frames_per_chunk(),
                     "; it must be in [1, ", kMaxFramesPerChunk, "]")));
  }
  std::optional<Rounding> rounding;
  if (request->has_position_resolution()) {
    EVO_GRPC_ASSIGN_OR_RETURN(
        Rounding made,
        Rounding::Make(request->position_resolution(), "position_resolution"));
    rounding = made;
  }
  EVO_GRPC_ASSIGN_OR_RETURN(auto found, ReadableGenome(store_, caller, id));
  StreamRecheck recheck =
      Recheck(context, [this, id = id](const Caller& again) {
        return ReadableGenome(store_, again, id).status();
      });
  // Named references, not a structured binding: the lambda below uses them,
  // and clang before 16 cannot capture a binding.
  const storage::GenomeRecord& genome = found.first;
  const storage::PopulationRecord& population = found.second;
  sim::Settings settings = population.settings;
  if (request->has_frame_rate()) settings.frame_rate = request->frame_rate();
  absl::Status valid = sim::ValidateSettings(settings);
  if (!valid.ok()) return ToGrpc(Prefixed("frame_rate: ", valid));
  absl::StatusOr<sim::Evaluation> e = [&] {
    // The replay takes up to a second or so: the watchdog checks meanwhile.
    StreamRecheck::BlockingSpan span(&recheck);
    return sim::Evaluate(population.species, genome.genes, settings,
                         population.fitness_path,
                         YieldingEvaluationOptions(/*record_trace=*/true));
  }();
  if (!e.ok()) return ToGrpc(e.status());
  if (genome.state == storage::GenomeState::kDone &&
      e->trace_hash != genome.trace_hash) {
    return ToGrpc(absl::InternalError(absl::StrCat(
        "replay of ", GenomeName(id),
        " differs from its stored evaluation (hash ", e->trace_hash, " vs ",
        genome.trace_hash, "): this build simulates differently")));
  }
  return StreamTrace(GenomeName(id), *e, per_chunk, rounding, context, &recheck,
                     writer);
}

}  // namespace evo::service

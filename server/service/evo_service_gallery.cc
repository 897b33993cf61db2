// EvoService: changing a population's visibility, and the gallery (Publish,
// ListGallery, GetGalleryEntry, Unpublish, Branch). The rules are in
// evo.proto.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/evolution/breeding.h"
#include "server/service/access.h"
#include "server/service/convert.h"
#include "server/service/evo_service.h"
#include "server/service/names.h"
#include "server/service/offspring.h"
#include "server/service/page_token.h"
#include "server/sim/species.h"

namespace evo::service {
namespace {

absl::Status CheckTitle(const std::string& title, absl::string_view field) {
  if (title.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(field, " is required"));
  }
  if (title.size() > kMaxDisplayName) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " is ", title.size(), " bytes; at most ",
                     kMaxDisplayName, " are allowed"));
  }
  return absl::OkStatus();
}

// Publishing makes a genome readable by everyone, so beyond reading it the
// caller must be free to share it: the population is public already, or the
// caller owns it, or breeds it in a session. A WATCHER only reads.
absl::Status MayPublish(storage::Store* store, const Caller& caller,
                        const storage::PopulationRecord& population,
                        int64_t genome_id) {
  if (population.visibility == storage::Visibility::kPublic ||
      Writable(caller, population)) {
    return absl::OkStatus();
  }
  absl::StatusOr<bool> breeder =
      store->IsSessionBreeder(population.id, caller.user);
  if (!breeder.ok()) return breeder.status();
  if (*breeder) return absl::OkStatus();
  return absl::PermissionDeniedError(
      absl::StrCat("only the owner of ", PopulationName(population.id),
                   " or a breeder in one of its sessions can publish ",
                   GenomeName(genome_id)));
}

}  // namespace

grpc::Status EvoService::UpdatePopulation(
    grpc::ServerContext* context, const v1::UpdatePopulationRequest* request,
    v1::Population* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(
      int64_t id, ParsePopulationName(request->population(), "population"));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::PopulationRecord record,
                            WritablePopulation(store_, caller, id, "change"));
  if (request->has_visibility()) {
    EVO_GRPC_ASSIGN_OR_RETURN(storage::Visibility visibility,
                              VisibilityFromProto(request->visibility()));
    EVO_GRPC_ASSIGN_OR_RETURN(record, store_->SetVisibility(id, visibility));
  }
  return ToGrpc(FillPopulation(record, response));
}

grpc::Status EvoService::Publish(grpc::ServerContext* context,
                                 const v1::PublishRequest* request,
                                 v1::GalleryEntry* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t id,
                            ParseGenomeName(request->genome(), "genome"));
  absl::Status title = CheckTitle(request->title(), "title");
  if (!title.ok()) return ToGrpc(title);
  EVO_GRPC_ASSIGN_OR_RETURN(auto found, ReadableGenome(store_, caller, id));
  EVO_GRPC_RETURN_IF_ERROR(MayPublish(store_, caller, found.second, id));
  EVO_GRPC_ASSIGN_OR_RETURN(storage::GalleryEntry entry,
                            store_->Publish(id, request->title(), caller.user));
  GalleryEntryToProto(entry, found.second, response);
  return grpc::Status::OK;
}

grpc::Status EvoService::ListGallery(grpc::ServerContext* context,
                                     const v1::ListGalleryRequest* request,
                                     v1::ListGalleryResponse* response) {
  EVO_REQUIRE_AUTH(context);
  EVO_GRPC_ASSIGN_OR_RETURN(int page_size, PageSize(request->page_size()));
  if (!request->species().empty()) {
    absl::StatusOr<const sim::Species*> species =
        sim::FindSpecies(request->species());
    if (!species.ok()) {
      return ToGrpc(absl::InvalidArgumentError(
          absl::StrCat("species: ", species.status().message())));
    }
  }
  const std::string query = absl::StrCat("gallery/", request->species());
  EVO_GRPC_ASSIGN_OR_RETURN(int64_t before,
                            PageStartId(request->page_token(), query));
  EVO_GRPC_ASSIGN_OR_RETURN(
      std::vector<storage::GalleryEntry> page,
      store_->ListGallery(before, page_size + 1, request->species()));
  const bool more = page.size() > static_cast<size_t>(page_size);
  if (more) page.pop_back();
  for (const storage::GalleryEntry& entry : page) {
    EVO_GRPC_ASSIGN_OR_RETURN(
        storage::PopulationRecord population,
        store_->GetPopulation(entry.genome.population_id));
    GalleryEntryToProto(entry, population, response->add_entries());
  }
  if (more) {
    response->set_next_page_token(
        EncodePageToken(query, {.last_id = page.back().id}));
  }
  return grpc::Status::OK;
}

// The gallery entry named `name` and its genome's population.
absl::StatusOr<std::pair<storage::GalleryEntry, storage::PopulationRecord>>
EvoService::FindEntry(absl::string_view name, absl::string_view field) {
  absl::StatusOr<int64_t> id = ParseGalleryName(name, field);
  if (!id.ok()) return id.status();
  absl::StatusOr<storage::GalleryEntry> entry = store_->GetGalleryEntry(*id);
  if (!entry.ok()) return entry.status();
  absl::StatusOr<storage::PopulationRecord> population =
      store_->GetPopulation(entry->genome.population_id);
  if (!population.ok()) return population.status();
  return std::make_pair(*std::move(entry), *std::move(population));
}

grpc::Status EvoService::GetGalleryEntry(
    grpc::ServerContext* context, const v1::GetGalleryEntryRequest* request,
    v1::GalleryEntry* response) {
  EVO_REQUIRE_AUTH(context);
  EVO_GRPC_ASSIGN_OR_RETURN(auto found, FindEntry(request->entry(), "entry"));
  GalleryEntryToProto(found.first, found.second, response);
  return grpc::Status::OK;
}

grpc::Status EvoService::Unpublish(grpc::ServerContext* context,
                                   const v1::UnpublishRequest* request,
                                   v1::UnpublishResponse* /*response*/) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(auto found, FindEntry(request->entry(), "entry"));
  const auto& [entry, population] = found;
  if (!caller.user.empty() && caller.user != entry.publisher &&
      !Writable(caller, population)) {
    return ToGrpc(absl::PermissionDeniedError(
        absl::StrCat("only its publisher (", entry.publisher,
                     ") or the owner of ", PopulationName(population.id),
                     " can unpublish ", GalleryName(entry.id))));
  }
  return ToGrpc(store_->Unpublish(entry.id));
}

absl::StatusOr<std::pair<storage::GenomeRecord, storage::PopulationRecord>>
EvoService::BranchSource(const Caller& caller, absl::string_view source) {
  if (absl::StartsWith(source, "gallery/")) {
    auto found = FindEntry(source, "source");
    if (!found.ok()) return found.status();
    return std::make_pair(found->first.genome, found->second);
  }
  absl::StatusOr<int64_t> genome_id = ParseGenomeName(source, "source");
  if (!genome_id.ok()) return genome_id.status();
  return ReadableGenome(store_, caller, *genome_id);
}

grpc::Status EvoService::Branch(grpc::ServerContext* context,
                                const v1::BranchRequest* request,
                                v1::Population* response) {
  EVO_AUTHENTICATE(caller, context);
  EVO_GRPC_ASSIGN_OR_RETURN(auto found,
                            BranchSource(caller, request->source()));
  const auto& [genome, source] = found;
  storage::PopulationRecord record = source;
  record.size = request->size() == 0 ? source.size : request->size();
  absl::Status size = CheckSize(record.size, options_.max_population_size);
  if (!size.ok()) return ToGrpc(size);
  record.display_name = request->display_name().empty()
                            ? absl::StrCat("branch of ", GenomeName(genome.id))
                            : request->display_name();
  EVO_GRPC_RETURN_IF_ERROR(CheckTitle(record.display_name, "display_name"));
  EVO_GRPC_ASSIGN_OR_RETURN(record.visibility,
                            VisibilityFromProto(request->visibility()));
  record.owner = caller.user;
  record.seed =
      request->seed() != 0 ? request->seed() : FreshSeed(&seed_counter_);
  record.generation = 0;
  record.target_generation = 0;
  // The source's sessions set its vote weight and picks; a branch starts
  // without sessions.
  record.breeding.vote_weight = evolution::BreedingSettings{}.vote_weight;
  record.breeding.picks_only = false;
  record.breeding.elitism = std::min(record.breeding.elitism, record.size);
  return ToGrpc(
      StartPopulation(record,
                      BranchMembers(genome, record.breeding, record.size,
                                    record.seed, caller.user),
                      response));
}

}  // namespace evo::service

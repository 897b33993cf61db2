#include "server/service/access.h"

#include "absl/strings/str_cat.h"
#include "server/service/names.h"

namespace evo::service {

bool Readable(const Caller& caller, const storage::PopulationRecord& p) {
  return caller.user.empty() || p.owner.empty() || p.owner == caller.user ||
         p.visibility == storage::Visibility::kPublic;
}

absl::Status CanRead(const Caller& caller, const storage::PopulationRecord& p) {
  if (Readable(caller, p)) return absl::OkStatus();
  // Word for word the store's NOT_FOUND for a missing population.
  return absl::NotFoundError(
      absl::StrCat("population ", p.id, " does not exist"));
}

absl::Status CanWrite(const Caller& caller, const storage::PopulationRecord& p,
                      absl::string_view action) {
  absl::Status readable = CanRead(caller, p);
  if (!readable.ok()) return readable;
  if (caller.user.empty() || p.owner.empty() || p.owner == caller.user) {
    return absl::OkStatus();
  }
  return absl::PermissionDeniedError(absl::StrCat("only its owner (", p.owner,
                                                  ") can ", action, " ",
                                                  PopulationName(p.id)));
}

absl::StatusOr<storage::PopulationRecord> ReadablePopulation(
    storage::Store* store, const Caller& caller, int64_t id) {
  absl::StatusOr<storage::PopulationRecord> p = store->GetPopulation(id);
  if (!p.ok()) return p.status();
  absl::Status readable = CanRead(caller, *p);
  if (!readable.ok()) return readable;
  return p;
}

absl::StatusOr<storage::PopulationRecord> WritablePopulation(
    storage::Store* store, const Caller& caller, int64_t id,
    absl::string_view action) {
  absl::StatusOr<storage::PopulationRecord> p = store->GetPopulation(id);
  if (!p.ok()) return p.status();
  absl::Status writable = CanWrite(caller, *p, action);
  if (!writable.ok()) return writable;
  return p;
}

absl::StatusOr<std::pair<storage::GenomeRecord, storage::PopulationRecord>>
ReadableGenome(storage::Store* store, const Caller& caller, int64_t id) {
  absl::StatusOr<storage::GenomeRecord> genome = store->GetGenome(id);
  if (!genome.ok()) return genome.status();
  absl::StatusOr<storage::PopulationRecord> p =
      store->GetPopulation(genome->population_id);
  if (!p.ok()) return p.status();
  if (!Readable(caller, *p)) {
    // Word for word the store's NOT_FOUND for a missing genome.
    return absl::NotFoundError(absl::StrCat("genome ", id, " does not exist"));
  }
  return std::make_pair(*std::move(genome), *std::move(p));
}

}  // namespace evo::service

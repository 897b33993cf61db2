#include "server/service/access.h"

#include <optional>

#include "absl/strings/str_cat.h"
#include "server/service/names.h"

namespace evo::service {

bool Readable(const Caller& caller, const storage::PopulationRecord& p) {
  return Writable(caller, p) || p.visibility == storage::Visibility::kPublic;
}

bool Writable(const Caller& caller, const storage::PopulationRecord& p) {
  return caller.user.empty() || p.owner.empty() || p.owner == caller.user;
}

absl::StatusOr<bool> ReadableBy(storage::Store* store, const Caller& caller,
                                const storage::PopulationRecord& p) {
  if (Readable(caller, p)) return true;
  if (p.visibility != storage::Visibility::kMembers) return false;
  return store->IsSessionMember(p.id, caller.user);
}

namespace {

absl::Status PopulationNotFound(int64_t id) {
  // Word for word the store's NOT_FOUND for a missing population.
  return absl::NotFoundError(
      absl::StrCat("population ", id, " does not exist"));
}

}  // namespace

absl::Status CanRead(const Caller& caller, const storage::PopulationRecord& p) {
  if (Readable(caller, p)) return absl::OkStatus();
  return PopulationNotFound(p.id);
}

absl::Status CanWrite(const Caller& caller, const storage::PopulationRecord& p,
                      absl::string_view action) {
  return CanWrite(caller, p, action, Readable(caller, p));
}

absl::Status CanWrite(const Caller& caller, const storage::PopulationRecord& p,
                      absl::string_view action, bool readable) {
  if (Writable(caller, p)) return absl::OkStatus();
  if (!readable) return PopulationNotFound(p.id);
  return absl::PermissionDeniedError(absl::StrCat("only its owner (", p.owner,
                                                  ") can ", action, " ",
                                                  PopulationName(p.id)));
}

absl::StatusOr<storage::PopulationRecord> ReadablePopulation(
    storage::Store* store, const Caller& caller, int64_t id) {
  absl::StatusOr<storage::PopulationRecord> p = store->GetPopulation(id);
  if (!p.ok()) return p.status();
  absl::StatusOr<bool> readable = ReadableBy(store, caller, *p);
  if (!readable.ok()) return readable.status();
  if (!*readable) return PopulationNotFound(id);
  return p;
}

absl::StatusOr<storage::PopulationRecord> WritablePopulation(
    storage::Store* store, const Caller& caller, int64_t id,
    absl::string_view action) {
  absl::StatusOr<storage::PopulationRecord> p = store->GetPopulation(id);
  if (!p.ok()) return p.status();
  if (Writable(caller, *p)) return p;
  absl::StatusOr<bool> readable = ReadableBy(store, caller, *p);
  if (!readable.ok()) return readable.status();
  absl::Status writable = CanWrite(caller, *p, action, *readable);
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
  absl::StatusOr<bool> readable = ReadableBy(store, caller, *p);
  if (!readable.ok()) return readable.status();
  if (!*readable) {
    absl::StatusOr<std::optional<int64_t>> entry = store->FindGalleryEntry(id);
    if (!entry.ok()) return entry.status();
    readable = entry->has_value();
  }
  if (!*readable) {
    // Word for word the store's NOT_FOUND for a missing genome.
    return absl::NotFoundError(absl::StrCat("genome ", id, " does not exist"));
  }
  return std::make_pair(*std::move(genome), *std::move(p));
}

}  // namespace evo::service

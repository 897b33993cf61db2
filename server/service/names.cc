#include "server/service/names.h"

#include <algorithm>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace evo::service {
namespace {

constexpr size_t kMaxShownName = 64;

// Parses "{collection}/{id}" or "{id}".
absl::StatusOr<int64_t> ParseName(absl::string_view name,
                                  absl::string_view collection,
                                  absl::string_view field) {
  absl::string_view id_text = name;
  const std::string prefix = absl::StrCat(collection, "/");
  if (absl::StartsWith(id_text, prefix)) id_text.remove_prefix(prefix.size());
  int64_t id = 0;
  const bool digits = !id_text.empty() && id_text.size() <= 18 &&
                      std::all_of(id_text.begin(), id_text.end(), [](char c) {
                        return absl::ascii_isdigit(c);
                      });
  if (digits && absl::SimpleAtoi(id_text, &id) && id > 0) return id;
  if (name.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " is required: \"", collection, "/{id}\""));
  }
  const absl::string_view shown = name.substr(0, kMaxShownName);
  return absl::InvalidArgumentError(absl::StrCat(
      field, " \"", absl::CHexEscape(shown),
      name.size() > kMaxShownName ? "..." : "", "\" is not a ", collection,
      " name; expected \"", collection, "/{id}\" with a positive integer id"));
}

}  // namespace

std::string PopulationName(int64_t id) {
  return absl::StrCat("populations/", id);
}
std::string GenomeName(int64_t id) { return absl::StrCat("genomes/", id); }

std::string SessionName(int64_t id) { return absl::StrCat("sessions/", id); }

std::string GalleryName(int64_t id) { return absl::StrCat("gallery/", id); }

absl::StatusOr<int64_t> ParseGalleryName(absl::string_view name,
                                         absl::string_view field) {
  return ParseName(name, "gallery", field);
}

absl::StatusOr<int64_t> ParseSessionName(absl::string_view name,
                                         absl::string_view field) {
  return ParseName(name, "sessions", field);
}

absl::StatusOr<int64_t> ParsePopulationName(absl::string_view name,
                                            absl::string_view field) {
  return ParseName(name, "populations", field);
}

absl::StatusOr<int64_t> ParseGenomeName(absl::string_view name,
                                        absl::string_view field) {
  return ParseName(name, "genomes", field);
}

}  // namespace evo::service

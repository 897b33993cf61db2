// Resource names of the evo.v1 API: "populations/{id}" and "genomes/{id}", ids
// positive decimal integers. The bare id ("7") is accepted wherever a name is.
#ifndef EVO_SERVER_SERVICE_NAMES_H_
#define EVO_SERVER_SERVICE_NAMES_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::service {

std::string PopulationName(int64_t id);
std::string GenomeName(int64_t id);
std::string SessionName(int64_t id);
std::string GalleryName(int64_t id);  // "gallery/{id}"

// The id in a population name, or INVALID_ARGUMENT naming `field`
// ("population", "name", ...) when empty or malformed.
absl::StatusOr<int64_t> ParsePopulationName(absl::string_view name,
                                            absl::string_view field);
absl::StatusOr<int64_t> ParseGenomeName(absl::string_view name,
                                        absl::string_view field);
absl::StatusOr<int64_t> ParseSessionName(absl::string_view name,
                                         absl::string_view field);
absl::StatusOr<int64_t> ParseGalleryName(absl::string_view name,
                                         absl::string_view field);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_NAMES_H_

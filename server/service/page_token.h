// Opaque page tokens for List calls: the position after the last item returned,
// bound to the query that made it (a token from another query is rejected).
#ifndef EVO_SERVER_SERVICE_PAGE_TOKEN_H_
#define EVO_SERVER_SERVICE_PAGE_TOKEN_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::service {

struct PagePosition {
  int64_t last_id = 0;
  double last_fitness = 0;  // for fitness order
};

// `query` is a canonical description of the request's filters and order.
std::string EncodePageToken(absl::string_view query,
                            const PagePosition& position);
// INVALID_ARGUMENT "page_token is malformed" or "... was made for another
// query".
absl::StatusOr<PagePosition> DecodePageToken(absl::string_view token,
                                             absl::string_view query);

// For listings keyed by id alone: 0 for an empty token (the first page),
// otherwise the decoded position's last_id; errors as DecodePageToken.
absl::StatusOr<int64_t> PageStartId(absl::string_view token,
                                    absl::string_view query);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_PAGE_TOKEN_H_

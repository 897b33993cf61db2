#include "server/service/page_token.h"

#include <bit>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/evolution/breeding.h"

namespace evo::service {
namespace {

constexpr size_t kMaxTokenBytes = 512;

// A 64-bit fingerprint of the query: FNV-1a over its bytes, then mixed.
uint64_t Fingerprint(absl::string_view query) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : query) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return evolution::Mix64(h);
}

}  // namespace

// Token text before base64: "1:{fingerprint}:{last_id}:{fitness bits}", each a
// decimal integer; the fingerprint binds it to the query.
std::string EncodePageToken(absl::string_view query,
                            const PagePosition& position) {
  const std::string raw =
      absl::StrCat("1:", Fingerprint(query), ":", position.last_id, ":",
                   std::bit_cast<uint64_t>(position.last_fitness));
  return absl::WebSafeBase64Escape(raw);
}

absl::StatusOr<PagePosition> DecodePageToken(absl::string_view token,
                                             absl::string_view query) {
  const absl::Status malformed = absl::InvalidArgumentError(
      "page_token is malformed; pass the next_page_token of the previous "
      "response");
  std::string raw;
  if (token.size() > kMaxTokenBytes ||
      !absl::WebSafeBase64Unescape(token, &raw)) {
    return malformed;
  }
  const std::vector<absl::string_view> parts = absl::StrSplit(raw, ':');
  uint64_t fingerprint = 0, fitness_bits = 0;
  PagePosition position;
  if (parts.size() != 4 || parts[0] != "1" ||
      !absl::SimpleAtoi(parts[1], &fingerprint) ||
      !absl::SimpleAtoi(parts[2], &position.last_id) ||
      !absl::SimpleAtoi(parts[3], &fitness_bits) || position.last_id < 0) {
    return malformed;
  }
  if (fingerprint != Fingerprint(query)) {
    return absl::InvalidArgumentError(
        "page_token was made for another query; keep the other fields "
        "unchanged "
        "while paging");
  }
  position.last_fitness = std::bit_cast<double>(fitness_bits);
  return position;
}

absl::StatusOr<int64_t> PageStartId(absl::string_view token,
                                    absl::string_view query) {
  if (token.empty()) return 0;
  absl::StatusOr<PagePosition> position = DecodePageToken(token, query);
  if (!position.ok()) return position.status();
  return position->last_id;
}

}  // namespace evo::service

#include "server/service/auth.h"

#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <openssl/sha.h>

#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace evo::service {
namespace {

constexpr absl::string_view kTokenPrefix = "evo_";
constexpr size_t kTokenBytes = 32;

// The token of "Bearer TOKEN" (the scheme's case ignored), or "" when the
// value is not of that form.
absl::string_view BearerToken(absl::string_view value) {
  constexpr absl::string_view kScheme = "bearer ";
  if (value.size() <= kScheme.size() ||
      !absl::EqualsIgnoreCase(value.substr(0, kScheme.size()), kScheme)) {
    return "";
  }
  absl::string_view token =
      absl::StripAsciiWhitespace(value.substr(kScheme.size()));
  for (const char c : token) {
    if (c <= ' ' || c > '~') return "";
  }
  return token;
}

// The token a call carries, or UNAUTHENTICATED.
absl::StatusOr<absl::string_view> CallToken(const grpc::ServerContext& context,
                                            absl::string_view how_to_get_one) {
  const auto& metadata = context.client_metadata();
  const auto found = metadata.find("authorization");
  if (found == metadata.end()) {
    return absl::UnauthenticatedError(
        absl::StrCat("this server requires an API token: send the metadata "
                     "\"authorization: Bearer TOKEN\" (",
                     how_to_get_one, ")"));
  }
  const absl::string_view token = BearerToken(
      absl::string_view(found->second.data(), found->second.size()));
  if (token.empty()) {
    return absl::UnauthenticatedError(
        "malformed authorization metadata: expected \"Bearer TOKEN\"");
  }
  return token;
}

}  // namespace

absl::StatusOr<Caller> Authenticate(const grpc::ServerContext& context,
                                    storage::UserStore* store, bool required) {
  if (!required) return Caller{};
  absl::StatusOr<absl::string_view> token = CallToken(
      context, "evo --token or $EVO_TOKEN; `evod user add NAME` makes one");
  if (!token.ok()) return token.status();
  absl::StatusOr<storage::UserRecord> user =
      store->FindUserByTokenHash(TokenSha256(*token));
  if (absl::IsNotFound(user.status())) {
    return absl::UnauthenticatedError("the API token is unknown or revoked");
  }
  if (!user.ok()) return user.status();
  return Caller{user->name};
}

absl::StatusOr<Caller> AuthenticateSharedToken(
    const grpc::ServerContext& context, absl::string_view token_sha256) {
  absl::StatusOr<absl::string_view> token =
      CallToken(context,
                "the evaluator's --token-file, which coordinators "
                "read with --evaluator-token-file");
  if (!token.ok()) return token.status();
  const std::string hash = TokenSha256(*token);
  // Constant time: the comparison's duration tells nothing of the token.
  if (hash.size() != token_sha256.size() ||
      CRYPTO_memcmp(hash.data(), token_sha256.data(), hash.size()) != 0) {
    return absl::UnauthenticatedError("the token is not this evaluator's");
  }
  return Caller{std::string(kFleetCaller)};
}

std::string TokenSha256(absl::string_view token) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(),
         digest);
  return absl::BytesToHexString(
      absl::string_view(reinterpret_cast<const char*>(digest), sizeof(digest)));
}

absl::StatusOr<std::string> RandomBytes(size_t count) {
  std::string bytes(count, '\0');
  if (count > 0 &&
      RAND_bytes(reinterpret_cast<unsigned char*>(bytes.data()),
                 static_cast<int>(count)) != 1) {
    return absl::InternalError(
        absl::StrCat("OpenSSL's RAND_bytes could not make ", count,
                     " random bytes (its generator is not seeded)"));
  }
  return bytes;
}

absl::StatusOr<std::string> NewToken() {
  absl::StatusOr<std::string> bytes = RandomBytes(kTokenBytes);
  if (!bytes.ok()) return bytes.status();
  return absl::StrCat(kTokenPrefix, absl::WebSafeBase64Escape(*bytes));
}

absl::StatusOr<std::string> NewJoinCode() {
  absl::StatusOr<std::string> bytes = RandomBytes(16);
  if (!bytes.ok()) return bytes.status();
  return absl::BytesToHexString(*bytes);
}

}  // namespace evo::service

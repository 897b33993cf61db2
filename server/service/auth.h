// Authentication of evo.v1 calls: API tokens sent as the metadata
// "authorization: Bearer TOKEN", checked against the store's users on every
// call (no cache, so a revoked token stops working at its very next call).
// The store keeps only SHA-256(token) in hex; the token is shown once, by
// `evod user add`.
#ifndef EVO_SERVER_SERVICE_AUTH_H_
#define EVO_SERVER_SERVICE_AUTH_H_

#include <grpcpp/server_context.h>

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/storage/store.h"

namespace evo::service {

// Who makes a call.
struct Caller {
  std::string user;  // the user's name; "" when authentication is off
};

// The caller of `context`: the user whose token the call carries. Without
// `required` (evod --insecure-no-auth) every call is the anonymous Caller{""}
// and metadata is ignored. UNAUTHENTICATED when the metadata is missing or
// malformed, or the token is unknown or revoked; a store failure is returned
// as it is.
absl::StatusOr<Caller> Authenticate(const grpc::ServerContext& context,
                                    storage::UserStore* store, bool required);

// The caller of every call to an evaluator (evod evaluator --token-file):
// the coordinators of a fleet share its one token.
inline constexpr absl::string_view kFleetCaller = "fleet";

// The caller of `context` when the one accepted token is the one whose
// TokenSha256 is `token_sha256` (evod evaluator --token-file):
// Caller{kFleetCaller}, or UNAUTHENTICATED when the metadata is missing or
// malformed or carries another token. Compares in constant time.
absl::StatusOr<Caller> AuthenticateSharedToken(
    const grpc::ServerContext& context, absl::string_view token_sha256);

// SHA-256 of `token` as 64 lowercase hex digits (OpenSSL's libcrypto).
std::string TokenSha256(absl::string_view token);

// `count` bytes from OpenSSL's RAND_bytes, the cryptographically secure
// generator (seeded from the kernel's). INTERNAL if it fails.
absl::StatusOr<std::string> RandomBytes(size_t count);

// A new API token: "evo_" and the unpadded base64url of 32 RandomBytes.
absl::StatusOr<std::string> NewToken();

// A new session join code: 16 RandomBytes (128 bits) as 32 lowercase hex
// digits.
absl::StatusOr<std::string> NewJoinCode();

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_AUTH_H_

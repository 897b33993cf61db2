// Re-checking the caller of an open stream. A stream's first check (auth.h,
// access.h) holds only for that moment: a token revoked, a population made
// private or a member removed afterwards must end the stream too. So every
// stream re-runs its RPC's own checks, the same functions, from its loop.
#ifndef EVO_SERVER_SERVICE_STREAM_RECHECK_H_
#define EVO_SERVER_SERVICE_STREAM_RECHECK_H_

#include <algorithm>
#include <functional>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "server/service/auth.h"

namespace evo::service {

// How often a stream re-checks: below a second, so that a stream that waits
// at most until the next check (UntilDue) ends within a second of the loss.
inline constexpr absl::Duration kStreamRecheckInterval =
    absl::Milliseconds(900);

class StreamRecheck {
 public:
  // Authenticates the call again (against the store, as at its start).
  using Authenticator = std::function<absl::StatusOr<Caller>()>;
  // The access check the RPC made at its start, for the caller found now.
  using AccessCheck = std::function<absl::Status(const Caller&)>;

  // The first check is due one interval from now: the RPC has just made it.
  StreamRecheck(Authenticator authenticate, AccessCheck access)
      : authenticate_(std::move(authenticate)),
        access_(std::move(access)),
        next_(absl::Now() + kStreamRecheckInterval) {}

  // OK while the caller may go on; otherwise the status a new call would get
  // (UNAUTHENTICATED, NOT_FOUND, PERMISSION_DENIED), and from then on always
  // that. Asks the store only when a check is due, so that a stream may call
  // it at every message: otherwise it costs one clock read.
  absl::Status Due();

  // How long a stream may wait before it must call Due() again.
  absl::Duration UntilDue() const {
    return std::max(absl::ZeroDuration(), next_ - absl::Now());
  }

 private:
  const Authenticator authenticate_;
  const AccessCheck access_;
  absl::Time next_;
  absl::Status lost_;  // the first failed check's status
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_STREAM_RECHECK_H_

#include "server/service/stream_recheck.h"

namespace evo::service {

absl::Status StreamRecheck::Due() {
  if (!lost_.ok()) return lost_;
  const absl::Time now = absl::Now();
  if (now < next_) return absl::OkStatus();
  next_ = now + kStreamRecheckInterval;
  absl::StatusOr<Caller> caller = authenticate_();
  lost_ = caller.ok() ? access_(*caller) : caller.status();
  return lost_;
}

}  // namespace evo::service

#include "server/service/stream_recheck.h"

#include <algorithm>

namespace evo::service {

void StreamRecheck::Shared::CheckIfDue(absl::Time now) {
  if (!lost.ok() || now < next) return;
  next = now + kStreamRecheckInterval;
  absl::StatusOr<Caller> caller = authenticate();
  lost = caller.ok() ? access(*caller) : caller.status();
  lost_at = now;
}

StreamRecheck::StreamRecheck(Authenticator authenticate, AccessCheck access,
                             StreamWatchdog* watchdog, Canceller cancel)
    : shared_(std::make_shared<Shared>()), watchdog_(watchdog) {
  shared_->authenticate = std::move(authenticate);
  shared_->access = std::move(access);
  shared_->cancel = std::move(cancel);
  {
    absl::MutexLock lock(&shared_->mu);
    shared_->next = absl::Now() + kStreamRecheckInterval;
  }
  if (watchdog_ != nullptr) watchdog_->Add(shared_);
}

StreamRecheck::StreamRecheck(StreamRecheck&& other) noexcept
    : shared_(std::move(other.shared_)), watchdog_(other.watchdog_) {
  other.watchdog_ = nullptr;
}

StreamRecheck::~StreamRecheck() {
  if (shared_ == nullptr) return;
  {
    // After this the watchdog neither checks nor cancels: the call (and what
    // the functions captured) may be gone once the stream's handler returns.
    absl::MutexLock lock(&shared_->mu);
    shared_->open = false;
  }
  if (watchdog_ != nullptr) watchdog_->Remove(shared_.get());
}

absl::Status StreamRecheck::Due() {
  absl::MutexLock lock(&shared_->mu);
  shared_->CheckIfDue(absl::Now());
  if (!shared_->lost.ok()) shared_->told = true;
  return shared_->lost;
}

absl::Duration StreamRecheck::UntilDue() const {
  absl::MutexLock lock(&shared_->mu);
  return std::max(absl::ZeroDuration(), shared_->next - absl::Now());
}

StreamRecheck::BlockingSpan::BlockingSpan(StreamRecheck* recheck)
    : recheck_(recheck) {
  absl::MutexLock lock(&recheck_->shared_->mu);
  ++recheck_->shared_->blocking;
}

StreamRecheck::BlockingSpan::~BlockingSpan() {
  absl::MutexLock lock(&recheck_->shared_->mu);
  --recheck_->shared_->blocking;
}

StreamWatchdog::StreamWatchdog(absl::Duration tick)
    : tick_(tick), thread_([this] { Run(); }) {}

StreamWatchdog::~StreamWatchdog() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

int StreamWatchdog::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(streams_.size());
}

void StreamWatchdog::Add(std::shared_ptr<StreamRecheck::Shared> stream) {
  absl::MutexLock lock(&mu_);
  streams_.push_back(std::move(stream));
}

void StreamWatchdog::Remove(const StreamRecheck::Shared* stream) {
  absl::MutexLock lock(&mu_);
  auto it = std::find_if(streams_.begin(), streams_.end(),
                         [stream](const auto& s) { return s.get() == stream; });
  if (it == streams_.end()) return;
  std::swap(*it, streams_.back());
  streams_.pop_back();
}

void StreamWatchdog::Run() {
  for (;;) {
    {
      absl::MutexLock lock(&mu_);
      const auto stopping = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
        return stopping_;
      };
      if (mu_.AwaitWithTimeout(absl::Condition(&stopping), tick_)) return;
    }
    Visit(absl::Now());
  }
}

void StreamWatchdog::Visit(absl::Time now) {
  std::vector<std::shared_ptr<StreamRecheck::Shared>> streams;
  {
    absl::MutexLock lock(&mu_);
    streams = streams_;
  }
  for (const std::shared_ptr<StreamRecheck::Shared>& s : streams) {
    absl::MutexLock lock(&s->mu);
    if (!s->open || s->blocking == 0 || s->cancelled) continue;
    s->CheckIfDue(now);
    if (s->lost.ok() || s->told || now < s->lost_at + kStreamCancelGrace) {
      continue;
    }
    s->cancelled = true;
    if (s->cancel != nullptr) s->cancel();
  }
}

}  // namespace evo::service

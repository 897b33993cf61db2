// Reading a bidirectional stream's requests ahead of its handler, on a thread
// of its own, so that the handler can take every request that has already
// arrived (BatchEvaluate evaluates them together in lanes) without blocking on
// the next one. A synchronous gRPC stream allows one reader and one writer at
// once, so the handler keeps writing responses while this reads.
//
// Each request read is re-checked first (StreamRecheck::Due, as the handler's
// own loop would): a failed check ends the reading, and status() holds the
// failure for the handler to return once it has answered what came before.
//
// Thread-safe between the one handler thread and the reader thread.
#ifndef EVO_SERVER_SERVICE_STREAM_READ_AHEAD_H_
#define EVO_SERVER_SERVICE_STREAM_READ_AHEAD_H_

#include <algorithm>
#include <cstddef>
#include <deque>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/service/stream_recheck.h"

namespace evo::service {

template <typename Request, typename Stream>
class StreamReadAhead {
 public:
  // How much of `capacity` and of Take's `most` a request counts for (at
  // least 1): BatchEvaluate counts the genomes a message carries.
  using Weight = std::function<size_t(const Request&)>;

  // Starts reading `stream` (not owned; it and `recheck` must outlive this
  // object), holding requests not yet taken up to a total weight of
  // `capacity` (>= 1; one request is read even if it weighs more). Without a
  // `weight`, each request weighs 1. `cancel` cancels the call
  // (grpc::ServerContext::TryCancel): the only way to end a read the client
  // leaves open, used by Stop.
  StreamReadAhead(Stream* stream, StreamRecheck* recheck, size_t capacity,
                  std::function<void()> cancel, Weight weight = nullptr)
      : stream_(stream),
        recheck_(recheck),
        capacity_(capacity < 1 ? 1 : capacity),
        cancel_(std::move(cancel)),
        weight_(std::move(weight)),
        thread_([this] { Loop(); }) {}
  StreamReadAhead(const StreamReadAhead&) = delete;
  StreamReadAhead& operator=(const StreamReadAhead&) = delete;
  ~StreamReadAhead() { Stop(); }

  // Blocks until a request is waiting or the reading has ended; then, with a
  // positive `linger`, until requests of weight `most` are waiting, the
  // reading has ended or `linger` has passed (a client that sends a whole
  // batch and half-closes gets it taken whole, not in pieces as it arrives);
  // then moves waiting requests, in order, into *out (replacing its
  // contents): the first, and each next one while their weight stays within
  // `most` (>= 1). False, with *out empty, once the reading has ended and
  // every request has been taken.
  bool Take(size_t most, std::vector<Request>* out,
            absl::Duration linger = absl::ZeroDuration()) {
    out->clear();
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(this, &StreamReadAhead::ReadyLocked));
    if (linger > absl::ZeroDuration() && !ended_ && weight_queued_ < most) {
      const auto full_or_ended = [this, most]()
                                     ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
                                       return ended_ || weight_queued_ >= most;
                                     };
      mu_.AwaitWithTimeout(absl::Condition(&full_or_ended), linger);
    }
    size_t taken = 0;
    while (!queue_.empty()) {
      const size_t next = queue_.front().second;
      if (!out->empty() && taken + next > most) break;
      taken += next;
      weight_queued_ -= next;
      out->push_back(std::move(queue_.front().first));
      queue_.pop_front();
    }
    return !out->empty();
  }

  // Why the reading ended: OK at the end of the stream or on cancellation,
  // else the failed re-check's status. Meaningful once Take returned false.
  absl::Status status() const {
    absl::MutexLock lock(&mu_);
    return status_;
  }

  // Stops reading: cancels the call if the reader is still waiting for the
  // client, and joins the reader. Idempotent; the destructor calls it.
  void Stop() {
    bool cancel = false;
    {
      absl::MutexLock lock(&mu_);
      stopping_ = true;
      cancel = !ended_;
    }
    if (cancel && cancel_) cancel_();
    if (thread_.joinable()) thread_.join();
  }

 private:
  bool ReadyLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !queue_.empty() || ended_;
  }
  bool RoomLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return weight_queued_ < capacity_ || stopping_;
  }

  void Loop() {
    for (;;) {
      {
        absl::MutexLock lock(&mu_);
        mu_.Await(absl::Condition(this, &StreamReadAhead::RoomLocked));
        if (stopping_) break;
      }
      Request request;
      if (!stream_->Read(&request)) break;
      absl::Status due = recheck_->Due();
      absl::MutexLock lock(&mu_);
      if (!due.ok()) {
        status_ = std::move(due);
        break;
      }
      const size_t weight =
          weight_ == nullptr ? 1 : std::max<size_t>(1, weight_(request));
      weight_queued_ += weight;
      queue_.emplace_back(std::move(request), weight);
    }
    absl::MutexLock lock(&mu_);
    ended_ = true;
  }

  Stream* const stream_;
  StreamRecheck* const recheck_;
  const size_t capacity_;
  const std::function<void()> cancel_;
  const Weight weight_;
  mutable absl::Mutex mu_;
  // Requests not yet taken, with their weights, and the weights' sum.
  std::deque<std::pair<Request, size_t>> queue_ ABSL_GUARDED_BY(mu_);
  size_t weight_queued_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Status status_ ABSL_GUARDED_BY(mu_);
  bool ended_ ABSL_GUARDED_BY(mu_) = false;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;  // last: started once everything above is set
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_STREAM_READ_AHEAD_H_

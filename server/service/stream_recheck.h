// Re-checking the caller of an open stream. A stream's first check (auth.h,
// access.h) holds only for that moment: a token revoked, a population made
// private or a member removed afterwards must end the stream too. So every
// stream re-runs its RPC's own checks, the same functions, from its loop.
//
// A stream cannot run its loop while it is blocked: in a Write to a client
// that stopped reading (flow control holds the write until it reads), or in
// a long computation before its next message (GetTrace's replay). For those
// moments a StreamWatchdog, one thread for the whole server, runs the checks
// that fall due and, when one fails, cancels the call (the client then sees
// CANCELLED: a blocked write cannot carry another status).
#ifndef EVO_SERVER_SERVICE_STREAM_RECHECK_H_
#define EVO_SERVER_SERVICE_STREAM_RECHECK_H_

#include <algorithm>
#include <functional>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "server/service/auth.h"

namespace evo::service {

// How often a stream re-checks: so that a stream that waits at most until the
// next check (UntilDue), or a blocked one that the watchdog checks within
// kStreamWatchdogTick of the due time and cancels kStreamCancelGrace later,
// ends within a second of the loss.
inline constexpr absl::Duration kStreamRecheckInterval =
    absl::Milliseconds(700);
inline constexpr absl::Duration kStreamWatchdogTick = absl::Milliseconds(100);
// A loss the watchdog finds is left this long to the stream itself (a slow
// reader's write soon returns, and the stream then ends with the loss's own
// status); only a stream still blocked after it is cancelled.
inline constexpr absl::Duration kStreamCancelGrace = absl::Milliseconds(100);

class StreamWatchdog;

// One open stream's re-checks. Due() and UntilDue() are for the stream's own
// thread; Blocking() marks the spans in which the watchdog may check (and
// cancel) on its behalf. Thread-safe against the watchdog. Movable, not
// copyable.
class StreamRecheck {
 public:
  // Authenticates the call again (against the store, as at its start).
  using Authenticator = std::function<absl::StatusOr<Caller>()>;
  // The access check the RPC made at its start, for the caller found now.
  using AccessCheck = std::function<absl::Status(const Caller&)>;
  // Cancels the call (grpc::ServerContext::TryCancel): safe from any thread.
  using Canceller = std::function<void()>;

  // The first check is due one interval from now: the RPC has just made it.
  // With a `watchdog` (not owned; it must outlive this object), blocked spans
  // are checked by it and a failed check calls `cancel`.
  StreamRecheck(Authenticator authenticate, AccessCheck access,
                StreamWatchdog* watchdog = nullptr,
                Canceller cancel = nullptr);
  ~StreamRecheck();
  StreamRecheck(StreamRecheck&& other) noexcept;
  StreamRecheck& operator=(StreamRecheck&&) = delete;
  StreamRecheck(const StreamRecheck&) = delete;
  StreamRecheck& operator=(const StreamRecheck&) = delete;

  // OK while the caller may go on; otherwise the status a new call would get
  // (UNAUTHENTICATED, NOT_FOUND, PERMISSION_DENIED), and from then on always
  // that. Asks the store only when a check is due, so that a stream may call
  // it at every message: otherwise it costs one clock read.
  absl::Status Due();

  // How long a stream may wait before it must call Due() again.
  absl::Duration UntilDue() const;

  // While the returned object lives, the stream may block: the watchdog runs
  // the checks that fall due meanwhile and cancels the call if one fails.
  class BlockingSpan {
   public:
    explicit BlockingSpan(StreamRecheck* recheck);
    ~BlockingSpan();
    BlockingSpan(const BlockingSpan&) = delete;
    BlockingSpan& operator=(const BlockingSpan&) = delete;

   private:
    StreamRecheck* const recheck_;
  };
  BlockingSpan Blocking() { return BlockingSpan(this); }

  // writer->Write(message) inside a blocking span: false when the write
  // failed (the client went away, or the watchdog cancelled the call).
  template <typename Writer, typename Message>
  bool Write(Writer* writer, const Message& message) {
    BlockingSpan span(this);
    return writer->Write(message);
  }

  // The state the stream and the watchdog share.
  struct Shared {
    Authenticator authenticate;
    AccessCheck access;
    Canceller cancel;
    absl::Mutex mu;
    absl::Time next ABSL_GUARDED_BY(mu);
    absl::Status lost ABSL_GUARDED_BY(mu);  // the first failed check's status
    int blocking ABSL_GUARDED_BY(mu) = 0;   // open BlockingSpans
    bool open ABSL_GUARDED_BY(mu) = true;   // false once the stream is done
    bool cancelled ABSL_GUARDED_BY(mu) = false;
    // When a check failed, and whether Due() has told the stream since.
    absl::Time lost_at ABSL_GUARDED_BY(mu);
    bool told ABSL_GUARDED_BY(mu) = false;

    // Runs a check if one is due at `now` (mu held).
    void CheckIfDue(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu);
  };

 private:
  std::shared_ptr<Shared> shared_;
  StreamWatchdog* watchdog_;
};

// The thread that checks blocked streams, every kStreamWatchdogTick (or
// `tick`). Thread-safe.
class StreamWatchdog {
 public:
  explicit StreamWatchdog(absl::Duration tick = kStreamWatchdogTick);
  ~StreamWatchdog();  // stops and joins the thread
  StreamWatchdog(const StreamWatchdog&) = delete;
  StreamWatchdog& operator=(const StreamWatchdog&) = delete;

  // Streams currently registered (for tests).
  int size() const;

 private:
  friend class StreamRecheck;
  void Add(std::shared_ptr<StreamRecheck::Shared> stream);
  void Remove(const StreamRecheck::Shared* stream);
  void Run();
  // One pass: checks the blocked streams whose check is due; cancels those
  // still blocked kStreamCancelGrace after a failed check that Due() has not
  // reported.
  void Visit(absl::Time now);

  const absl::Duration tick_;
  mutable absl::Mutex mu_;
  std::vector<std::shared_ptr<StreamRecheck::Shared>> streams_
      ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_STREAM_RECHECK_H_

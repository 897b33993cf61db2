// Admission and CPU share for the direct evaluations of the remote API
// (Evaluate, BatchEvaluate), which run on the calling thread rather than in
// the engine's worker pool:
//   * each user may have at most max_per_user evaluations running at once,
//     and at most max_trace_bytes_per_user bytes of motion traces being made
//     and sent; past either, RESOURCE_EXHAUSTED naming the evod flag;
//   * a user's first running evaluation keeps the calling thread's priority;
//     every further one it runs at the same time runs on a thread of its own
//     in the bulk class, and so do all of a user's evaluations for
//     `flood_memory` after one of its calls was refused. The bulk class is
//     Linux's SCHED_IDLE (or nice `bulk_nice` where that is refused): it
//     takes only CPU that no other thread wants, below even the engine's
//     workers at nice 10. With the pause point every evaluation yields at
//     (YieldingEvaluationOptions), a woken thread gets the core within a
//     fraction of a millisecond. So one user's flood shares the CPU below
//     anyone's single call, slows no one's population work, and another
//     user's small request is served at once instead of queueing behind it
//     (fairness_bench measures both);
//   * a refusal is answered only after a delay (the caller sleeps it, using
//     no CPU): `refusal_delay`, doubled for each further refusal of the same
//     user within `flood_memory` of its last one, up to `max_refusal_delay`.
//     So a client that resends at once cannot turn refusals into a load of
//     their own: 64 flooding threads cost about 64 refused calls a second,
//     not 640.
//
// Thread-safe. A Ticket must not outlive its gate.
#ifndef EVO_SERVER_SERVICE_EVALUATION_GATE_H_
#define EVO_SERVER_SERVICE_EVALUATION_GATE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "absl/functional/function_ref.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace evo::service {

struct EvaluationGateOptions {
  int max_per_user = 8;                          // evod --max-evaluations-per-user
  int64_t max_trace_bytes_per_user = 256 << 20;  // evod --max-trace-mb-per-user
  bool bulk_sched_idle = true;  // false: the bulk class is nice bulk_nice
  int bulk_nice = 19;
  absl::Duration flood_memory = absl::Seconds(1);
  absl::Duration refusal_delay = absl::Milliseconds(100);
  absl::Duration max_refusal_delay = absl::Seconds(1);
  // false (evod evaluator, whose one caller is the fleet): no priority
  // classes, so Run does all work inline on the calling thread (a long-lived
  // gRPC thread with its memory warm, not a fresh one per call). The limits
  // and refusals stay.
  bool share_by_user = true;
};

class EvaluationGate {
 public:
  explicit EvaluationGate(EvaluationGateOptions options) : options_(options) {}
  EvaluationGate(const EvaluationGate&) = delete;
  EvaluationGate& operator=(const EvaluationGate&) = delete;

  // One admitted evaluation; counts against its user until destroyed.
  class Ticket {
   public:
    Ticket(Ticket&& other) noexcept;
    Ticket& operator=(Ticket&&) = delete;
    ~Ticket();
    // Whether it is its user's only running evaluation (so runs unniced).
    bool first() const { return first_; }

   private:
    friend class EvaluationGate;
    Ticket(EvaluationGate* gate, std::string user, int64_t bytes, bool first)
        : gate_(gate), user_(std::move(user)), bytes_(bytes), first_(first) {}
    EvaluationGate* gate_;
    std::string user_;
    int64_t bytes_;
    bool first_;
  };

  // Admits an evaluation of `user` ("" : the anonymous user of single-user
  // mode) that makes `trace_bytes` bytes of trace (0 without one), or
  // RESOURCE_EXHAUSTED: "user alice has 8 evaluations running; the limit is 8
  // (evod --max-evaluations-per-user)" or "... of traces ...", after
  // sleeping the refusal delay (see above).
  absl::StatusOr<Ticket> Admit(const std::string& user, int64_t trace_bytes);

  // A further evaluation of `user` (no trace) where one is already admitted,
  // for a batch that could use another thread: a ticket when the user is
  // below max_per_user, else nothing, with no refusal recorded and no delay
  // (the batch then runs on the threads it has).
  std::optional<Ticket> AdmitSpare(const std::string& user);

  // Runs `work` (which must not throw). Without options.share_by_user: inline.
  // Otherwise a `quick` one (a few milliseconds)
  // of a first ticket inline; any other on a new thread, joined before
  // returning, at the caller's priority for a first ticket and in the bulk
  // class otherwise. A refusal moves the user's running threads to the bulk
  // class too, so a flood's first long call keeps no head start. A fresh
  // thread each time: lowering a thread's priority needs no privilege,
  // raising it back would, so a pooled gRPC thread is never lowered. A bulk
  // thread takes no lock of the gate's (the caller registers and forgets
  // it), so it cannot hold one while it waits for CPU.
  void Run(const Ticket& ticket, bool quick, absl::FunctionRef<void()> work);

 private:
  struct Load {
    int running = 0;
    int64_t trace_bytes = 0;
    absl::Time refused_at = absl::InfinitePast();
    absl::Duration refusal_delay;  // the last refusal's delay
    std::set<int> threads;  // Linux thread ids of its running evaluations
  };
  void Release(const std::string& user, int64_t bytes);
  // Moves Linux thread `tid` to the bulk class.
  void MakeBulk(int tid) const;

  const EvaluationGateOptions options_;
  absl::Mutex mu_;
  std::map<std::string, Load> loads_ ABSL_GUARDED_BY(mu_);
};

// Bytes an evaluation's trace takes while it is made and sent: the
// simulation's frames and their protobuf copy, for a figure of `nodes` nodes
// in `dims` dimensions, `frames` frames.
int64_t TraceBytes(int64_t frames, int nodes, int dims);

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_EVALUATION_GATE_H_

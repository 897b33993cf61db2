#include "server/service/evaluation_gate.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <thread>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace evo::service {
namespace {

std::string UserName(const std::string& user) {
  return user.empty() ? "\"\" (no authentication)" : user;
}

}  // namespace

EvaluationGate::Ticket::Ticket(Ticket&& other) noexcept
    : gate_(std::exchange(other.gate_, nullptr)),
      user_(std::move(other.user_)),
      bytes_(other.bytes_),
      first_(other.first_) {}

EvaluationGate::Ticket::~Ticket() {
  if (gate_ != nullptr) gate_->Release(user_, bytes_);
}

std::optional<EvaluationGate::Ticket> EvaluationGate::AdmitSpare(
    const std::string& user) {
  absl::MutexLock lock(&mu_);
  Load& load = loads_[user];
  if (load.running >= options_.max_per_user) return std::nullopt;
  ++load.running;
  return Ticket(this, user, 0, false);
}

absl::StatusOr<EvaluationGate::Ticket> EvaluationGate::Admit(
    const std::string& user, int64_t trace_bytes) {
  absl::Status refused;
  absl::Duration delay;
  {
    absl::MutexLock lock(&mu_);
    Load& load = loads_[user];
    const absl::Time now = absl::Now();
    if (load.running >= options_.max_per_user) {
      refused = absl::ResourceExhaustedError(absl::StrCat(
          "user ", UserName(user), " has ", load.running,
          " evaluations running; the limit is ", options_.max_per_user,
          " (evod --max-evaluations-per-user)"));
    } else if (load.trace_bytes + trace_bytes >
               options_.max_trace_bytes_per_user) {
      const auto mib = [](int64_t bytes) {
        return absl::StrFormat("%.1f MiB",
                               static_cast<double>(bytes) / (1 << 20));
      };
      refused = absl::ResourceExhaustedError(absl::StrCat(
          "user ", UserName(user), " has ", mib(load.trace_bytes),
          " of traces in the making and this request makes ", mib(trace_bytes),
          "; the limit is ", mib(options_.max_trace_bytes_per_user),
          " (evod --max-trace-mb-per-user; a lower frame_rate or a shorter "
          "duration makes less)"));
    }
    if (refused.ok()) {
      const bool first =
          load.running == 0 && now - load.refused_at >= options_.flood_memory;
      ++load.running;
      load.trace_bytes += trace_bytes;
      return Ticket(this, user, trace_bytes, first);
    }
    // A refusal soon after the last one is part of a flood: wait longer.
    delay = now - load.refused_at < options_.flood_memory
                ? std::min(load.refusal_delay * 2, options_.max_refusal_delay)
                : options_.refusal_delay;
    load.refusal_delay = delay;
    load.refused_at = now;
    for (const int tid : load.threads) MakeBulk(tid);
  }
  absl::SleepFor(delay);  // outside the lock
  return refused;
}

void EvaluationGate::Release(const std::string& user, int64_t bytes) {
  absl::MutexLock lock(&mu_);
  auto it = loads_.find(user);
  if (it == loads_.end()) return;
  --it->second.running;
  it->second.trace_bytes -= bytes;
  // An idle user is forgotten, unless a refusal is still remembered.
  if (it->second.running <= 0 &&
      absl::Now() - it->second.refused_at >= options_.flood_memory) {
    loads_.erase(it);
  }
}

void EvaluationGate::MakeBulk(int tid) const {
  if (options_.bulk_sched_idle) {
    const sched_param idle{};
    if (sched_setscheduler(static_cast<pid_t>(tid), SCHED_IDLE, &idle) == 0) {
      return;
    }
  }
  setpriority(PRIO_PROCESS, static_cast<id_t>(tid), options_.bulk_nice);
}

void EvaluationGate::Run(const Ticket& ticket, bool quick,
                         absl::FunctionRef<void()> work) {
  if (!options_.share_by_user || (quick && ticket.first())) {
    work();
    return;
  }
  const std::string& user = ticket.user_;
  int tid = 0;  // the evaluation thread's, once registered (under mu_)
  std::thread evaluation([&] {
    bool bulk;
    {
      // Still at the caller's priority: the lock is never held in bulk.
      absl::MutexLock lock(&mu_);
      tid = static_cast<int>(syscall(SYS_gettid));
      Load& load = loads_[user];
      load.threads.insert(tid);
      // Under the lock: a refusal either sees this thread or is seen here.
      bulk = !ticket.first() ||
             absl::Now() - load.refused_at < options_.flood_memory;
    }
    if (bulk) MakeBulk(tid);
    work();
  });
  evaluation.join();
  // Forgotten by the caller, so that the bulk thread never waits for mu_. A
  // refusal in between can only lower a thread that has already ended.
  absl::MutexLock lock(&mu_);
  auto it = loads_.find(user);
  if (it != loads_.end()) it->second.threads.erase(tid);
}

int64_t TraceBytes(int64_t frames, int nodes, int dims) {
  // Per frame: a time and (nodes + 1) points (the centre of mass too), once in
  // the simulation's trace and once in the response message.
  const int64_t per_frame = 8 * (1 + static_cast<int64_t>(nodes + 1) * dims);
  return 2 * frames * per_frame;
}

}  // namespace evo::service

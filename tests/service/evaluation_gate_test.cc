// The direct evaluations' admission and priority (evaluation_gate.h).
#include "server/service/evaluation_gate.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <optional>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

int ThreadNice() {
  return getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
}

TEST(EvaluationGateTest, EachUserHasItsOwnLimitOfRunningEvaluations) {
  EvaluationGate gate({.max_per_user = 2});
  absl::StatusOr<EvaluationGate::Ticket> a1 = gate.Admit("alice", 0);
  absl::StatusOr<EvaluationGate::Ticket> a2 = gate.Admit("alice", 0);
  ASSERT_TRUE(a1.ok() && a2.ok());
  EXPECT_TRUE(a1->first());
  EXPECT_FALSE(a2->first());
  const absl::Status third = gate.Admit("alice", 0).status();
  EXPECT_EQ(third.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(third.message(),
            "user alice has 2 evaluations running; the limit is 2 (evod "
            "--max-evaluations-per-user)");
  EXPECT_TRUE(gate.Admit("bob", 0).ok());  // bob's count is his own
  a1 = absl::CancelledError();              // releases one of alice's
  EXPECT_TRUE(gate.Admit("alice", 0).ok());
}

// A spare ticket (a batch's further thread) is had only below the limit, and
// not having one is no refusal: the user's next Admit is not delayed and its
// first place is kept.
TEST(EvaluationGateTest, SpareTicketsStayWithinTheLimitAndRefuseNothing) {
  EvaluationGate gate({.max_per_user = 2,
                       .refusal_delay = absl::Seconds(5),
                       .max_refusal_delay = absl::Seconds(5)});
  absl::StatusOr<EvaluationGate::Ticket> first = gate.Admit("alice", 0);
  ASSERT_TRUE(first.ok());
  std::optional<EvaluationGate::Ticket> spare = gate.AdmitSpare("alice");
  ASSERT_TRUE(spare.has_value());
  EXPECT_FALSE(spare->first());
  EXPECT_FALSE(gate.AdmitSpare("alice").has_value());  // at the limit
  EXPECT_TRUE(gate.AdmitSpare("bob").has_value());     // bob's own count
  spare.reset();
  first = absl::CancelledError();
  const absl::Time start = absl::Now();
  absl::StatusOr<EvaluationGate::Ticket> again = gate.Admit("alice", 0);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->first());  // no refusal was recorded
  EXPECT_LT(absl::Now() - start, absl::Seconds(1));
}

TEST(EvaluationGateTest, TraceBytesAreBoundedPerUser) {
  EvaluationGate gate({.max_per_user = 8, .max_trace_bytes_per_user = 3 << 20});
  absl::StatusOr<EvaluationGate::Ticket> big = gate.Admit("alice", 2 << 20);
  ASSERT_TRUE(big.ok());
  const absl::Status more = gate.Admit("alice", 2 << 20).status();
  EXPECT_EQ(more.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(more.message(),
            "user alice has 2.0 MiB of traces in the making and this request "
            "makes 2.0 MiB; the limit is 3.0 MiB (evod --max-trace-mb-per-user; "
            "a lower frame_rate or a shorter duration makes less)");
  EXPECT_TRUE(gate.Admit("alice", 1 << 20).ok());
  EXPECT_TRUE(gate.Admit("bob", 3 << 20).ok());
  big = absl::CancelledError();
  EXPECT_TRUE(gate.Admit("alice", 2 << 20).ok());
}

// Concurrent admissions: exactly max_per_user of them hold a ticket at once.
TEST(EvaluationGateTest, ConcurrentAdmissionsNeverExceedTheLimit) {
  EvaluationGate gate({.max_per_user = 8});
  absl::Mutex mu;
  std::vector<EvaluationGate::Ticket> held;
  std::atomic<int> refused{0};
  std::atomic<bool> go{false};
  std::vector<std::thread> threads;
  for (int t = 0; t < 32; ++t) {
    threads.emplace_back([&] {
      while (!go) std::this_thread::yield();
      absl::StatusOr<EvaluationGate::Ticket> ticket = gate.Admit("alice", 0);
      if (!ticket.ok()) {
        ++refused;
        return;
      }
      absl::MutexLock lock(&mu);
      held.push_back(*std::move(ticket));
    });
  }
  go = true;
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(held.size(), 8u);
  EXPECT_EQ(refused.load(), 24);
}

// A user's first evaluation runs at the caller's priority; a second one at
// the same time runs in the bulk class (SCHED_IDLE), on a thread of its own.
TEST(EvaluationGateTest, ConcurrentEvaluationsOfOneUserRunInTheIdleClass) {
  EvaluationGate gate({.max_per_user = 4});
  absl::StatusOr<EvaluationGate::Ticket> first = gate.Admit("alice", 0);
  absl::StatusOr<EvaluationGate::Ticket> second = gate.Admit("alice", 0);
  ASSERT_TRUE(first.ok() && second.ok());
  int first_policy = -1, long_first_policy = -1, second_policy = -1;
  gate.Run(*first, /*quick=*/true, [&] { first_policy = sched_getscheduler(0); });
  gate.Run(*first, /*quick=*/false,
           [&] { long_first_policy = sched_getscheduler(0); });
  gate.Run(*second, /*quick=*/true,
           [&] { second_policy = sched_getscheduler(0); });
  EXPECT_EQ(first_policy, SCHED_OTHER);
  EXPECT_EQ(long_first_policy, SCHED_OTHER);
  EXPECT_EQ(second_policy, SCHED_IDLE);
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);  // the caller is untouched
}

// Without share_by_user (evod evaluator) every evaluation runs inline on the
// caller's thread at its priority, however many a user has at once; the
// limit still holds.
TEST(EvaluationGateTest, WithoutSharingEverythingRunsInlineAtTheCallersPlace) {
  EvaluationGate gate({.max_per_user = 2, .share_by_user = false});
  absl::StatusOr<EvaluationGate::Ticket> first = gate.Admit("fleet", 0);
  absl::StatusOr<EvaluationGate::Ticket> second = gate.Admit("fleet", 0);
  ASSERT_TRUE(first.ok() && second.ok());
  const std::thread::id caller = std::this_thread::get_id();
  int ran_inline = 0;
  for (const EvaluationGate::Ticket* ticket : {&*first, &*second}) {
    for (bool quick : {true, false}) {
      gate.Run(*ticket, quick, [&] {
        ran_inline += std::this_thread::get_id() == caller &&
                      sched_getscheduler(0) == SCHED_OTHER;
      });
    }
  }
  EXPECT_EQ(ran_inline, 4);
  EXPECT_EQ(gate.Admit("fleet", 0).status().code(),
            absl::StatusCode::kResourceExhausted);
}

// Without SCHED_IDLE the bulk class is a nice value.
TEST(EvaluationGateTest, ConcurrentEvaluationsOfOneUserRunNiced) {
  EvaluationGate gate(
      {.max_per_user = 4, .bulk_sched_idle = false, .bulk_nice = 10});
  const int base = ThreadNice();
  absl::StatusOr<EvaluationGate::Ticket> first = gate.Admit("alice", 0);
  absl::StatusOr<EvaluationGate::Ticket> second = gate.Admit("alice", 0);
  ASSERT_TRUE(first.ok() && second.ok());
  int first_nice = -100, second_nice = -100;
  int long_first_nice = -100;
  bool inline_quick = false;
  const std::thread::id caller = std::this_thread::get_id();
  gate.Run(*first, /*quick=*/true, [&] {
    first_nice = ThreadNice();
    inline_quick = std::this_thread::get_id() == caller;
  });
  gate.Run(*first, /*quick=*/false, [&] { long_first_nice = ThreadNice(); });
  gate.Run(*second, /*quick=*/true, [&] { second_nice = ThreadNice(); });
  EXPECT_EQ(first_nice, base);
  EXPECT_TRUE(inline_quick);
  EXPECT_EQ(long_first_nice, base);
  EXPECT_EQ(second_nice, std::min(19, base + 10));
  EXPECT_EQ(ThreadNice(), base);  // the caller's thread is untouched
}

// A user whose calls were refused floods: for a while even its lone
// evaluation runs niced, and refusals are answered late.
TEST(EvaluationGateTest, AFloodingUserLosesItsFirstPlace) {
  EvaluationGate gate({.max_per_user = 1,
                       .flood_memory = absl::Milliseconds(300),
                       .refusal_delay = absl::Milliseconds(50)});
  absl::StatusOr<EvaluationGate::Ticket> running = gate.Admit("alice", 0);
  ASSERT_TRUE(running.ok());
  EXPECT_TRUE(running->first());
  const absl::Time asked = absl::Now();
  EXPECT_FALSE(gate.Admit("alice", 0).ok());
  EXPECT_GE(absl::Now() - asked, absl::Milliseconds(50));
  running = absl::CancelledError();
  absl::StatusOr<EvaluationGate::Ticket> lone = gate.Admit("alice", 0);
  ASSERT_TRUE(lone.ok());
  EXPECT_FALSE(lone->first());
  EXPECT_TRUE(gate.Admit("bob", 0)->first());  // bob is not flooding
  lone = absl::CancelledError();
  absl::SleepFor(absl::Milliseconds(350));
  EXPECT_TRUE(gate.Admit("alice", 0)->first());
}

// Refusals in a row wait longer each time, up to the cap; after a pause
// the delay starts again from the first.
TEST(EvaluationGateTest, RefusalsInARowWaitLonger) {
  EvaluationGate gate({.max_per_user = 1,
                       .flood_memory = absl::Milliseconds(400),
                       .refusal_delay = absl::Milliseconds(20),
                       .max_refusal_delay = absl::Milliseconds(60)});
  absl::StatusOr<EvaluationGate::Ticket> running = gate.Admit("alice", 0);
  ASSERT_TRUE(running.ok());
  const auto refusal_ms = [&] {
    const absl::Time asked = absl::Now();
    EXPECT_FALSE(gate.Admit("alice", 0).ok());
    return absl::ToDoubleMilliseconds(absl::Now() - asked);
  };
  const double first = refusal_ms(), second = refusal_ms(),
               third = refusal_ms(), fourth = refusal_ms();
  EXPECT_GE(first, 20);
  EXPECT_LT(first, 40);
  EXPECT_GE(second, 40);
  EXPECT_GE(third, 60);
  EXPECT_GE(fourth, 60);
  EXPECT_LT(fourth, 120);  // capped (a loose bound: the sleep may overrun)
  absl::SleepFor(absl::Milliseconds(450));
  const double after_pause = refusal_ms();
  EXPECT_GE(after_pause, 20);
  EXPECT_LT(after_pause, 40);
}

TEST(EvaluationGateTest, TraceBytesCountEveryPointTwice) {
  // 2 frames of a 3-node 2D figure: (1 + 4 points * 2) doubles a frame.
  EXPECT_EQ(TraceBytes(2, 3, 2), 2 * 2 * 8 * (1 + 4 * 2));
}

}  // namespace
}  // namespace evo::service

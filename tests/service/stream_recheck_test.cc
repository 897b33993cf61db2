// StreamRecheck and StreamWatchdog with a stand-in authenticator: checks run
// only when due, a blocked stream that loses access is cancelled by the
// watchdog, a stream that is not blocked is left to end itself, and a stream
// that has ended is never touched again.
#include "server/service/stream_recheck.h"

#include <atomic>

#include "absl/synchronization/notification.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

// An authenticator whose caller loses access once `revoked` is set.
struct Token {
  std::atomic<bool> revoked{false};
  std::atomic<int> checks{0};

  StreamRecheck::Authenticator Authenticator() {
    return [this]() -> absl::StatusOr<Caller> {
      ++checks;
      if (revoked) return absl::UnauthenticatedError("revoked");
      return Caller{.user = "alice"};
    };
  }
};

StreamRecheck::AccessCheck Anyone() {
  return [](const Caller&) { return absl::OkStatus(); };
}

// Long enough for a check to fall due and the watchdog to see it.
const absl::Duration kPastDue =
    kStreamRecheckInterval + absl::Milliseconds(300);

TEST(StreamRecheckTest, AsksOnlyWhenACheckIsDue) {
  Token token;
  StreamRecheck recheck(token.Authenticator(), Anyone());
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(recheck.Due().ok());
  EXPECT_EQ(token.checks, 0);
  EXPECT_GT(recheck.UntilDue(), absl::ZeroDuration());
  absl::SleepFor(kStreamRecheckInterval);
  EXPECT_TRUE(recheck.Due().ok());
  EXPECT_EQ(token.checks, 1);
}

TEST(StreamRecheckTest, ALostAccessStaysLost) {
  Token token;
  StreamRecheck recheck(token.Authenticator(), Anyone());
  token.revoked = true;
  absl::SleepFor(kStreamRecheckInterval);
  EXPECT_TRUE(absl::IsUnauthenticated(recheck.Due()));
  token.revoked = false;
  absl::SleepFor(kStreamRecheckInterval);
  EXPECT_TRUE(absl::IsUnauthenticated(recheck.Due()));
  EXPECT_EQ(token.checks, 1);
}

TEST(StreamRecheckTest, TheWatchdogCancelsABlockedStreamThatLostAccess) {
  StreamWatchdog watchdog(absl::Milliseconds(10));
  Token token;
  absl::Notification cancelled;
  StreamRecheck recheck(token.Authenticator(), Anyone(), &watchdog,
                        [&] { cancelled.Notify(); });
  StreamRecheck::BlockingSpan blocked(&recheck);
  const absl::Time lost = absl::Now();
  token.revoked = true;
  ASSERT_TRUE(cancelled.WaitForNotificationWithTimeout(absl::Seconds(10)));
  const absl::Duration after = absl::Now() - lost;
  EXPECT_GE(after, kStreamRecheckInterval);  // not before a check was due
  std::printf("cancelled %s after the loss\n",
              absl::FormatDuration(after).c_str());
  EXPECT_TRUE(absl::IsUnauthenticated(recheck.Due()));
}

TEST(StreamRecheckTest, TheWatchdogChecksABlockedStreamThatKeepsAccess) {
  StreamWatchdog watchdog(absl::Milliseconds(10));
  Token token;
  std::atomic<bool> cancelled{false};
  StreamRecheck recheck(token.Authenticator(), Anyone(), &watchdog,
                        [&] { cancelled = true; });
  {
    StreamRecheck::BlockingSpan blocked(&recheck);
    // Two intervals: at least one check falls due with time to spare.
    absl::SleepFor(2 * kStreamRecheckInterval + absl::Milliseconds(300));
  }
  EXPECT_GE(token.checks, 1);
  EXPECT_FALSE(cancelled);
  EXPECT_TRUE(recheck.Due().ok());
}

TEST(StreamRecheckTest, TheWatchdogLeavesAStreamThatIsNotBlocked) {
  StreamWatchdog watchdog(absl::Milliseconds(10));
  Token token;
  std::atomic<bool> cancelled{false};
  StreamRecheck recheck(token.Authenticator(), Anyone(), &watchdog,
                        [&] { cancelled = true; });
  token.revoked = true;
  absl::SleepFor(kPastDue);
  EXPECT_FALSE(cancelled);
  EXPECT_EQ(token.checks, 0);
  // The stream itself finds the loss, with its status.
  EXPECT_TRUE(absl::IsUnauthenticated(recheck.Due()));
}

TEST(StreamRecheckTest, AnEndedStreamIsForgottenAndNeverCancelled) {
  StreamWatchdog watchdog(absl::Milliseconds(10));
  Token token;
  std::atomic<bool> cancelled{false};
  {
    StreamRecheck first(token.Authenticator(), Anyone(), &watchdog,
                        [&] { cancelled = true; });
    StreamRecheck moved(std::move(first));  // one registration, moved along
    EXPECT_EQ(watchdog.size(), 1);
  }
  EXPECT_EQ(watchdog.size(), 0);
  token.revoked = true;
  absl::SleepFor(kPastDue);
  EXPECT_FALSE(cancelled);
  EXPECT_EQ(token.checks, 0);
}

}  // namespace
}  // namespace evo::service

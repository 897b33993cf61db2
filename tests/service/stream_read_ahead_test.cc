// StreamReadAhead over a stand-in stream (a queue of messages the test feeds,
// which blocks in Read as a gRPC stream does until a message, the end or a
// cancellation comes): requests come out in order, in groups of what has
// arrived, at most `capacity` are read ahead, a failed re-check ends the
// reading with its status, and Stop cancels a read the client leaves open.
#include "server/service/stream_read_ahead.h"

#include <atomic>
#include <deque>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "server/service/stream_recheck.h"

namespace evo::service {
namespace {

// The reading side of a bidirectional stream: Read blocks until a message is
// fed, the stream is closed, or it is cancelled.
class FakeStream {
 public:
  bool Read(int* message) {
    absl::MutexLock lock(&mu_);
    ++reads_;
    mu_.Await(absl::Condition(this, &FakeStream::ReadableLocked));
    if (cancelled_ || messages_.empty()) return false;
    *message = messages_.front();
    messages_.pop_front();
    return true;
  }
  void Feed(int message) {
    absl::MutexLock lock(&mu_);
    messages_.push_back(message);
  }
  void Close() {
    absl::MutexLock lock(&mu_);
    closed_ = true;
  }
  void Cancel() {
    absl::MutexLock lock(&mu_);
    cancelled_ = true;
  }
  int Reads() {
    absl::MutexLock lock(&mu_);
    return reads_;
  }

 private:
  bool ReadableLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !messages_.empty() || closed_ || cancelled_;
  }
  absl::Mutex mu_;
  std::deque<int> messages_ ABSL_GUARDED_BY(mu_);
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  int reads_ ABSL_GUARDED_BY(mu_) = 0;
};

// Waits (up to 10 s) until the reader has called Read `reads` times.
bool AwaitReads(FakeStream* stream, int reads) {
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (stream->Reads() < reads) {
    if (absl::Now() > deadline) return false;
    absl::SleepFor(absl::Milliseconds(1));
  }
  return true;
}

StreamRecheck AlwaysAllowed() {
  return StreamRecheck([] { return absl::StatusOr<Caller>(Caller{}); },
                       [](const Caller&) { return absl::OkStatus(); });
}

TEST(StreamReadAheadTest, TakesWhatHasArrivedInOrderThenEnds) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  for (int i = 0; i < 5; ++i) stream.Feed(i);
  StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 64,
                                          [&] { stream.Cancel(); });
  // The sixth Read: the fifth message is queued.
  ASSERT_TRUE(AwaitReads(&stream, 6));
  std::vector<int> taken;
  ASSERT_TRUE(reader.Take(3, &taken));
  EXPECT_EQ(taken, (std::vector<int>{0, 1, 2}));
  ASSERT_TRUE(reader.Take(10, &taken));
  EXPECT_EQ(taken, (std::vector<int>{3, 4}));
  stream.Feed(5);
  ASSERT_TRUE(reader.Take(10, &taken));  // blocks until it arrives
  EXPECT_EQ(taken, (std::vector<int>{5}));
  stream.Close();
  EXPECT_FALSE(reader.Take(10, &taken));
  EXPECT_TRUE(taken.empty());
  EXPECT_TRUE(reader.status().ok());
}

TEST(StreamReadAheadTest, ReadsAtMostCapacityAhead) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  for (int i = 0; i < 10; ++i) stream.Feed(i);
  StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 4,
                                          [&] { stream.Cancel(); });
  ASSERT_TRUE(AwaitReads(&stream, 4));
  absl::SleepFor(absl::Milliseconds(50));
  EXPECT_EQ(stream.Reads(), 4);  // then it waits for room
  std::vector<int> taken;
  ASSERT_TRUE(reader.Take(2, &taken));
  EXPECT_EQ(taken, (std::vector<int>{0, 1}));
  ASSERT_TRUE(AwaitReads(&stream, 6));
  absl::SleepFor(absl::Milliseconds(50));
  EXPECT_EQ(stream.Reads(), 6);
  stream.Close();
  int next = 2;
  while (reader.Take(3, &taken)) {
    for (int m : taken) EXPECT_EQ(m, next++);
  }
  EXPECT_EQ(next, 10);
}

// With a weight (BatchEvaluate counts the genomes a message carries), the
// capacity and Take's `most` count weight, not messages: a message that
// weighs more than what is left waits for the next Take, and one heavier than
// `most` is taken alone.
TEST(StreamReadAheadTest, AWeightCountsForCapacityAndTake) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  // Message m weighs m (0 weighs 1, as every message weighs at least 1).
  for (int m : {3, 2, 5, 0, 9, 1}) stream.Feed(m);
  StreamReadAhead<int, FakeStream> reader(
      &stream, &recheck, 10, [&] { stream.Cancel(); },
      [](const int& m) { return static_cast<size_t>(m); });
  // 3 + 2 + 5 = 10 fills the capacity: three reads, then it waits.
  ASSERT_TRUE(AwaitReads(&stream, 3));
  absl::SleepFor(absl::Milliseconds(50));
  EXPECT_EQ(stream.Reads(), 3);
  std::vector<int> taken;
  ASSERT_TRUE(reader.Take(6, &taken));
  EXPECT_EQ(taken, (std::vector<int>{3, 2}));  // 5 more would make 10 > 6
  // Room for 0 and 9 (5 + 1 + 9 = 15), then none.
  ASSERT_TRUE(AwaitReads(&stream, 5));
  absl::SleepFor(absl::Milliseconds(50));
  EXPECT_EQ(stream.Reads(), 5);
  ASSERT_TRUE(reader.Take(6, &taken));
  EXPECT_EQ(taken, (std::vector<int>{5, 0}));
  ASSERT_TRUE(AwaitReads(&stream, 6));  // 9 queued: room again
  ASSERT_TRUE(reader.Take(6, &taken));
  EXPECT_EQ(taken, (std::vector<int>{9}));  // heavier than 6: alone
  stream.Close();
  ASSERT_TRUE(reader.Take(6, &taken));
  EXPECT_EQ(taken, (std::vector<int>{1}));
  EXPECT_FALSE(reader.Take(6, &taken));
}

// With a linger, a Take that finds part of a batch waits for the rest: until
// `most` have come, the client half-closes, or the linger passes.
TEST(StreamReadAheadTest, ALingerWaitsForTheRestOfABatch) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 64,
                                          [&] { stream.Cancel(); });
  const absl::Duration linger = absl::Seconds(10);
  std::vector<int> taken;
  // Full: 4 of at most 4, the fourth coming 50 ms after the first.
  stream.Feed(0);
  std::thread feeder([&] {
    absl::SleepFor(absl::Milliseconds(50));
    for (int i = 1; i < 6; ++i) stream.Feed(i);
  });
  ASSERT_TRUE(reader.Take(4, &taken, linger));
  EXPECT_EQ(taken, (std::vector<int>{0, 1, 2, 3}));
  feeder.join();
  // Ended: two left, then the half-close, well within the linger.
  ASSERT_TRUE(AwaitReads(&stream, 7));
  std::thread closer([&] {
    absl::SleepFor(absl::Milliseconds(50));
    stream.Close();
  });
  const absl::Time start = absl::Now();
  ASSERT_TRUE(reader.Take(4, &taken, linger));
  EXPECT_EQ(taken, (std::vector<int>{4, 5}));
  EXPECT_LT(absl::Now() - start, absl::Seconds(5));
  closer.join();
  EXPECT_FALSE(reader.Take(4, &taken, linger));
}

TEST(StreamReadAheadTest, ALingerEndsWhenItPassesWithWhatHasCome) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 64,
                                          [&] { stream.Cancel(); });
  stream.Feed(7);
  std::vector<int> taken;
  const absl::Time start = absl::Now();
  ASSERT_TRUE(reader.Take(4, &taken, absl::Milliseconds(100)));
  EXPECT_EQ(taken, (std::vector<int>{7}));
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(100));
  // Without one, a Take returns what is there at once.
  stream.Feed(8);
  ASSERT_TRUE(AwaitReads(&stream, 3));
  ASSERT_TRUE(reader.Take(4, &taken));
  EXPECT_EQ(taken, (std::vector<int>{8}));
  stream.Close();
}

// A request read after the caller lost access is not handed over; the loss
// is the status, for the handler to return.
TEST(StreamReadAheadTest, AFailedRecheckEndsTheReadingWithItsStatus) {
  FakeStream stream;
  std::atomic<bool> revoked{false};
  StreamRecheck recheck(
      [&]() -> absl::StatusOr<Caller> {
        if (revoked) return absl::UnauthenticatedError("revoked");
        return Caller{};
      },
      [](const Caller&) { return absl::OkStatus(); });
  StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 64,
                                          [&] { stream.Cancel(); });
  stream.Feed(1);
  std::vector<int> taken;
  ASSERT_TRUE(reader.Take(10, &taken));
  EXPECT_EQ(taken, (std::vector<int>{1}));
  revoked = true;
  absl::SleepFor(kStreamRecheckInterval + absl::Milliseconds(100));
  stream.Feed(2);
  EXPECT_FALSE(reader.Take(10, &taken));
  EXPECT_TRUE(taken.empty());
  EXPECT_EQ(reader.status().code(), absl::StatusCode::kUnauthenticated);
}

// A client that neither sends nor closes leaves the reader in Read: Stop
// cancels the call so that it returns, and joins it.
TEST(StreamReadAheadTest, StopCancelsAReadTheClientLeavesOpen) {
  FakeStream stream;
  StreamRecheck recheck = AlwaysAllowed();
  std::atomic<int> cancels{0};
  {
    StreamReadAhead<int, FakeStream> reader(&stream, &recheck, 64, [&] {
      ++cancels;
      stream.Cancel();
    });
    ASSERT_TRUE(AwaitReads(&stream, 1));  // blocked in Read
    reader.Stop();
    reader.Stop();  // idempotent
  }
  EXPECT_EQ(cancels.load(), 1);
}

}  // namespace
}  // namespace evo::service

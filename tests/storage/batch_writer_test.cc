// The SQLite store's writer thread: batching, savepoints, priorities.
#include "server/storage/batch_writer.h"

#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/base/status_macros.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using internal::BatchWriter;
using internal::Connection;
using ::testing::HasSubstr;

// --- BatchWriter -----------------------------------------------------------

class BatchWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = FreshDatabasePath();
    std::unique_ptr<Connection> db =
        Connection::Open(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                         5000)
            .value();
    ASSERT_TRUE(db->Exec("PRAGMA journal_mode = WAL").ok());
    ASSERT_TRUE(db->Exec("CREATE TABLE t (x INTEGER PRIMARY KEY)").ok());
    writer_ = std::make_unique<BatchWriter>(std::move(db), 512);
  }
  absl::Status Insert(int64_t x) {
    return writer_->Submit([x](Connection& db) -> absl::Status {
      EVO_ASSIGN_OR_RETURN(internal::Statement s,
                           db.Prepare("INSERT INTO t (x) VALUES (?1)"));
      s.BindInt(1, x);
      return s.Run();
    });
  }
  // Holds the writer thread inside a request until `release` is notified;
  // returns once it is held (join the thread after releasing it).
  std::thread HoldWriter(Signal* release) {
    // Shared: the thread may still be inside Notify when this returns.
    auto entered = std::make_shared<Signal>();
    std::thread blocker([this, entered, release] {
      EXPECT_TRUE(writer_
                      ->Submit([&](Connection&) {
                        entered->Notify();
                        release->Wait();
                        return absl::OkStatus();
                      })
                      .ok());
    });
    entered->Wait();
    return blocker;
  }
  SqliteStoreStats Stats() {
    SqliteStoreStats stats;
    writer_->AddStats(&stats);
    return stats;
  }

  std::string path_;
  std::unique_ptr<BatchWriter> writer_;
};

TEST_F(BatchWriterTest, AFailingRequestRollsBackOnlyItself) {
  // Hold the writer thread in a first request while three more queue up: they
  // run as one batch.
  Signal release;
  std::thread blocker = HoldWriter(&release);
  absl::Status first, failing, last;
  std::thread a([&] { first = Insert(1); });
  while (writer_->Queued() < 1) std::this_thread::yield();
  std::thread b([&] {
    failing = writer_->Submit([](Connection& db) -> absl::Status {
      EVO_RETURN_IF_ERROR(db.Exec("INSERT INTO t (x) VALUES (2)"));
      return db.Exec("INSERT INTO t (x) VALUES (1), (3)");  // 1 is taken
    });
  });
  while (writer_->Queued() < 2) std::this_thread::yield();
  std::thread c([&] { last = Insert(4); });
  while (writer_->Queued() < 3) std::this_thread::yield();
  release.Notify();
  for (std::thread* thread : {&blocker, &a, &b, &c}) thread->join();

  EXPECT_TRUE(first.ok()) << first;
  EXPECT_TRUE(last.ok()) << last;
  EXPECT_EQ(failing.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(failing.message(), HasSubstr("UNIQUE constraint failed: t.x"));
  const SqliteStoreStats stats = Stats();
  EXPECT_EQ(stats.write_requests, 4);
  EXPECT_EQ(stats.failed_requests, 1);
  EXPECT_EQ(stats.transactions, 2);
  EXPECT_EQ(stats.commits, 2);
  EXPECT_EQ(stats.largest_batch, 3);
  writer_.reset();
  RawDb raw(path_);
  EXPECT_EQ(
      raw.Text("SELECT group_concat(x) FROM (SELECT x FROM t ORDER BY x)"),
      "1,4");
}

// Requests queued behind a held writer, one batch each (max_batch 1): the
// interactive ones run first, but after WriteQueues::kMaxInARow of them a
// waiting bulk one gets its turn.
TEST_F(BatchWriterTest, InteractiveWritesGoFirstAndBulkOnesAreNotStarved) {
  writer_.reset();
  writer_ = std::make_unique<BatchWriter>(
      Connection::Open(path_, SQLITE_OPEN_READWRITE, 5000).value(),
      /*max_batch=*/1);
  Signal release;
  std::thread blocker = HoldWriter(&release);
  std::mutex mu;
  std::vector<std::string> order;
  std::vector<std::thread> threads;
  const auto submit = [&](std::string label, BatchWriter::Priority priority) {
    const size_t queued = writer_->Queued();
    threads.emplace_back([&, label, priority] {
      EXPECT_TRUE(writer_
                      ->Submit(
                          [&](Connection&) {
                            std::lock_guard<std::mutex> lock(mu);
                            order.push_back(label);
                            return absl::OkStatus();
                          },
                          priority)
                      .ok());
    });
    while (writer_->Queued() <= queued) std::this_thread::yield();
  };
  submit("b1", BatchWriter::Priority::kBulk);
  submit("b2", BatchWriter::Priority::kBulk);
  for (int i = 1; i <= 6; ++i) {
    submit(absl::StrCat("i", i), BatchWriter::Priority::kInteractive);
  }
  release.Notify();
  blocker.join();
  for (std::thread& thread : threads) thread.join();
  static_assert(internal::WriteQueues<int>::kMaxInARow == 4);
  EXPECT_THAT(order, ::testing::ElementsAre("i1", "i2", "i3", "i4", "b1", "i5",
                                            "i6", "b2"));
}

TEST_F(BatchWriterTest, StopRunsEverythingQueued) {
  Signal release;
  std::thread blocker = HoldWriter(&release);
  std::vector<std::thread> threads;
  std::atomic<int> ok{0};
  for (int i = 0; i < 5; ++i) {
    threads.emplace_back([&, i] { ok += Insert(i + 1).ok() ? 1 : 0; });
  }
  while (writer_->Queued() < 5) std::this_thread::yield();
  std::thread stopper([&] { writer_->Stop(); });  // waits for the queue
  release.Notify();
  stopper.join();
  blocker.join();
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(ok.load(), 5);
  EXPECT_EQ(Insert(100).code(), absl::StatusCode::kFailedPrecondition);
  writer_.reset();
  RawDb raw(path_);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM t"), 5);
}

}  // namespace
}  // namespace evo::storage::testing

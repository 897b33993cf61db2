// The SQLite store under concurrent use, and the writer's batching.
#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/base/status_macros.h"
#include "server/storage/batch_writer.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using internal::BatchWriter;
using internal::Connection;
using ::testing::HasSubstr;

// A one-shot signal (std::promise; absl::Notification would hide the
// synchronisation from ThreadSanitizer, as Debian's Abseil is not built for
// it).
class Signal {
 public:
  void Notify() { promise_.set_value(); }
  void Wait() { future_.wait(); }

 private:
  std::promise<void> promise_;
  std::shared_future<void> future_ = promise_.get_future().share();
};

// Starts `n` threads running body(thread index) at the same moment; joins them.
template <typename Body>
void RunTogether(int n, Body body) {
  std::atomic<int> ready{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < n; ++t) {
    threads.emplace_back([&, t] {
      ++ready;
      while (ready.load() < n) std::this_thread::yield();
      body(t);
    });
  }
  for (std::thread& thread : threads) thread.join();
}

constexpr int kThreads = 16;
constexpr int kRounds = 40;
constexpr int kPerAdd = 3;

// One writer thread's work: each round adds kPerAdd genomes (alternately to the
// shared population and to its own), records their outcomes and reads one back.
// Returns the number of errors.
int WriteRounds(Store* store, int t, int64_t shared, int64_t own) {
  int errors = 0;
  for (int round = 0; round < kRounds; ++round) {
    std::vector<NewGenome> genomes(kPerAdd, SampleGenome(0));
    const absl::StatusOr<std::vector<GenomeRecord>> added =
        store->AddGenomes(round % 2 == 0 ? shared : own, genomes);
    if (!added.ok()) {
      ADD_FAILURE() << added.status();
      ++errors;
      continue;
    }
    std::vector<EvaluationOutcome> outcomes;
    for (const GenomeRecord& g : *added) {
      outcomes.push_back(DoneOutcome(g.id, t + round / 100.0));
    }
    const absl::Status recorded = store->RecordOutcomes(outcomes);
    if (!recorded.ok()) {
      ADD_FAILURE() << recorded;
      ++errors;
    }
    // A read after the write returned sees it.
    const absl::StatusOr<GenomeRecord> read =
        store->GetGenome(added->back().id);
    if (!read.ok() || read->state != GenomeState::kDone) ++errors;
  }
  return errors;
}

TEST_F(StoreTest, SixteenConcurrentWritersLoseNothingAndShareCommits) {
  const PopulationRecord shared = Create(0);
  std::vector<int64_t> own;
  for (int t = 0; t < kThreads; ++t) own.push_back(Create(0).id);
  const SqliteStoreStats before = GetSqliteStoreStats(*store_);
  std::atomic<int> errors{0};
  const auto start = std::chrono::steady_clock::now();
  RunTogether(kThreads, [&](int t) {
    errors += WriteRounds(store_.get(), t, shared.id, own[t]);
  });
  const std::chrono::duration<double> seconds =
      std::chrono::steady_clock::now() - start;
  EXPECT_EQ(errors.load(), 0);

  // Exact counts, and the shared population's indexes are 0 .. n-1, each once.
  GenomeQuery query;
  query.population_id = shared.id;
  query.limit = 1000;
  const std::vector<GenomeRecord> in_shared =
      store_->ListGenomes(query).value();
  ASSERT_EQ(in_shared.size(), size_t{kThreads * kRounds / 2 * kPerAdd});
  std::set<int> indexes;
  for (const GenomeRecord& g : in_shared) {
    indexes.insert(g.index);
    EXPECT_EQ(g.state, GenomeState::kDone);
  }
  EXPECT_EQ(indexes.size(), in_shared.size());
  EXPECT_EQ(*indexes.rbegin(), static_cast<int>(in_shared.size()) - 1);
  for (int64_t id : own) {
    query.population_id = id;
    EXPECT_EQ(store_->ListGenomes(query)->size(),
              size_t{kRounds / 2 * kPerAdd});
  }
  EXPECT_EQ(store_->CountUnfinished().value(), 0);

  const SqliteStoreStats after = GetSqliteStoreStats(*store_);
  const int64_t writes = after.write_requests - before.write_requests;
  const int64_t commits = after.commits - before.commits;
  EXPECT_EQ(writes, 2 * kThreads * kRounds);
  EXPECT_EQ(after.failed_requests, before.failed_requests);
  EXPECT_LT(commits, writes) << "no batching happened";
  EXPECT_GT(after.largest_batch, 1);
  // Every transaction is in the duration histogram once; the WAL holds them.
  int64_t timed = 0;
  for (int64_t n : after.transaction_buckets) timed += n;
  EXPECT_EQ(timed, after.transactions);
  EXPECT_GT(after.transaction_seconds, before.transaction_seconds);
  EXPECT_GT(after.wal_frames, 0);
  std::printf(
      "[ measured ] %lld writes in %lld commits (largest batch %lld), "
      "%.3f s\n",
      static_cast<long long>(writes), static_cast<long long>(commits),
      static_cast<long long>(after.largest_batch), seconds.count());
}

TEST_F(StoreTest, ConcurrentAdvanceForOneGenerationInsertsOnce) {
  std::vector<GenomeRecord> genomes;
  const PopulationRecord p = Create(4, &genomes, /*target=*/3);
  std::vector<EvaluationOutcome> outcomes;
  for (const GenomeRecord& g : genomes)
    outcomes.push_back(DoneOutcome(g.id, 1));
  ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
  std::atomic<int> breeder_calls{0};
  std::atomic<int> winners{0};
  std::atomic<int> errors{0};
  const Store::Breeder breed = [&](const PopulationRecord&,
                                   const std::vector<GenomeRecord>&) {
    ++breeder_calls;
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  RunTogether(8, [&](int) {
    absl::StatusOr<std::vector<GenomeRecord>> bred =
        store_->AdvanceGeneration(p.id, 0, breed);
    if (!bred.ok()) {
      ++errors;
    } else if (!bred->empty()) {
      ++winners;
    }
  });
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(winners.load(), 1);
  EXPECT_EQ(breeder_calls.load(), 1);
  EXPECT_EQ(store_->GetPopulation(p.id)->generation, 1);
  GenomeQuery query;
  query.population_id = p.id;
  query.generation = 1;
  EXPECT_EQ(store_->ListGenomes(query)->size(), 4u);
}

TEST_F(StoreTest, ConcurrentReadsUseThePoolAndSeeCommittedWrites) {
  SqliteStoreOptions options;
  options.read_connections = 2;
  store_.reset();
  Open(options);
  const PopulationRecord p = Create(5);
  std::atomic<int> errors{0};
  RunTogether(8, [&](int t) {
    for (int i = 0; i < 50; ++i) {
      if (t % 2 == 0) {
        if (!store_->AddTargetGenerations(p.id, 1).ok()) ++errors;
      } else {
        GenomeQuery query;
        query.population_id = p.id;
        const absl::StatusOr<std::vector<GenomeRecord>> rows =
            store_->ListGenomes(query);
        if (!rows.ok() || rows->size() != 5) ++errors;
      }
    }
  });
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(store_->GetPopulation(p.id)->target_generation, 4 * 50);
}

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
// interactive ones run first, but after kMaxInteractiveInARow of them a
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
  static_assert(BatchWriter::kMaxInteractiveInARow == 4);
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

// The store under concurrent use (SQLite and PostgreSQL).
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
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;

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

TEST_F(StoreTest, SixteenConcurrentWritersLoseNothing) {
  const PopulationRecord shared = Create(0);
  std::vector<int64_t> own;
  for (int t = 0; t < kThreads; ++t) own.push_back(Create(0).id);
  const SqliteStoreStats before = GetSqliteStoreStats(*store_);
  const PostgresStoreStats before_pg = GetPostgresStoreStats(*store_);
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

  if (kPostgres) {
    // Concurrent writes shared commits; nothing had to run again.
    const PostgresStoreStats after = GetPostgresStoreStats(*store_);
    const int64_t commits = after.commits - before_pg.commits;
    EXPECT_LT(commits, 2 * kThreads * kRounds) << "no batching happened";
    EXPECT_EQ(after.retries, before_pg.retries);
    EXPECT_EQ(after.transactions - before_pg.transactions, commits);
    std::printf("[ measured ] %d writes in %lld commits, %.3f s\n",
                2 * kThreads * kRounds, static_cast<long long>(commits),
                seconds.count());
    return;
  }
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

}  // namespace
}  // namespace evo::storage::testing

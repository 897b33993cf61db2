// The SQLite store's WAL stays bounded under sustained writes with concurrent
// reads. The store's checkpointer (server/storage/sqlite_store_impl.h) starts
// the WAL over once a commit leaves ~8 MiB in it, and a commit that leaves
// ~32 MiB waits for it to try; before that the WAL only grew while the store
// was busy (its once-a-second PASSIVE checkpoint never found a moment to let
// it start over). Sizes are checked, never times.
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/sqlite_store_impl.h"
#include "server/storage/store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

// The checkpointer's limit, in frames of a 4 KiB page and a 24-byte header.
constexpr int64_t kWalLimitBytes =
    int64_t{internal::Checkpointer::kLimitFrames} * (4096 + 24);
// What the WAL may reach: the limit plus generous room for the commits that
// run while the checkpointer works.
constexpr int64_t kWalBoundBytes = kWalLimitBytes * 3 / 2;
// The test writes until the database has grown by this much: every new page
// goes through the WAL, so a WAL that never started over would be at least
// this big, twice the bound.
constexpr int64_t kGrowthBytes = 2 * kWalBoundBytes;
constexpr int kGenomesPerRound = 100;
constexpr int kMaxRounds = 20000;  // far more than kGrowthBytes needs
constexpr int kReaders = 2;

int64_t FileBytes(const std::string& path) {
  struct stat info;
  return stat(path.c_str(), &info) == 0 ? static_cast<int64_t>(info.st_size)
                                        : 0;
}

std::vector<NewGenome> Genomes(int round) {
  std::vector<NewGenome> genomes;
  for (int i = 0; i < kGenomesPerRound; ++i) {
    NewGenome g = SampleGenome(i);
    g.genes.assign(64, 0.0);
    for (size_t k = 0; k < g.genes.size(); ++k) {
      g.genes[k] = 1.0 / static_cast<double>(round * 1000 + i + k + 1);
    }
    genomes.push_back(std::move(g));
  }
  return genomes;
}

// Reads the population (its record and its best genomes: what a client
// watching it asks for) until `stop`. Returns the number of reads that failed;
// *reads counts them all.
int ReadUntil(Store* store, int64_t population, const std::atomic<bool>& stop,
              std::atomic<int64_t>* reads) {
  int errors = 0;
  for (int i = 0; i < 10000000 && !stop.load(); ++i) {
    GenomeQuery query;
    query.population_id = population;
    query.order = GenomeOrder::kByFitnessDesc;
    query.state = GenomeState::kDone;
    query.limit = 50;
    if (!store->ListGenomes(query).ok()) ++errors;
    if (!store->GetPopulation(population).ok()) ++errors;
    reads->fetch_add(2);
  }
  return errors;
}

using WalTest = StoreTest;

TEST_F(WalTest, StaysBoundedUnderSustainedWritesAndReads) {
  const PopulationRecord p = Create(1);
  const int64_t start_bytes = store_->DatabaseSizeBytes().value();
  std::atomic<bool> stop{false};
  std::atomic<int64_t> reads{0};
  std::atomic<int> read_errors{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < kReaders; ++r) {
    readers.emplace_back(
        [&] { read_errors += ReadUntil(store_.get(), p.id, stop, &reads); });
  }

  // Each round is what evaluation does: insert, mark running, record results.
  int64_t peak_wal = 0, grown = 0, acknowledged = 0;
  int rounds = 0;
  for (; rounds < kMaxRounds && grown < kGrowthBytes; ++rounds) {
    absl::StatusOr<std::vector<GenomeRecord>> added =
        store_->AddGenomes(p.id, Genomes(rounds));
    ASSERT_TRUE(added.ok()) << added.status();
    std::vector<EvaluationOutcome> outcomes;
    for (const GenomeRecord& g : *added) {
      outcomes.push_back(DoneOutcome(g.id, static_cast<double>(g.id % 97)));
    }
    ASSERT_TRUE(store_->MarkRunning(Ids(*added)).ok());
    ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
    acknowledged += static_cast<int64_t>(added->size());
    peak_wal = std::max(peak_wal, FileBytes(path_ + "-wal"));
    grown = store_->DatabaseSizeBytes().value() - start_bytes;
  }
  stop = true;
  for (std::thread& reader : readers) reader.join();

  std::printf(
      "%d rounds, the database grew by %.1f MiB, the WAL peaked at "
      "%.1f MiB (bound %.1f MiB), %lld reads\n",
      rounds, grown / 1048576.0, peak_wal / 1048576.0,
      kWalBoundBytes / 1048576.0, static_cast<long long>(reads.load()));
  EXPECT_GE(grown, kGrowthBytes) << "only " << rounds << " rounds";
  EXPECT_GT(peak_wal, 0);
  EXPECT_LE(peak_wal, kWalBoundBytes) << "the database grew by " << grown
                                      << " bytes in " << rounds << " rounds";
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(read_errors.load(), 0);

  // Every acknowledged write is there after a reopen.
  Reopen();
  const GenerationSummary summary =
      store_->SummarizeGeneration(p.id, 0).value();
  EXPECT_EQ(summary.members, 1 + acknowledged);
  EXPECT_EQ(summary.done, acknowledged);
}

}  // namespace
}  // namespace evo::storage::testing

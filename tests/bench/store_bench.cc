// The PostgreSQL store's write rate beside SQLite's (issue 14), measured in
// one run on this machine, in process, through the Store interface evod uses:
//   - bulk: the engine's writes, RecordOutcomes of batches of 32 outcomes
//     (evaluations stored per second);
//   - interactive: AddGenomes of one genome from T threads at once (API
//     writes per second: Mutate, SubmitGenomes);
//   - reads: GetGenome from T threads (reads per second).
// SQLite is a fresh file (WAL, synchronous=NORMAL, the default store);
// PostgreSQL 15 is the tests' private server on a unix socket (fsync on,
// synchronous_commit on: every commit is on disk when it returns, which is
// more than SQLite's NORMAL promises). Each row prints both rates and
// PostgreSQL / SQLite.
//
//   build/tests/bench/store_bench [--genomes N] [--threads T] [--quick]
//   (or scripts/bench). --quick: 640 genomes (the ctest smoke).
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "server/storage/pg_store.h"
#include "server/storage/sqlite_store.h"
#include "tests/bench/bench_flags.h"
#include "tests/storage/postgres_server.h"

ABSL_FLAG(int, genomes, 20000, "genomes written per measurement");
ABSL_FLAG(int, threads, 8, "threads for the interactive writes and reads");
ABSL_FLAG(bool, quick, false, "a smoke run: 640 genomes");

namespace evo {
namespace {

using Clock = std::chrono::steady_clock;
using storage::Store;

void Check(const absl::Status& status, const char* what) {
  if (status.ok()) return;
  std::fprintf(stderr, "store_bench: %s: %s\n", what,
               status.ToString().c_str());
  std::exit(1);
}

storage::NewGenome Genome(int i) {
  storage::NewGenome g;
  g.index = i;
  g.genes.assign(17, 0.125 * (i % 8));
  g.seed = static_cast<uint64_t>(i);
  return g;
}

// Runs body(thread, i) for i in [0, n) split over `threads`; seconds taken.
double Timed(int threads, int n, const std::function<void(int, int)>& body) {
  const auto start = Clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int i = t; i < n; i += threads) body(t, i);
    });
  }
  for (std::thread& thread : pool) thread.join();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Rates {
  double bulk = 0, interactive = 0, reads = 0;
};

Rates Measure(Store& store, int genomes, int threads) {
  Rates rates;
  storage::PopulationRecord p;
  p.display_name = "bench";
  p.species = "walker2d";
  p.size = 32;
  std::vector<storage::NewGenome> generation;
  for (int i = 0; i < genomes; ++i) generation.push_back(Genome(i));
  absl::StatusOr<storage::PopulationRecord> created =
      store.CreatePopulation(p, generation);
  Check(created.status(), "CreatePopulation");
  storage::GenomeQuery query;
  query.population_id = created->id;
  query.limit = 10000;
  std::vector<int64_t> ids;
  while (true) {
    absl::StatusOr<std::vector<storage::GenomeRecord>> page =
        store.ListGenomes(query);
    Check(page.status(), "ListGenomes");
    if (page->empty()) break;
    for (const storage::GenomeRecord& g : *page) ids.push_back(g.id);
    query.after_id = ids.back();
  }
  // Bulk: one writer, as the engine's, 32 outcomes a call.
  constexpr int kBatch = 32;
  const double bulk =
      Timed(1, (genomes + kBatch - 1) / kBatch, [&](int, int b) {
        std::vector<storage::EvaluationOutcome> outcomes;
        for (int i = b * kBatch; i < std::min(genomes, (b + 1) * kBatch); ++i) {
          storage::EvaluationOutcome& o = outcomes.emplace_back();
          o.genome_id = ids[static_cast<size_t>(i)];
          o.ok = true;
          o.fitness = i;
          o.trace_hash = static_cast<uint64_t>(i);
        }
        Check(store.RecordOutcomes(outcomes), "RecordOutcomes");
      });
  rates.bulk = genomes / bulk;
  const int writes = genomes / 10;
  const double interactive = Timed(threads, writes, [&](int, int i) {
    Check(store.AddGenomes(created->id, {Genome(i)}).status(), "AddGenomes");
  });
  rates.interactive = writes / interactive;
  const double reads = Timed(threads, genomes, [&](int, int i) {
    Check(store.GetGenome(ids[static_cast<size_t>(i)]).status(), "GetGenome");
  });
  rates.reads = genomes / reads;
  return rates;
}

int Main(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "store_bench [--genomes N] [--threads T] [--quick]\n",
      .flags = {base::Flag(FLAGS_genomes, "N"), base::Flag(FLAGS_threads, "T"),
                base::Flag(FLAGS_quick)},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "store_bench");
  const int genomes =
      absl::GetFlag(FLAGS_quick) ? 640 : absl::GetFlag(FLAGS_genomes);
  const int threads = absl::GetFlag(FLAGS_threads);
  bench::RequireRange("store_bench", "genomes", genomes, 64, 1000000);
  bench::RequireRange("store_bench", "threads", threads, 1, 64);

  const std::string file =
      absl::StrCat("/tmp/evo-store-bench-", getpid(), ".db");
  Rates sqlite;
  {
    absl::StatusOr<std::unique_ptr<Store>> store =
        storage::OpenSqliteStore(file);
    Check(store.status(), "OpenSqliteStore");
    sqlite = Measure(**store, genomes, threads);
  }
  for (const char* suffix : {"", "-wal", "-shm", "-lock"}) {
    std::remove((file + suffix).c_str());
  }
  absl::StatusOr<std::string> db = testing::NewPostgresDatabase();
  Check(db.status(), "PostgreSQL");
  absl::StatusOr<std::unique_ptr<Store>> pg = storage::OpenPostgresStore(*db);
  Check(pg.status(), "OpenPostgresStore");
  const Rates postgres = Measure(**pg, genomes, threads);

  std::printf("%-44s %12s %12s %8s\n", "store_bench (per second)", "SQLite",
              "PostgreSQL", "PG/SQL");
  const auto row = [](const std::string& name, double a, double b) {
    std::printf("%-44s %12.0f %12.0f %7.2fx\n", name.c_str(), a, b, b / a);
  };
  row("bulk: outcomes stored, batches of 32", sqlite.bulk, postgres.bulk);
  row(absl::StrCat("interactive: AddGenomes(1), ", threads, " threads"),
      sqlite.interactive, postgres.interactive);
  row(absl::StrCat("reads: GetGenome, ", threads, " threads"), sqlite.reads,
      postgres.reads);
  std::printf("store_bench: done (%d genomes)\n", genomes);
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

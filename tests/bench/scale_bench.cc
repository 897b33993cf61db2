// How evod's cost grows with the population size (issue 5, "scale"): for
// populations of 100, 1,000, 10,000 and 100,000 walker2d genomes, one
// generation's wall time, the database's size on disk and the server's memory.
//
// For each size N, a fresh evod (tests/service/evod_process.h: a real process
// on loopback with a fresh SQLite file, --workers = nproc by default,
// --max-population-size 100000) is asked to CreatePopulation(walker2d, N,
// seed); timed are
//   - generation 0: from CreatePopulation until every genome is evaluated and
//     stored (WatchEvolution says IDLE): insert N + evaluate N;
//   - generation 1: one Evolve generation, breed N + insert N + evaluate N,
//     until the stream ends and the population is idle again;
// then measured: the database file plus its -wal (bytes, and bytes per stored
// genome), and evod's peak and current resident memory (VmHWM and VmRSS from
// /proc/PID/status) next to its RSS before the population was created.
// Each row's per-genome cost is divided by the first row's: a ratio near 1 is
// linear growth, above 1 super-linear.
//
// Where it bends (measured on the 2-core development machine, 2 workers):
//   - N = 100: a generation takes ~0.1 s whatever its size, because a progress
//     stream reads at most every 100 ms, so completion is seen up to 100 ms
//     late; wall time per genome is 4-5x that of the larger sizes. evod's CPU
//     per genome is flat from N = 100 on (~210-230 us: the evaluation).
//   - 1,000 to 100,000: linear within ~10% in CPU and wall time. At 100,000
//     CreatePopulation's insert costs ~20 us/genome instead of ~14 (SQLite
//     B-trees outgrowing the cache), and every progress read summarises the
//     whole generation (O(N): ~100 ms at 100,000). At ten reads a second that
//     took ~29% of evod's CPU (perf) and made the row 1.3x per genome, until
//     streams spaced their reads by ten times their cost
//     (server/service/evo_service_evolution.cc).
//   - Disk: ~320 bytes per genome once checkpointed (after a clean stop).
//     While serving, the WAL used to grow faster than linearly (0.75-1.4 GB at
//     100,000): under sustained writes the once-a-second PASSIVE checkpoint
//     never let it restart. The store now restarts it every ~8 MiB and holds
//     commits past ~32 MiB (server/storage/sqlite_store_impl.h); peak WAL at
//     100,000 is ~29 MiB.
//   - Memory: peak RSS grows ~2.3 KB per genome of the population, linearly.
//
//   build/tests/bench/scale_bench [--quick] [--sizes 100,1000] [--workers N]
//   (or scripts/bench). --quick: sizes 20 and 200 (the ctest smoke).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "tests/bench/bench_flags.h"
#include "client/evo_client.h"
#include "tests/service/evod_process.h"

ABSL_FLAG(bool, quick, false, "sizes 20 and 200 only (the ctest smoke run)");
ABSL_FLAG(std::string, sizes, "100,1000,10000,100000", "population sizes");
ABSL_FLAG(int, workers, 0, "evod's evaluation threads (default: one per core)");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

constexpr uint64_t kSeed = 5;
// Every call is bounded: far above the 100,000 row's minute or so.
constexpr absl::Duration kCallTimeout = absl::Minutes(30);

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

[[noreturn]] void Fail(const std::string& what) {
  std::printf("scale_bench: FAILED: %s\n", what.c_str());
  std::exit(1);
}

[[noreturn]] void Fail(const std::string& what, const absl::Status& status) {
  Fail(what + ": " + status.ToString());
}

// A "VmXXX:   123 kB" line of /proc/PID/status, in bytes.
int64_t ProcStatusBytes(pid_t pid, absl::string_view key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (!absl::StartsWith(line, key)) continue;
    std::vector<std::string> words =
        absl::StrSplit(line, ' ', absl::SkipWhitespace());
    int64_t kb = 0;
    if (words.size() >= 2 && absl::SimpleAtoi(words[1], &kb)) return kb * 1024;
  }
  Fail("no " + std::string(key) + " in /proc/" + std::to_string(pid) +
       "/status");
}

int64_t FileBytes(const std::string& path) {
  std::error_code error;
  const uintmax_t size = std::filesystem::file_size(path, error);
  return error ? 0 : static_cast<int64_t>(size);
}

client::CallOptions Bounded() {
  client::CallOptions options;
  options.timeout = kCallTimeout;
  return options;
}

void WaitIdle(client::EvoClient* c, const std::string& population) {
  v1::WatchEvolutionRequest request;
  request.set_population(population);
  absl::Status s = c->WatchEvolution(
      request, [](const auto&) { return true; }, Bounded());
  if (!s.ok()) Fail("WatchEvolution", s);
}

// Median wall time of a GetPopulation call, s: it summarises the newest
// generation, as every progress message of Evolve and WatchEvolution does.
double GetPopulationSeconds(client::EvoClient* c,
                            const std::string& population) {
  v1::GetPopulationRequest request;
  request.set_name(population);
  std::vector<double> seconds;
  for (int i = 0; i < 5; ++i) {
    const Clock::time_point start = Clock::now();
    absl::StatusOr<v1::Population> p = c->GetPopulation(request, Bounded());
    if (!p.ok()) Fail("GetPopulation", p.status());
    seconds.push_back(Seconds(start));
  }
  std::sort(seconds.begin(), seconds.end());
  return seconds[seconds.size() / 2];
}

// Fails unless the population is idle at `generation` with all `size` members
// evaluated and none failed.
void CheckComplete(client::EvoClient* c, const std::string& population,
                   int64_t generation, int size) {
  v1::GetPopulationRequest request;
  request.set_name(population);
  absl::StatusOr<v1::Population> p = c->GetPopulation(request, Bounded());
  if (!p.ok()) Fail("GetPopulation", p.status());
  if (p->generation() != generation || p->state() != v1::IDLE ||
      p->latest().evaluated() != size || p->latest().failed() != 0) {
    Fail("population not complete: " + p->DebugString());
  }
}

// evod's CPU time so far: the sum over its threads of the first field of
// /proc/PID/task/TID/schedstat (ns on a CPU), s. A thread that exits takes its
// time with it; evod's threads (workers, writer, checkpointer, gRPC's pollers)
// live as long as the process, so in practice nothing is lost.
double ProcessCpuSeconds(pid_t pid) {
  int64_t ns = 0;
  std::error_code error;
  const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
  for (const auto& task : std::filesystem::directory_iterator(tasks, error)) {
    std::ifstream in(task.path() / "schedstat");
    int64_t on_cpu = 0;
    if (in >> on_cpu) ns += on_cpu;
  }
  if (error) Fail("cannot read " + tasks + ": " + error.message());
  return static_cast<double>(ns) * 1e-9;
}

// Wall and evod CPU time of one phase.
struct Phase {
  double wall_s = 0, cpu_s = 0;
};

class PhaseTimer {
 public:
  explicit PhaseTimer(pid_t pid)
      : pid_(pid), start_(Clock::now()), cpu_start_(ProcessCpuSeconds(pid)) {}
  Phase Done() const {
    return {Seconds(start_), ProcessCpuSeconds(pid_) - cpu_start_};
  }

 private:
  pid_t pid_;
  Clock::time_point start_;
  double cpu_start_;
};

struct Row {
  int size = 0;
  double create_s = 0;  // the CreatePopulation call alone (insert N)
  double get_s = 0;     // one GetPopulation (a summary of N genomes)
  Phase gen0, gen1;
  int64_t db_bytes = 0;       // db + wal while serving, after gen1
  int64_t db_bytes_stop = 0;  // db + wal after evod stopped (checkpointed)
  int64_t rss_start = 0, rss_peak = 0, rss_now = 0;
};

// Generation 0: CreatePopulation, then watch until all of it is evaluated.
std::string RunGeneration0(client::EvoClient* c, pid_t pid, Row* row) {
  const PhaseTimer timer(pid);
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(row->size);
  create.set_seed(kSeed);
  absl::StatusOr<v1::Population> p = c->CreatePopulation(create, Bounded());
  if (!p.ok()) Fail("CreatePopulation", p.status());
  row->create_s = timer.Done().wall_s;
  WaitIdle(c, p->name());
  row->gen0 = timer.Done();
  CheckComplete(c, p->name(), 0, row->size);
  return p->name();
}

// Generation 1: one Evolve generation, until the population is idle again.
void RunGeneration1(client::EvoClient* c, pid_t pid,
                    const std::string& population, Row* row) {
  const PhaseTimer timer(pid);
  v1::EvolveRequest evolve;
  evolve.set_population(population);
  evolve.set_generations(1);
  absl::Status s = c->Evolve(
      evolve, [](const auto&) { return true; }, Bounded());
  if (!s.ok()) Fail("Evolve", s);
  WaitIdle(c, population);
  row->gen1 = timer.Done();
  CheckComplete(c, population, 1, row->size);
}

Row MeasureSize(int size, int workers) {
  const std::string dir = testing::MakeTempDir();
  const std::string db = dir + "/scale.db";
  absl::StatusOr<testing::EvodProcess> server = testing::EvodProcess::Start(
      db, workers, {"--max-population-size", "100000"});
  if (!server.ok()) Fail("starting evod", server.status());
  client::ChannelOptions channel;
  channel.connect_timeout = absl::Seconds(10);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
      client::EvoClient::Connect(server->address(), channel);
  if (!c.ok()) Fail("connecting", c.status());

  Row row;
  row.size = size;
  row.rss_start = ProcStatusBytes(server->pid(), "VmRSS:");
  const std::string population = RunGeneration0(c->get(), server->pid(), &row);
  RunGeneration1(c->get(), server->pid(), population, &row);
  row.get_s = GetPopulationSeconds(c->get(), population);
  row.db_bytes = FileBytes(db) + FileBytes(db + "-wal");
  row.rss_peak = ProcStatusBytes(server->pid(), "VmHWM:");
  row.rss_now = ProcStatusBytes(server->pid(), "VmRSS:");
  c->reset();
  if (server->Stop() != 0) Fail("evod did not stop cleanly");
  row.db_bytes_stop = FileBytes(db) + FileBytes(db + "-wal");
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);  // ~100 MB at N = 100,000
  return row;
}

double MiB(int64_t bytes) { return static_cast<double>(bytes) / (1 << 20); }

void PrintTimes(const std::vector<Row>& rows) {
  std::printf("%8s | %8s %9s %6s %9s %6s | %8s %9s %6s %9s %6s | %9s %7s\n",
              "N", "gen0 s", "us/genome", "ratio", "cpu us/g", "ratio",
              "gen1 s", "us/genome", "ratio", "cpu us/g", "ratio", "create ms",
              "get ms");
  const Row& first = rows.front();
  auto per_genome = [](double seconds, const Row& r) {
    return seconds * 1e6 / r.size;
  };
  for (const Row& r : rows) {
    std::printf(
        "%8d | %8.3f %9.1f %6.2f %9.1f %6.2f | %8.3f %9.1f %6.2f %9.1f %6.2f "
        "| %9.1f %7.2f\n",
        r.size, r.gen0.wall_s, per_genome(r.gen0.wall_s, r),
        per_genome(r.gen0.wall_s, r) / per_genome(first.gen0.wall_s, first),
        per_genome(r.gen0.cpu_s, r),
        per_genome(r.gen0.cpu_s, r) / per_genome(first.gen0.cpu_s, first),
        r.gen1.wall_s, per_genome(r.gen1.wall_s, r),
        per_genome(r.gen1.wall_s, r) / per_genome(first.gen1.wall_s, first),
        per_genome(r.gen1.cpu_s, r),
        per_genome(r.gen1.cpu_s, r) / per_genome(first.gen1.cpu_s, first),
        r.create_s * 1e3, r.get_s * 1e3);
  }
}

void PrintSpace(const std::vector<Row>& rows) {
  std::printf("%8s | %9s %9s %9s %9s | %9s %9s %9s %12s\n", "N", "db MiB",
              "B/genome", "stop MiB", "B/genome", "RSS0 MiB", "peak MiB",
              "RSS MiB", "peak-RSS0 B/g");
  for (const Row& r : rows) {
    std::printf("%8d | %9.2f %9.0f %9.2f %9.0f | %9.1f %9.1f %9.1f %12.0f\n",
                r.size, MiB(r.db_bytes),
                static_cast<double>(r.db_bytes) / (2.0 * r.size),
                MiB(r.db_bytes_stop),
                static_cast<double>(r.db_bytes_stop) / (2.0 * r.size),
                MiB(r.rss_start), MiB(r.rss_peak), MiB(r.rss_now),
                static_cast<double>(r.rss_peak - r.rss_start) / r.size);
  }
}

std::vector<int> ParseSizes(absl::string_view text) {
  std::vector<int> sizes;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(part, &n) || n < 2 || n > 100000) {
      Fail("--sizes wants a comma-separated list of sizes in [2, 100000]");
    }
    sizes.push_back(n);
  }
  return sizes;
}

int Main(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "scale_bench [--quick] [--sizes N,N,...] [--workers N]\n",
      .flags = {base::Flag(FLAGS_quick), base::Flag(FLAGS_sizes, "N,N,..."),
                base::Flag(FLAGS_workers, "N")},
      .max_positional = 0,
      .epilogue = "",
  };
  const base::ParsedCommandLine parsed =
      bench::ParseBenchFlags(line, argc, argv, "scale_bench");
  std::vector<int> sizes = ParseSizes(absl::GetFlag(FLAGS_sizes));
  if (absl::GetFlag(FLAGS_quick) && !parsed.Given("sizes")) sizes = {20, 200};
  int workers = static_cast<int>(std::thread::hardware_concurrency());
  if (workers < 1) workers = 1;
  if (parsed.Given("workers")) {
    workers = absl::GetFlag(FLAGS_workers);
    bench::RequireRange("scale_bench", "workers", workers, 1, 256);
  }
  std::printf(
      "walker2d, 10 s evaluations, a fresh evod and database per size, %d "
      "workers\n"
      "gen0: CreatePopulation until all N evaluated; gen1: Evolve 1 "
      "generation (breed + evaluate + store)\n"
      "us/genome: wall time per genome; cpu us/g: evod's CPU time (all "
      "threads) per genome;\n"
      "ratio: per-genome cost over the first row's (1 = linear); B/genome: "
      "db + wal over the 2N genomes stored, while serving and after a clean "
      "stop;\n"
      "RSS0: evod before the population; peak: VmHWM after gen1; create "
      "ms: the CreatePopulation call; get ms: one GetPopulation (median of "
      "5)\n\n",
      workers);
  std::vector<Row> rows;
  for (int size : sizes) rows.push_back(MeasureSize(size, workers));
  PrintTimes(rows);
  std::printf("\n");
  PrintSpace(rows);
  std::printf("\nscale_bench: %zu sizes measured\n", rows.size());
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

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
// Where it bends (the report's figures): at N = 100 a fixed cost per
// generation (round trips, the engine's generation switch, the 100 ms progress
// tick of the watch stream) is a large share, so N = 100 costs more per genome
// than N = 1,000; from 1,000 to 100,000 the cost per genome is the evaluation
// floor (about 1 / (workers x evaluations per second per core)) plus the
// store's batched writes, and stays flat.
//
//   build/tests/bench/scale_bench [--quick] [--sizes 100,1000] [--workers N]
//   (or scripts/bench). --quick: sizes 20 and 200 (the ctest smoke).
#include <unistd.h>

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

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "client/evo_client.h"
#include "tests/service/evod_process.h"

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

struct Row {
  int size = 0;
  double gen0_s = 0, gen1_s = 0;
  int64_t db_bytes = 0;
  int64_t rss_start = 0, rss_peak = 0, rss_now = 0;
};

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
  Clock::time_point start = Clock::now();
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(size);
  create.set_seed(kSeed);
  absl::StatusOr<v1::Population> p = (*c)->CreatePopulation(create, Bounded());
  if (!p.ok()) Fail("CreatePopulation", p.status());
  WaitIdle(c->get(), p->name());
  row.gen0_s = Seconds(start);
  CheckComplete(c->get(), p->name(), 0, size);

  start = Clock::now();
  v1::EvolveRequest evolve;
  evolve.set_population(p->name());
  evolve.set_generations(1);
  absl::Status s = (*c)->Evolve(
      evolve, [](const auto&) { return true; }, Bounded());
  if (!s.ok()) Fail("Evolve", s);
  WaitIdle(c->get(), p->name());
  row.gen1_s = Seconds(start);
  CheckComplete(c->get(), p->name(), 1, size);

  row.db_bytes = FileBytes(db) + FileBytes(db + "-wal");
  row.rss_peak = ProcStatusBytes(server->pid(), "VmHWM:");
  row.rss_now = ProcStatusBytes(server->pid(), "VmRSS:");
  c->reset();
  if (server->Stop() != 0) Fail("evod did not stop cleanly");
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);  // up to ~100 MB at N = 100,000
  return row;
}

double MiB(int64_t bytes) { return static_cast<double>(bytes) / (1 << 20); }

void PrintTable(const std::vector<Row>& rows) {
  std::printf("%8s | %8s %9s %6s | %8s %9s %6s | %8s %9s | %8s %8s %8s\n", "N",
              "gen0 s", "us/genome", "ratio", "gen1 s", "us/genome", "ratio",
              "db MiB", "B/genome", "RSS0 MiB", "peak MiB", "RSS MiB");
  const Row& first = rows.front();
  const double first_gen0 = first.gen0_s / first.size;
  const double first_gen1 = first.gen1_s / first.size;
  for (const Row& r : rows) {
    const double gen0 = r.gen0_s / r.size, gen1 = r.gen1_s / r.size;
    std::printf(
        "%8d | %8.3f %9.1f %6.2f | %8.3f %9.1f %6.2f | %8.2f %9.0f | %8.1f "
        "%8.1f %8.1f\n",
        r.size, r.gen0_s, gen0 * 1e6, gen0 / first_gen0, r.gen1_s, gen1 * 1e6,
        gen1 / first_gen1, MiB(r.db_bytes),
        static_cast<double>(r.db_bytes) / (2.0 * r.size), MiB(r.rss_start),
        MiB(r.rss_peak), MiB(r.rss_now));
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
  std::vector<int> sizes = {100, 1000, 10000, 100000};
  int workers = static_cast<int>(std::thread::hardware_concurrency());
  if (workers < 1) workers = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const bool has_value = i + 1 < argc;
    if (flag == "--quick") {
      sizes = {20, 200};
    } else if (flag == "--sizes" && has_value) {
      sizes = ParseSizes(argv[++i]);
    } else if (flag == "--workers" && has_value) {
      if (!absl::SimpleAtoi(argv[++i], &workers) || workers < 1) {
        Fail("--workers wants a positive integer");
      }
    } else {
      Fail("usage: scale_bench [--quick] [--sizes N,N,...] [--workers N]");
    }
  }
  std::printf(
      "walker2d, 10 s evaluations, a fresh evod and database per size, %d "
      "workers\n"
      "gen0: CreatePopulation until all N evaluated; gen1: Evolve 1 "
      "generation (breed + evaluate + store)\n"
      "ratio: us/genome over the first row's; B/genome: db + wal over the 2N "
      "genomes stored; RSS0: evod before the population\n\n",
      workers);
  std::vector<Row> rows;
  for (int size : sizes) rows.push_back(MeasureSize(size, workers));
  PrintTable(rows);
  std::printf("\nscale_bench: %zu sizes measured\n", rows.size());
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

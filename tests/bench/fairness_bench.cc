// Fair share under a flood, measured side by side in one run against a real
// evod on loopback (auth on, users "flood" and "calm"):
//   1. idle: calm's small Evaluates (walker2d, 10 s of motion) one after
//      another, and calm's one-generation Evolve of a 100-walker population;
//   2. flood: the same while --flooders threads of user flood loop
//      maximum-cost Evaluates (120 s of motion at 1000 steps/s) with no pause,
//      resending at once when refused (RESOURCE_EXHAUSTED). The flood runs in
//      a process of its own (this program again, with --flood-child), as an
//      attacker's would: it shares evod with calm, not calm's client.
// Prints p50 / p99 of each and the flood/idle ratios (the target: calm's small
// requests keep their p99 within 2x of idle), and how many flood calls ran and
// were refused. Bounded: --samples calls per phase, each phase at most
// --seconds. Timings are printed, never checked; the ctest smoke run checks
// only that every calm call succeeded.
//
//   build/tests/bench/fairness_bench [--flooders 64] [--samples 300]
//                                    [--seconds 30] [--workers 2]
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "client/evo_client.h"
#include "tests/bench/bench_flags.h"
#include "tests/service/evod_process.h"

ABSL_FLAG(int, flooders, 64, "flooding threads of user flood");
ABSL_FLAG(int, samples, 300, "calm's calls per phase, at most");
ABSL_FLAG(int, seconds, 30, "each phase lasts at most this long");
ABSL_FLAG(int, workers, 2, "evod's evaluation threads");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

[[noreturn]] void Die(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "fairness_bench: %s: %s\n", what.c_str(),
               status.ToString().c_str());
  std::exit(1);
}

struct Flags {
  int flooders = 64;
  int samples = 300;
  int seconds = 30;
  int workers = 2;
};

Flags ParseFlags(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "fairness_bench [flags]\n",
      .flags = {base::Flag(FLAGS_flooders, "N"), base::Flag(FLAGS_samples, "N"),
                base::Flag(FLAGS_seconds, "S"), base::Flag(FLAGS_workers, "N")},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "fairness_bench");
  Flags flags{absl::GetFlag(FLAGS_flooders), absl::GetFlag(FLAGS_samples),
              absl::GetFlag(FLAGS_seconds), absl::GetFlag(FLAGS_workers)};
  bench::RequireRange("fairness_bench", "flooders", flags.flooders, 1, 1000);
  bench::RequireRange("fairness_bench", "samples", flags.samples, 1, 1000000);
  bench::RequireRange("fairness_bench", "seconds", flags.seconds, 1, 3600);
  bench::RequireRange("fairness_bench", "workers", flags.workers, 1, 256);
  return flags;
}

std::unique_ptr<client::EvoClient> Connect(const std::string& address,
                                           const std::string& token) {
  client::ChannelOptions options;
  options.bearer_token = token;
  options.default_timeout = absl::Seconds(120);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
      client::EvoClient::Connect(address, options);
  if (!c.ok()) Die("connect", c.status());
  return *std::move(c);
}

std::string AddUser(const std::string& db, const std::string& name) {
  testing::CommandResult added = testing::RunCommand(
      {testing::EvodPath(), "user", "add", name, "--db", db, "--create"});
  if (added.exit_code != 0) Die("evod user add", absl::InternalError(added.err));
  return std::string(absl::StripTrailingAsciiWhitespace(added.out));
}

v1::EvaluateRequest Walker(uint64_t tag, bool max_cost) {
  v1::EvaluateRequest r;
  r.set_species("walker2d");
  for (int g = 0; g < 17; ++g) r.add_genes(0.1 + 0.05 * ((g + tag) % 16));
  r.set_tag(tag);
  if (max_cost) {
    r.mutable_settings()->set_duration_s(120);
    r.mutable_settings()->set_steps_per_second(1000);
  }
  return r;
}

struct Latencies {
  double p50 = 0, p99 = 0;
};

Latencies Summarize(std::vector<double> ms) {
  if (ms.empty()) return {};
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 99 / 100)]};
}

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start)
      .count();
}

// calm's small Evaluates, one after another: their latencies.
std::vector<double> CalmEvaluates(client::EvoClient* calm, const Flags& flags) {
  std::vector<double> ms;
  const auto deadline = Clock::now() + std::chrono::seconds(flags.seconds);
  for (int i = 0; i < flags.samples && Clock::now() < deadline; ++i) {
    const auto start = Clock::now();
    absl::StatusOr<v1::EvaluateResponse> r = calm->Evaluate(Walker(i, false));
    if (!r.ok()) Die("calm Evaluate", r.status());
    ms.push_back(MsSince(start));
  }
  return ms;
}

// One generation of calm's population: milliseconds to its end.
double CalmGeneration(client::EvoClient* calm, const std::string& population) {
  v1::EvolveRequest request;
  request.set_population(population);
  request.set_generations(1);
  const auto start = Clock::now();
  absl::Status s =
      calm->Evolve(request, [](const v1::EvolutionProgress&) { return true; });
  if (!s.ok()) Die("calm Evolve", s);
  return MsSince(start);
}

void Print(const char* what, const Latencies& idle, const Latencies& flood) {
  std::printf("%-34s %9.2f %9.2f %9.2f %9.2f %7.2fx\n", what, idle.p50, idle.p99,
              flood.p50, flood.p99, idle.p99 > 0 ? flood.p99 / idle.p99 : 0);
}

std::string SelfPath() {
  char path[4096];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 1);
  if (n <= 0) Die("readlink /proc/self/exe", absl::InternalError("failed"));
  return std::string(path, static_cast<size_t>(n));
}

// The flood child: `flooders` threads of the user whose token is in
// $EVO_FLOOD_TOKEN loop maximum-cost Evaluates against `address` until stdin
// closes, then write "RAN REFUSED" to `counts_path`.
int FloodChild(const std::string& address, int flooders,
               const std::string& counts_path) {
  const char* token = std::getenv("EVO_FLOOD_TOKEN");
  if (token == nullptr) Die("flood child", absl::InvalidArgumentError("token"));
  std::atomic<bool> stop{false};
  std::atomic<int64_t> ran{0}, refused{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < flooders; ++t) {
    threads.emplace_back([&, t] {
      auto flood = Connect(address, token);
      for (uint64_t i = 0; !stop; ++i) {
        absl::Status s = flood->Evaluate(Walker(t * 1000000 + i, true)).status();
        if (s.ok()) {
          ++ran;
        } else if (absl::IsResourceExhausted(s)) {
          ++refused;
        } else if (!stop) {
          Die("flood Evaluate", s);
        }
      }
    });
  }
  char buffer[64];
  while (read(STDIN_FILENO, buffer, sizeof(buffer)) > 0) {
  }
  stop = true;
  for (std::thread& t : threads) t.join();
  FILE* counts = std::fopen(counts_path.c_str(), "w");
  if (counts == nullptr) Die("writing counts", absl::InternalError(counts_path));
  std::fprintf(counts, "%lld %lld\n", static_cast<long long>(ran.load()),
               static_cast<long long>(refused.load()));
  return std::fclose(counts) == 0 ? 0 : 1;
}

int Main(int argc, char** argv) {
  if (argc == 5 && std::string(argv[1]) == "--flood-child") {
    int flooders = 0;
    if (!absl::SimpleAtoi(argv[3], &flooders)) {
      Die("--flood-child", absl::InvalidArgumentError(argv[3]));
    }
    return FloodChild(argv[2], flooders, argv[4]);
  }
  const Flags flags = ParseFlags(argc, argv);
  const std::string dir = testing::MakeTempDir();
  const std::string db = dir + "/fair.db";
  const std::string flood_token = AddUser(db, "flood");
  const std::string calm_token = AddUser(db, "calm");
  absl::StatusOr<testing::EvodProcess> server = testing::EvodProcess::Start(
      db, flags.workers, {}, testing::Auth::kRequired);
  if (!server.ok()) Die("starting evod", server.status());
  auto calm = Connect(server->address(), calm_token);
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(100);
  create.set_seed(5);
  absl::StatusOr<v1::Population> p = calm->CreatePopulation(create);
  if (!p.ok()) Die("CreatePopulation", p.status());
  CalmGeneration(calm.get(), p->name());  // generation 0 evaluated, warm

  const Latencies idle = Summarize(CalmEvaluates(calm.get(), flags));
  std::vector<double> idle_generation;
  for (int i = 0; i < 3; ++i) {
    idle_generation.push_back(CalmGeneration(calm.get(), p->name()));
  }

  // The flood, from a child process that runs until its stdin closes.
  const std::string counts_path = dir + "/flood_counts";
  setenv("EVO_FLOOD_TOKEN", flood_token.c_str(), 1);
  const std::string command =
      absl::StrCat("'", SelfPath(), "' --flood-child ", server->address(), " ",
                   flags.flooders, " '", counts_path, "'");
  FILE* flood = popen(command.c_str(), "w");
  if (flood == nullptr) Die("starting the flood", absl::InternalError(command));
  std::this_thread::sleep_for(std::chrono::seconds(1));  // the flood is on
  const Latencies flooded = Summarize(CalmEvaluates(calm.get(), flags));
  std::vector<double> flood_generation;
  for (int i = 0; i < 3; ++i) {
    flood_generation.push_back(CalmGeneration(calm.get(), p->name()));
  }
  if (pclose(flood) != 0) Die("the flood", absl::InternalError(command));
  long long ran = 0, refused = 0;
  FILE* counts = std::fopen(counts_path.c_str(), "r");
  if (counts == nullptr || std::fscanf(counts, "%lld %lld", &ran, &refused) != 2) {
    Die("reading the flood's counts", absl::InternalError(counts_path));
  }
  std::fclose(counts);

  std::printf("fairness_bench: %d flooder threads of one user, %d workers\n",
              flags.flooders, flags.workers);
  std::printf("%-34s %9s %9s %9s %9s %8s\n", "calm user's request (ms)",
              "idle p50", "idle p99", "flood p50", "flood p99", "p99 x");
  Print("Evaluate walker2d (10 s)", idle, flooded);
  Print("Evolve 1 generation of 100", Summarize(idle_generation),
        Summarize(flood_generation));
  std::printf("flood Evaluates: %lld ran, %lld refused (RESOURCE_EXHAUSTED)\n",
              ran, refused);
  std::printf("fairness_bench: done\n");
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

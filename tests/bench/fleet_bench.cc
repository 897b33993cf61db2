// An evaluator fleet on this machine against the local workers, measured in
// the same run (issue 14's benchmarks):
//   1. genomes evaluated and stored per second through Evolve: a coordinator
//      with --evaluators naming N `evod evaluator` processes, against one
//      with `--workers` local workers on the same cores;
//   2. the coordinator's CPU microseconds per genome with remote evaluators
//      (its own user + system time, from /proc), and the evaluators'.
// The two setups alternate, three rounds each, and the best of each is
// compared: this machine's speed drifts between runs more than the
// difference measured.
//
//   build/tests/bench/fleet_bench [--evaluators N] [--evaluator-threads N]
//       [--workers N] [--in-flight N] [--genomes N]   (or scripts/bench)
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/evo_client.h"
#include "tests/bench/bench_flags.h"
#include "tests/service/evod_process.h"

ABSL_FLAG(int, evaluators, 2, "evaluator processes in the fleet");
ABSL_FLAG(int, evaluator_threads, 1, "threads of each evaluator (--workers)");
ABSL_FLAG(int, workers, 2, "the local coordinator's workers");
ABSL_FLAG(int, in_flight, 4,
          "the fleet coordinator's batches in flight (its --workers)");
ABSL_FLAG(int, genomes, 6000, "genomes per measured run");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

[[noreturn]] void Die(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "fleet_bench: %s: %s\n", what.c_str(),
               status.ToString().c_str());
  std::exit(1);
}

// CPU seconds (user + system) a process has used, from /proc/PID/stat.
double CpuSeconds(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/stat"));
  std::string stat((std::istreambuf_iterator<char>(in)),
                   std::istreambuf_iterator<char>());
  // Fields after the command's closing parenthesis: state is field 3, utime
  // field 14 and stime field 15.
  const size_t paren = stat.rfind(')');
  if (paren == std::string::npos) return 0;
  std::vector<std::string> fields = absl::StrSplit(stat.substr(paren + 2), ' ');
  if (fields.size() < 13) return 0;
  const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
  return (std::stod(fields[11]) + std::stod(fields[12])) / ticks;
}

struct Run {
  double genomes_per_second = 0;
  double coordinator_cpu_s = 0;
  double evaluators_cpu_s = 0;
};

// Creates a population and evolves it through `server` until `genomes` are
// evaluated and stored (walker2d, 10 s evaluations, physics 2's defaults).
Run Evolve(const testing::EvodProcess& server,
           const std::vector<testing::EvodProcess>& fleet, int genomes,
           uint64_t seed) {
  client::ChannelOptions options;
  options.connect_timeout = absl::Seconds(10);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
      client::EvoClient::Connect(server.address(), options);
  if (!c.ok()) Die("connecting", c.status());
  const int size = 1000;
  const int generations = std::max(1, genomes / size) - 1;
  double fleet_cpu = 0;
  for (const testing::EvodProcess& e : fleet) fleet_cpu -= CpuSeconds(e.pid());
  const double coordinator_cpu = CpuSeconds(server.pid());
  const Clock::time_point start = Clock::now();
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(size);
  create.set_seed(seed);
  absl::StatusOr<v1::Population> p = (*c)->CreatePopulation(create);
  if (!p.ok()) Die("CreatePopulation", p.status());
  v1::EvolveRequest evolve;
  evolve.set_population(p->name());
  evolve.set_generations(generations);
  absl::Status s = (*c)->Evolve(evolve, [](const auto&) { return true; });
  if (!s.ok()) Die("Evolve", s);
  const double seconds =
      std::chrono::duration<double>(Clock::now() - start).count();
  for (const testing::EvodProcess& e : fleet) fleet_cpu += CpuSeconds(e.pid());
  return {static_cast<double>(size) * (generations + 1) / seconds,
          CpuSeconds(server.pid()) - coordinator_cpu, fleet_cpu};
}

int Main(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis =
          "fleet_bench [--evaluators N] [--evaluator-threads N] "
          "[--workers N] [--in-flight N] [--genomes N]\n",
      .flags = {base::Flag(FLAGS_evaluators, "N"),
                base::Flag(FLAGS_evaluator_threads, "N"),
                base::Flag(FLAGS_workers, "N"),
                base::Flag(FLAGS_in_flight, "N"),
                base::Flag(FLAGS_genomes, "N")},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "fleet_bench");
  const int evaluators = absl::GetFlag(FLAGS_evaluators);
  const int threads = absl::GetFlag(FLAGS_evaluator_threads);
  const int workers = absl::GetFlag(FLAGS_workers);
  const int in_flight = absl::GetFlag(FLAGS_in_flight);
  const int genomes = absl::GetFlag(FLAGS_genomes);
  bench::RequireRange("fleet_bench", "evaluators", evaluators, 1, 16);
  bench::RequireRange("fleet_bench", "evaluator_threads", threads, 1, 64);
  bench::RequireRange("fleet_bench", "workers", workers, 1, 256);
  bench::RequireRange("fleet_bench", "in_flight", in_flight, 1, 256);
  bench::RequireRange("fleet_bench", "genomes", genomes, 1000, 10000000);

  const std::string dir = testing::MakeTempDir();
  std::vector<testing::EvodProcess> fleet;
  std::vector<std::string> addresses;
  for (int i = 0; i < evaluators; ++i) {
    absl::StatusOr<testing::EvodProcess> e =
        testing::EvodProcess::StartEvaluator(threads);
    if (!e.ok()) Die("starting an evaluator", e.status());
    addresses.push_back(e->address());
    fleet.push_back(*std::move(e));
  }
  const std::string target =
      absl::StrCat("ipv4:", absl::StrJoin(addresses, ","));
  absl::StatusOr<testing::EvodProcess> local =
      testing::EvodProcess::Start(dir + "/local.db", workers);
  if (!local.ok()) Die("starting the local coordinator", local.status());
  absl::StatusOr<testing::EvodProcess> remote = testing::EvodProcess::Start(
      dir + "/fleet.db", in_flight, {"--evaluators", target});
  if (!remote.ok()) Die("starting the fleet's coordinator", remote.status());

  std::printf(
      "walker2d, 10 s evaluations, physics version 2, %d genomes a run, on "
      "%u cores\n"
      "local: evod --workers %d;  fleet: evod --evaluators (%d evaluators of "
      "%d thread%s) --workers %d\n\n",
      genomes,
      std::max(1u, static_cast<unsigned>(sysconf(_SC_NPROCESSORS_ONLN))),
      workers, evaluators, threads, threads == 1 ? "" : "s", in_flight);
  Run best_local, best_fleet;
  for (int round = 0; round < 3; ++round) {
    const Run l = Evolve(*local, {}, genomes, 100 + round);
    const Run f = Evolve(*remote, fleet, genomes, 100 + round);
    std::printf("round %d: local %8.0f genomes/s   fleet %8.0f genomes/s\n",
                round + 1, l.genomes_per_second, f.genomes_per_second);
    if (l.genomes_per_second > best_local.genomes_per_second) best_local = l;
    if (f.genomes_per_second > best_fleet.genomes_per_second) best_fleet = f;
  }
  const int measured = std::max(1, genomes / 1000) * 1000;
  std::printf("\n%-52s %12s\n", "Evolve, evaluated and stored (best of 3)",
              "genomes/s");
  std::printf("%-52s %12.0f\n", "local workers", best_local.genomes_per_second);
  std::printf("%-52s %12.0f\n", "evaluator fleet",
              best_fleet.genomes_per_second);
  std::printf(
      "%-52s %11.1f%%   (target >= 85%%)\n", "ratio fleet / local",
      100 * best_fleet.genomes_per_second / best_local.genomes_per_second);
  std::printf("\n%-52s %12s\n", "CPU per genome (the best runs)", "us");
  std::printf("%-52s %12.1f\n", "local coordinator (evaluating too)",
              1e6 * best_local.coordinator_cpu_s / measured);
  std::printf("%-52s %12.1f\n", "fleet coordinator (storing, breeding, RPCs)",
              1e6 * best_fleet.coordinator_cpu_s / measured);
  std::printf("%-52s %12.1f\n", "evaluators, all together",
              1e6 * best_fleet.evaluators_cpu_s / measured);
  std::printf("fleet_bench: done\n");
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

// Several coordinators on one PostgreSQL database (evod --shared-db), against
// one coordinator alone, measured in the same run (issue 14):
//   alone:       one evod on the database, --workers W;
//   shared, one: one evod with --shared-db, --workers W (what leases, the
//                fence and the change notifications cost);
//   shared, two: two evods with --shared-db, --workers W/2 each, each driving
//                the populations made through it (the same cores, split).
// Each run evolves P populations of 1000 walker2d at once (their Evolve
// streams in parallel) until --genomes are evaluated and stored in all; the
// setups alternate, three rounds each, and the best of each is compared, since
// this machine's speed drifts between runs more than the differences.
//
//   build/tests/bench/shared_db_bench [--workers W] [--populations P]
//       [--genomes N] [--rounds R]   (or scripts/bench)
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "client/evo_client.h"
#include "tests/bench/bench_flags.h"
#include "tests/service/evod_process.h"
#include "tests/storage/postgres_server.h"

ABSL_FLAG(int, workers, 2, "evaluation threads in all, per setup");
ABSL_FLAG(int, populations, 2, "populations evolved at once");
ABSL_FLAG(int, genomes, 12000, "genomes per measured run, in all");
ABSL_FLAG(int, rounds, 3, "rounds of the three setups");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

[[noreturn]] void Die(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "shared_db_bench: %s: %s\n", what.c_str(),
               status.ToString().c_str());
  std::exit(1);
}

std::unique_ptr<client::EvoClient> Connect(const std::string& address) {
  client::ChannelOptions options;
  options.connect_timeout = absl::Seconds(10);
  options.default_timeout = absl::Minutes(30);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
      client::EvoClient::Connect(address, options);
  if (!c.ok()) Die("connecting", c.status());
  return *std::move(c);
}

// The coordinators of one setup, on a fresh database.
std::vector<testing::EvodProcess> StartSetup(int coordinators, bool shared,
                                             int workers) {
  absl::StatusOr<std::string> db = testing::NewPostgresDatabase();
  if (!db.ok()) Die("making a database", db.status());
  std::vector<testing::EvodProcess> servers;
  for (int i = 0; i < coordinators; ++i) {
    std::vector<std::string> extra;
    if (shared) extra = {"--shared-db"};
    absl::StatusOr<testing::EvodProcess> s = testing::EvodProcess::Start(
        testing::PostgresUri(*db), std::max(1, workers / coordinators), extra);
    if (!s.ok()) Die("starting evod", s.status());
    servers.push_back(*std::move(s));
  }
  return servers;
}

// Evolves `populations` populations at once, population i made and evolved
// through coordinator i % servers; genomes per second in all, or the first
// error (the caller stops the servers).
absl::StatusOr<double> Run(const std::vector<testing::EvodProcess>& servers,
                           int populations, int genomes, uint64_t seed) {
  const int size = 1000;  // genomes: populations * size * (generations + 1)
  const int per_population = std::max(1, genomes / populations);
  const int generations = std::max(1, per_population / size - 1);
  const Clock::time_point start = Clock::now();
  std::vector<std::thread> runs;
  std::vector<absl::Status> errors(static_cast<size_t>(populations));
  for (int i = 0; i < populations; ++i) {
    runs.emplace_back([&, i] {
      absl::Status& error = errors[static_cast<size_t>(i)];
      std::unique_ptr<client::EvoClient> c =
          Connect(servers[static_cast<size_t>(i) % servers.size()].address());
      v1::CreatePopulationRequest create;
      create.set_species("walker2d");
      create.set_size(size);
      create.set_seed(seed + static_cast<uint64_t>(i));
      absl::StatusOr<v1::Population> p = c->CreatePopulation(create);
      if (!p.ok()) {
        error = p.status();
        return;
      }
      v1::EvolveRequest evolve;
      evolve.set_population(p->name());
      evolve.set_generations(generations);
      error = c->Evolve(evolve, [](const auto&) { return true; });
    });
  }
  for (std::thread& t : runs) t.join();
  for (const absl::Status& error : errors) {
    if (!error.ok()) return error;
  }
  const double seconds =
      std::chrono::duration<double>(Clock::now() - start).count();
  return static_cast<double>(populations) * size * (generations + 1) / seconds;
}

int Main(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis =
          "shared_db_bench [--workers W] [--populations P] [--genomes N] "
          "[--rounds R]\n",
      .flags = {base::Flag(FLAGS_workers, "W"),
                base::Flag(FLAGS_populations, "P"),
                base::Flag(FLAGS_genomes, "N"), base::Flag(FLAGS_rounds, "R")},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "shared_db_bench");
  const int workers = absl::GetFlag(FLAGS_workers);
  const int populations = absl::GetFlag(FLAGS_populations);
  const int genomes = absl::GetFlag(FLAGS_genomes);
  const int rounds = absl::GetFlag(FLAGS_rounds);
  bench::RequireRange("shared_db_bench", "workers", workers, 2, 256);
  bench::RequireRange("shared_db_bench", "populations", populations, 1, 64);
  bench::RequireRange("shared_db_bench", "genomes", genomes, 2000 * populations,
                      10000000);
  bench::RequireRange("shared_db_bench", "rounds", rounds, 1, 20);

  const std::vector<testing::EvodProcess> alone = StartSetup(1, false, workers);
  const std::vector<testing::EvodProcess> shared_one =
      StartSetup(1, true, workers);
  const std::vector<testing::EvodProcess> shared_two =
      StartSetup(2, true, workers);
  std::printf(
      "walker2d, 10 s evaluations, physics version 2, %d populations of 1000 "
      "evolved at once, %d genomes a run, %d workers in all, on %ld cores; "
      "PostgreSQL 15 on a unix socket of this machine\n\n",
      populations, genomes, workers, sysconf(_SC_NPROCESSORS_ONLN));
  double best[3] = {0, 0, 0};
  const char* const names[3] = {"alone", "shared, one", "shared, two"};
  for (int round = 0; round < rounds; ++round) {
    const uint64_t seed = 1000 + 100 * static_cast<uint64_t>(round);
    const std::vector<testing::EvodProcess>* setups[3] = {&alone, &shared_one,
                                                          &shared_two};
    double rates[3];
    for (int i = 0; i < 3; ++i) {
      const absl::StatusOr<double> rate =
          Run(*setups[i], populations, genomes, seed);
      if (!rate.ok()) {
        // Returning stops the servers (their destructors).
        std::fprintf(stderr, "shared_db_bench: %s: %s\n", names[i],
                     rate.status().ToString().c_str());
        return 1;
      }
      rates[i] = *rate;
    }
    std::printf("round %d:", round + 1);
    for (int i = 0; i < 3; ++i) {
      std::printf("  %s %7.0f", names[i], rates[i]);
      best[i] = std::max(best[i], rates[i]);
    }
    std::printf(" genomes/s\n");
  }
  std::printf("\n%-62s %10s %8s\n",
              "Evolve, evaluated and stored (best of the rounds)", "genomes/s",
              "ratio");
  std::printf("%-62s %10.0f %8s\n", "one coordinator alone", best[0], "1.00");
  std::printf("%-62s %10.0f %8.2f\n",
              "one coordinator, --shared-db (leases, fence, notifications)",
              best[1], best[1] / best[0]);
  std::printf("%-62s %10.0f %8.2f\n",
              "two coordinators, --shared-db, half the workers each", best[2],
              best[2] / best[0]);
  std::printf("shared_db_bench: done\n");
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

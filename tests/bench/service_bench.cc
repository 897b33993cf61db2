// End-to-end figures of evod on loopback, each printed next to what it is
// compared with, measured in the same run:
//   1. evaluated-and-stored genomes per second through Evolve, against the
//      in-process evaluation rate (LocalEvaluator, same worker count);
//   2. Mutate round-trip latency, p50 / p99, idle and while an Evolve of
//      1,000 walkers keeps the workers busy;
//   3. listing a 10,000-genome population in one stream (StreamGenomes) and
//      page by page.
//
//   build/tests/bench/service_bench [--workers N] [--genomes N]   (or
//   scripts/bench)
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
#include "tests/bench/bench_flags.h"
#include "client/evo_client.h"
#include "server/evolution/breeding.h"
#include "server/service/evaluator.h"
#include "server/sim/settings.h"
#include "tests/service/evod_process.h"

ABSL_FLAG(int, workers, 2, "evod's evaluation threads");
ABSL_FLAG(int, genomes, 6000, "genomes per measured run");
ABSL_FLAG(int, list_rounds, 0,
          "only list a 10,000-genome population this many times (profiling)");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

[[noreturn]] void Die(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "service_bench: %s: %s\n", what.c_str(),
               status.ToString().c_str());
  std::exit(1);
}

// Evaluations per second of walkers with these genes on `workers` threads, in
// process, in batches of 16 as the engine's workers take them, with the
// settings a population created without any gets (physics version 2's
// defaults), as the Evolve it is compared with.
double InProcessRateOf(int workers,
                       const std::vector<std::vector<double>>& genes) {
  const int genomes = static_cast<int>(genes.size());
  service::LocalEvaluator evaluator;
  const Clock::time_point start = Clock::now();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) {
    threads.emplace_back([&, w] {
      for (int first = w * 16; first < genomes; first += workers * 16) {
        std::vector<service::EvaluationRequest> batch;
        for (int i = first; i < std::min(genomes, first + 16); ++i) {
          batch.push_back(
              {"walker2d", genes[static_cast<size_t>(i)],
               sim::DefaultSettings(sim::kLatestPhysicsVersion)});
        }
        evaluator.EvaluateBatch(batch);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  return genomes / Seconds(start);
}

// InProcessRateOf `genomes` random walkers (generation 0's kind).
double InProcessRate(int workers, int genomes) {
  std::vector<std::vector<double>> genes;
  for (evolution::Offspring& o : evolution::RandomGeneration(17, genomes, 4242))
    genes.push_back(std::move(o.genes));
  return InProcessRateOf(workers, genes);
}

// Evaluations per second through one BatchEvaluate stream of `genomes` random
// walkers (the same genomes and settings as InProcessRate), the client
// writing ahead of the answers as BatchEvaluateAll does.
double StreamRate(client::EvoClient* c, int genomes) {
  std::vector<evolution::Offspring> population =
      evolution::RandomGeneration(17, genomes, 4242);
  std::vector<v1::EvaluateRequest> requests(static_cast<size_t>(genomes));
  for (size_t i = 0; i < requests.size(); ++i) {
    requests[i].set_species("walker2d");
    for (double g : population[i].genes) requests[i].add_genes(g);
    requests[i].set_tag(i);
  }
  const Clock::time_point start = Clock::now();
  absl::StatusOr<std::vector<v1::EvaluateResponse>> responses =
      c->BatchEvaluateAll(requests);
  const double seconds = Seconds(start);
  if (!responses.ok()) Die("BatchEvaluate", responses.status());
  for (const v1::EvaluateResponse& r : *responses) {
    if (r.error_code() != 0) Die("BatchEvaluate", absl::InternalError(r.error_message()));
  }
  return genomes / seconds;
}

// The genes of every genome of `population`, all generations.
std::vector<std::vector<double>> GenesOf(client::EvoClient* c,
                                         const std::string& population) {
  v1::ListGenomesRequest all;
  all.set_population(population);
  all.set_page_size(1000);
  absl::StatusOr<std::vector<v1::Genome>> listed = c->ListAllGenomes(all);
  if (!listed.ok()) Die("ListGenomes", listed.status());
  std::vector<std::vector<double>> genes;
  for (const v1::Genome& g : *listed) {
    genes.emplace_back(g.genes().begin(), g.genes().end());
  }
  return genes;
}

v1::Population Create(client::EvoClient* c, int size, uint64_t seed) {
  v1::CreatePopulationRequest request;
  request.set_species("walker2d");
  request.set_size(size);
  request.set_seed(seed);
  absl::StatusOr<v1::Population> p = c->CreatePopulation(request);
  if (!p.ok()) Die("CreatePopulation", p.status());
  return *p;
}

void WaitIdle(client::EvoClient* c, const std::string& population) {
  v1::WatchEvolutionRequest request;
  request.set_population(population);
  absl::Status s = c->WatchEvolution(request, [](const auto&) { return true; });
  if (!s.ok()) Die("WatchEvolution", s);
}

// Genomes evaluated and stored per second: create + `generations` more, all
// through the server, timed until the last generation is fully evaluated.
double EndToEndRate(client::EvoClient* c, int size, int generations,
                    std::string* population = nullptr) {
  const Clock::time_point start = Clock::now();
  const v1::Population p = Create(c, size, 7);
  if (population != nullptr) *population = p.name();
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(generations);
  absl::Status s = c->Evolve(evolve, [](const auto&) { return true; });
  if (!s.ok()) Die("Evolve", s);
  return static_cast<double>(size) * (generations + 1) / Seconds(start);
}

struct Latency {
  double p50_ms, p99_ms, max_ms;
};

Latency Percentiles(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[ms.size() * 99 / 100], ms.back()};
}

// GetGenome round trips: a read-only call, the floor under Mutate's latency.
Latency GetLatency(client::EvoClient* c, const std::string& genome, int calls) {
  std::vector<double> ms;
  v1::GetGenomeRequest request;
  request.set_name(genome);
  for (int i = 0; i < calls; ++i) {
    const Clock::time_point start = Clock::now();
    absl::StatusOr<v1::Genome> g = c->GetGenome(request);
    ms.push_back(Seconds(start) * 1e3);
    if (!g.ok()) Die("GetGenome", g.status());
  }
  return Percentiles(ms);
}

// Mutate round trips on a small population. With `busy` set, an Evolve of
// that population runs meanwhile on another connection (the workers busy
// with bulk evaluation), and is cancelled afterwards.
Latency MutateLatency(client::EvoClient* c, int calls, std::string* some_genome,
                      client::EvoClient* busy_client = nullptr,
                      const std::string& busy = "") {
  const v1::Population p = Create(c, 20, 9);
  WaitIdle(c, p.name());
  v1::ListGenomesRequest list;
  list.set_population(p.name());
  absl::StatusOr<v1::ListGenomesResponse> genomes = c->ListGenomes(list);
  if (!genomes.ok()) Die("ListGenomes", genomes.status());
  *some_genome = genomes->genomes(0).name();
  std::atomic<bool> stop{false};
  std::thread evolve;
  if (busy_client != nullptr) {
    evolve = std::thread([&] {
      v1::EvolveRequest request;
      request.set_population(busy);
      request.set_generations(10000);  // until cancelled below
      (void)busy_client->Evolve(request,
                                [&](const auto&) { return !stop.load(); });
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  std::vector<double> ms;
  for (int i = 0; i < calls; ++i) {
    v1::MutateRequest request;
    request.set_parent(genomes->genomes(i % genomes->genomes_size()).name());
    const Clock::time_point start = Clock::now();
    absl::StatusOr<v1::MutateResponse> child = c->Mutate(request);
    ms.push_back(Seconds(start) * 1e3);
    if (!child.ok()) Die("Mutate", child.status());
  }
  if (busy_client != nullptr) {
    stop = true;
    v1::CancelEvolutionRequest cancel;
    cancel.set_population(busy);
    absl::StatusOr<v1::Population> cancelled = c->CancelEvolution(cancel);
    if (!cancelled.ok()) Die("CancelEvolution", cancelled.status());
    evolve.join();
  }
  return Percentiles(ms);
}

// Total time to page through a population of `size` genomes, `page_size` at a
// time.
// How ListAll reads: StreamGenomes, or a ListGenomes call per page.
enum class Listing { kStream, kByPage };

double ListAll(client::EvoClient* c, const std::string& population,
               int page_size, v1::GenomeOrder order, Listing how,
               size_t* count) {
  v1::ListGenomesRequest request;
  request.set_population(population);
  request.set_page_size(page_size);
  request.set_order(order);
  const Clock::time_point start = Clock::now();
  absl::StatusOr<std::vector<v1::Genome>> all =
      how == Listing::kStream ? c->ListAllGenomes(request)
                              : c->ListAllGenomesByPage(request);
  const double seconds = Seconds(start);
  if (!all.ok()) Die("ListGenomes", all.status());
  *count = all->size();
  return seconds;
}

int Main(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "service_bench [--workers N] [--genomes N]\n",
      .flags = {base::Flag(FLAGS_workers, "N"), base::Flag(FLAGS_genomes, "N"),
                base::Flag(FLAGS_list_rounds, "N")},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "service_bench");
  const int workers = absl::GetFlag(FLAGS_workers);
  const int genomes = absl::GetFlag(FLAGS_genomes);
  bench::RequireRange("service_bench", "workers", workers, 1, 256);
  bench::RequireRange("service_bench", "genomes", genomes, 1, 10000000);
  const std::string dir = testing::MakeTempDir();
  absl::StatusOr<testing::EvodProcess> server = testing::EvodProcess::Start(
      dir + "/bench.db", workers, {}, testing::Auth::kInsecureNoAuth);
  if (!server.ok()) Die("starting evod", server.status());
  client::ChannelOptions options;
  options.connect_timeout = absl::Seconds(10);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
      client::EvoClient::Connect(server->address(), options);
  if (!c.ok()) Die("connecting", c.status());

  if (absl::GetFlag(FLAGS_list_rounds) > 0) {
    // Listing only, round after round: for profiling the listing path.
    const v1::Population big = Create(c->get(), 10000, 11);
    WaitIdle(c->get(), big.name());
    for (int round = 0; round < absl::GetFlag(FLAGS_list_rounds); ++round) {
      // Each round alternates which goes first (the first is the colder).
      const Listing first =
          round % 2 == 0 ? Listing::kStream : Listing::kByPage;
      const Listing second =
          first == Listing::kStream ? Listing::kByPage : Listing::kStream;
      for (Listing how : {first, second}) {
        size_t count = 0;
        const double seconds =
            ListAll(c->get(), big.name(), 1000, v1::BY_ID, how, &count);
        std::printf("list %zu genomes, 1000 per page, by id, %s: %.1f ms\n",
                    count, how == Listing::kStream ? "streamed" : "by page",
                    seconds * 1e3);
      }
    }
    std::printf("service_bench: done\n");
    return 0;
  }
  std::printf(
      "evod on %s, %d workers, walker2d, 10 s evaluations, physics version 2 "
      "on both sides\n\n",
      server->address().c_str(), workers);
  // Alternate the two, three rounds each, and compare the best of each: this
  // machine's speed drifts between runs more than the difference measured.
  const int size = 1000, generations = genomes / size - 1;
  // Evolved walkers cost more to simulate than random ones (more contacts,
  // more of version 2's retries): the same genomes the Evolve evaluated, in
  // process, are the fair measure of what evod's storing and serving cost.
  // Each round measures all four side by side.
  double local = 0, remote = 0, stream = 0, local_same = 0;
  for (int round = 0; round < 3; ++round) {
    local = std::max(local, InProcessRate(workers, genomes));
    std::string evolved;
    remote =
        std::max(remote, EndToEndRate(c->get(), size, generations, &evolved));
    local_same =
        std::max(local_same, InProcessRateOf(workers, GenesOf(c->get(), evolved)));
    stream = std::max(stream, StreamRate(c->get(), genomes));
  }
  std::printf("%-44s %12s\n", "throughput (best of 3 rounds each)",
              "genomes/s");
  std::printf("%-44s %12.0f\n", "in-process evaluation (LocalEvaluator)",
              local);
  std::printf("%-44s %12.0f\n", "through evod: Evolve, evaluated and stored",
              remote);
  std::printf("%-44s %11.1f%%\n", "ratio", 100 * remote / local);
  std::printf("%-44s %12.0f\n", "in-process, the genomes Evolve evaluated",
              local_same);
  std::printf("%-44s %11.1f%%   (target >= 90%%)\n", "Evolve's ratio to that",
              100 * remote / local_same);
  std::printf("%-44s %12.0f\n", "one BatchEvaluate stream (not stored)",
              stream);
  std::printf("%-44s %11.1f%%   (target >= 90%%)\n\n", "ratio",
              100 * stream / local);

  std::string genome;
  const Latency mutate = MutateLatency(c->get(), 2000, &genome);
  absl::StatusOr<std::unique_ptr<client::EvoClient>> evolver =
      client::EvoClient::Connect(server->address(), options);
  if (!evolver.ok()) Die("connecting", evolver.status());
  const v1::Population busy = Create(c->get(), 1000, 13);
  WaitIdle(c->get(), busy.name());
  const Latency under_evolve =
      MutateLatency(c->get(), 2000, &genome, evolver->get(), busy.name());
  const Latency get = GetLatency(c->get(), genome, 2000);
  std::printf("%-44s %8.3f ms p50  %8.3f ms p99  %8.3f ms max\n",
              "Mutate round trip (2000 calls)", mutate.p50_ms, mutate.p99_ms,
              mutate.max_ms);
  std::printf(
      "%-44s %8.3f ms p50  %8.3f ms p99  %8.3f ms max   (target p99 < 1 ms)\n",
      "Mutate round trip while an Evolve runs", under_evolve.p50_ms,
      under_evolve.p99_ms, under_evolve.max_ms);
  std::printf("%-44s %8.3f ms p50  %8.3f ms p99  %8.3f ms max\n\n",
              "GetGenome round trip (2000 calls)", get.p50_ms, get.p99_ms,
              get.max_ms);

  const v1::Population big = Create(c->get(), 10000, 11);
  WaitIdle(c->get(), big.name());
  // The first listing of this process comes first: the client touches fresh
  // memory for every genome then, which on this VM costs about 10 us a 4 KiB
  // page (half of that listing's time); later ones reuse what it freed.
  for (Listing how : {Listing::kStream, Listing::kByPage}) {
    for (int page_size : {1000, 100}) {
      for (v1::GenomeOrder order : {v1::BY_ID, v1::BY_FITNESS}) {
        size_t count = 0;
        const double seconds =
            ListAll(c->get(), big.name(), page_size, order, how, &count);
        std::printf(
            "list %zu genomes, %-9s %4d per page, %-10s %8.1f ms in all   "
            "(target < 30 ms)\n",
            count, how == Listing::kStream ? "streamed," : "by page,",
            page_size, order == v1::BY_ID ? "by id" : "by fitness",
            seconds * 1e3);
      }
    }
  }
  std::printf("service_bench: done\n");
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

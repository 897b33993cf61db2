// A bounded load test of a real evod on loopback: --clients concurrent
// clients, each a thread with its own channel (its own TCP connection: a
// local subchannel pool per channel) and its own seeded RNG, loop for
// --seconds over a fixed mix of Evaluate, SubmitGenomes, Mutate, ListGenomes,
// GetTrace and Vote (on a breeding session's brood). Prints per operation the
// count, requests per second, p50 / p99 / max latency and errors (every
// non-OK status is one: the mix never advances the generation, so no vote can
// legitimately fail), evod's VmRSS sampled every second, and the lines of
// evod's stderr mentioning busy or locked. Exits 1 on any error or such line,
// so a short run is the ctest smoke test; timings are printed, never checked.
//
// With --users N (N >= 1) evod checks API tokens: N users are made with
// `evod user add` before it starts, client i calls as user i % N, each user
// submits to, mutates, lists and traces its own population, and all vote in
// one session on user 0's population (the others invited as breeders). So
// every call also pays for its token lookup and each user's own queue quota.
// Without it (the default, 0) evod runs --insecure-no-auth as one user.
//
//   build/tests/bench/load_bench [--clients 100] [--seconds 60] [--workers 2]
//                                [--users 0] [--max-requests 200000]
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "client/evo_client.h"
#include "tests/bench/bench_flags.h"
#include "grpc/grpc.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "tests/service/evod_process.h"

ABSL_FLAG(int, clients, 100, "concurrent clients");
ABSL_FLAG(double, seconds, 60, "how long the load runs");
ABSL_FLAG(int, workers, 2, "evod's evaluation threads");
ABSL_FLAG(int, users, 0,
          "users with tokens the clients share (0: --insecure-no-auth)");
ABSL_FLAG(int64_t, max_requests, 200000,
          "requests per client at most: a bound besides the deadline");

namespace evo {
namespace {

namespace v1 = ::evo::v1;
using Clock = std::chrono::steady_clock;

constexpr int kGenes = 17;              // walker2d
constexpr int kPopulationSize = 40;     // generation 0: parents, traces, votes
constexpr double kEvalSeconds = 2.0;    // every evaluation's simulated time
constexpr double kTraceFrameRate = 10;  // GetTrace's (low) frame rate
constexpr int kListPageSize = 50;

struct Flags {
  int clients = 100;
  double seconds = 60;
  int workers = 2;
  int64_t max_requests = 200000;  // per client: a bound besides the deadline
  int users = 0;                  // 0: --insecure-no-auth
};

[[noreturn]] void Die(const std::string& what, const absl::Status& status) {
  std::fprintf(stderr, "load_bench: %s: %s\n", what.c_str(),
               status.ToString().c_str());
  std::exit(1);
}

Flags ParseFlags(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "load_bench [flags]\n",
      .flags = {base::Flag(FLAGS_clients, "N"), base::Flag(FLAGS_seconds, "S"),
                base::Flag(FLAGS_workers, "N"), base::Flag(FLAGS_users, "N"),
                base::Flag(FLAGS_max_requests, "N")},
      .max_positional = 0,
      .epilogue = "",
  };
  bench::ParseBenchFlags(line, argc, argv, "load_bench");
  Flags flags;
  flags.clients = absl::GetFlag(FLAGS_clients);
  flags.seconds = absl::GetFlag(FLAGS_seconds);
  flags.workers = absl::GetFlag(FLAGS_workers);
  flags.users = absl::GetFlag(FLAGS_users);
  flags.max_requests = absl::GetFlag(FLAGS_max_requests);
  bench::RequireRange("load_bench", "clients", flags.clients, 1, 10000);
  bench::RequireRange("load_bench", "workers", flags.workers, 1, 256);
  bench::RequireRange("load_bench", "users", flags.users, 0, 1000);
  bench::RequireRange("load_bench", "max_requests", flags.max_requests, 1,
                      int64_t{1} << 40);
  if (!(flags.seconds > 0)) {
    Die("--seconds", absl::InvalidArgumentError("must be above 0"));
  }
  return flags;
}

// ---------------------------------------------------------------------------
// The operations and what each client records of them.

enum Op { kEvaluate, kSubmit, kMutate, kList, kTrace, kVote, kOpCount };
constexpr const char* kOpNames[kOpCount] = {
    "Evaluate", "SubmitGenomes", "Mutate", "ListGenomes", "GetTrace", "Vote"};
// Relative weights of the mix, in Op order.
constexpr int kOpWeights[kOpCount] = {20, 15, 15, 20, 10, 20};

struct OpStats {
  std::vector<float> latency_ms;
  std::map<std::string, int64_t> errors;  // by status code name
};

struct ClientStats {
  OpStats ops[kOpCount];
};

// One user's part: its token ("" without authentication), its population
// and that population's generation 0 (evaluated).
struct UserTarget {
  std::string token;
  std::string population;
  std::vector<std::string> genomes;
};

// What the clients share, read-only: names made during setup.
struct Target {
  std::string address;
  std::vector<UserTarget> users;  // at least one
  std::string session;            // on users[0]'s population
};

v1::SimulationSettings ShortSettings() {
  v1::SimulationSettings settings;
  settings.set_duration_s(kEvalSeconds);
  settings.set_frame_rate(kTraceFrameRate);
  return settings;
}

// A client on its own TCP connection: without a local subchannel pool,
// channels to the same target would share one connection.
std::unique_ptr<client::EvoClient> NewClient(const std::string& address,
                                             const std::string& token) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(64 << 20);
  std::shared_ptr<grpc::Channel> channel = grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args);
  if (!channel->WaitForConnected(std::chrono::system_clock::now() +
                                 std::chrono::seconds(30))) {
    Die("connecting to " + address, absl::UnavailableError("not ready"));
  }
  client::ChannelOptions options;
  options.default_timeout = absl::Seconds(30);
  options.bearer_token = token;
  return std::make_unique<client::EvoClient>(std::move(channel), options);
}

// One request of kind `op`; OK or the call's error (a well-formed but wrong
// answer is DATA_LOSS).
class Requester {
 public:
  Requester(const Target& target, size_t user, uint64_t seed)
      : target_(target),
        mine_(target.users[user]),
        client_(NewClient(target.address, mine_.token)),
        rng_(seed) {}

  absl::Status Run(Op op) {
    switch (op) {
      case kEvaluate:
        return Evaluate();
      case kSubmit:
        return Submit();
      case kMutate:
        return Mutate();
      case kList:
        return List();
      case kTrace:
        return Trace();
      case kVote:
        return Vote();
      case kOpCount:
        break;
    }
    return absl::InternalError("no such op");
  }

  std::mt19937_64& rng() { return rng_; }

 private:
  void RandomGenes(google::protobuf::RepeatedField<double>* genes) {
    std::uniform_real_distribution<double> gene(0.0, 1.0);
    for (int i = 0; i < kGenes; ++i) genes->Add(gene(rng_));
  }
  // A genome of the caller's own population (parents, traces).
  const std::string& SomeGenome() {
    return mine_.genomes[rng_() % mine_.genomes.size()];
  }
  // A genome of the session's brood (votes).
  const std::string& SomeBroodGenome() {
    const std::vector<std::string>& brood = target_.users[0].genomes;
    return brood[rng_() % brood.size()];
  }
  static absl::Status Check(bool ok, const char* what) {
    return ok ? absl::OkStatus() : absl::DataLossError(what);
  }

  absl::Status Evaluate() {
    v1::EvaluateRequest request;
    request.set_species("walker2d");
    RandomGenes(request.mutable_genes());
    *request.mutable_settings() = ShortSettings();
    absl::StatusOr<v1::EvaluateResponse> r = client_->Evaluate(request);
    if (!r.ok()) return r.status();
    return Check(r->metrics().steps() == 240, "Evaluate: wrong step count");
  }
  absl::Status Submit() {
    v1::SubmitGenomesRequest request;
    request.set_population(mine_.population);
    const int count = 1 + static_cast<int>(rng_() % 4);
    for (int i = 0; i < count; ++i) {
      RandomGenes(request.add_genomes()->mutable_genes());
    }
    absl::StatusOr<v1::SubmitGenomesResponse> r =
        client_->SubmitGenomes(request);
    if (!r.ok()) return r.status();
    return Check(r->genomes_size() == count, "SubmitGenomes: wrong count");
  }
  absl::Status Mutate() {
    v1::MutateRequest request;
    request.set_parent(SomeGenome());
    absl::StatusOr<v1::MutateResponse> r = client_->Mutate(request);
    if (!r.ok()) return r.status();
    return Check(r->children_size() == 1, "Mutate: wrong count");
  }
  absl::Status List() {
    v1::ListGenomesRequest request;
    request.set_population(mine_.population);
    request.set_page_size(kListPageSize);
    request.set_order(rng_() % 2 == 0 ? v1::BY_ID : v1::BY_FITNESS);
    absl::StatusOr<v1::ListGenomesResponse> r = client_->ListGenomes(request);
    if (!r.ok()) return r.status();
    return Check(r->genomes_size() > 0, "ListGenomes: empty page");
  }
  absl::Status Trace() {
    v1::GetTraceRequest request;
    request.set_genome(SomeGenome());
    request.set_frame_rate(kTraceFrameRate);
    absl::StatusOr<client::Trace> r = client_->FetchTrace(request);
    if (!r.ok()) return r.status();
    return Check(r->header.frame_count() >= kEvalSeconds * kTraceFrameRate,
                 "GetTrace: too few frames");
  }
  absl::Status Vote() {
    v1::VoteRequest request;
    request.set_session(target_.session);
    request.set_genome(SomeBroodGenome());
    request.set_value(rng_() % 2 == 0 ? 1 : -1);
    return client_->Vote(request).status();
  }

  const Target& target_;
  const UserTarget& mine_;
  std::unique_ptr<client::EvoClient> client_;
  std::mt19937_64 rng_;
};

// Loops until the deadline (or max_requests), recording every latency.
void ClientLoop(Requester* requester, Clock::time_point deadline,
                int64_t max_requests, ClientStats* stats) {
  std::discrete_distribution<int> pick(std::begin(kOpWeights),
                                       std::end(kOpWeights));
  for (int64_t n = 0; n < max_requests && Clock::now() < deadline; ++n) {
    const Op op = static_cast<Op>(pick(requester->rng()));
    const Clock::time_point start = Clock::now();
    const absl::Status status = requester->Run(op);
    const std::chrono::duration<float, std::milli> took = Clock::now() - start;
    OpStats& s = stats->ops[op];
    s.latency_ms.push_back(took.count());
    if (!status.ok()) {
      const std::string code = absl::StatusCodeToString(status.code());
      if (s.errors[code]++ == 0) {
        std::fprintf(stderr, "load_bench: %s: %s\n", kOpNames[op],
                     status.ToString().c_str());
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Setup: the server, a population with an evaluated generation 0, a session.

// Starts evod with its stderr going to `stderr_path` (the child inherits our
// stderr, so ours points there while it starts).
testing::EvodProcess StartEvod(const std::string& dir, int workers, bool auth,
                               const std::string& stderr_path) {
  const int file =
      open(stderr_path.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0644);
  const int saved = dup(STDERR_FILENO);
  if (file < 0 || saved < 0) Die("stderr file", absl::InternalError(""));
  dup2(file, STDERR_FILENO);
  // Without tokens every client is the one anonymous user, whose concurrent
  // Evaluates would pass evod's per-user bound (8): lift it, this measures
  // throughput, not the bound.
  std::vector<std::string> extra;
  if (!auth) extra = {"--max-evaluations-per-user", "100000"};
  absl::StatusOr<testing::EvodProcess> server = testing::EvodProcess::Start(
      dir + "/load.db", workers, extra,
      auth ? testing::Auth::kRequired : testing::Auth::kInsecureNoAuth);
  dup2(saved, STDERR_FILENO);
  close(saved);
  close(file);
  if (!server.ok()) Die("starting evod", server.status());
  return *std::move(server);
}

// `evod user add u0 .. u{n-1}` on the database before evod starts: the tokens.
std::vector<std::string> AddUsers(const std::string& db, int n) {
  std::vector<std::string> tokens;
  for (int k = 0; k < n; ++k) {
    testing::CommandResult added = testing::RunCommand(
        {testing::EvodPath(), "user", "add", absl::StrCat("u", k), "--db", db,
         "--create"});
    if (added.exit_code != 0) {
      Die("evod user add", absl::InternalError(added.err));
    }
    tokens.push_back(
        std::string(absl::StripTrailingAsciiWhitespace(added.out)));
  }
  return tokens;
}

// A population of `user`'s, with its generation 0 evaluated.
UserTarget PreparePopulation(const std::string& address,
                             const std::string& token, uint64_t seed) {
  std::unique_ptr<client::EvoClient> c = NewClient(address, token);
  UserTarget user{token, "", {}};
  v1::CreatePopulationRequest create;
  create.set_species("walker2d");
  create.set_size(kPopulationSize);
  create.set_seed(seed);
  create.set_display_name("load_bench");
  *create.mutable_settings() = ShortSettings();
  absl::StatusOr<v1::Population> p = c->CreatePopulation(create);
  if (!p.ok()) Die("CreatePopulation", p.status());
  user.population = p->name();
  v1::WatchEvolutionRequest watch;
  watch.set_population(p->name());
  absl::Status idle =
      c->WatchEvolution(watch, [](const auto&) { return true; });
  if (!idle.ok()) Die("WatchEvolution", idle);
  v1::ListGenomesRequest list;
  list.set_population(p->name());
  list.set_page_size(kPopulationSize);
  absl::StatusOr<v1::ListGenomesResponse> genomes = c->ListGenomes(list);
  if (!genomes.ok()) Die("ListGenomes", genomes.status());
  for (const v1::Genome& g : genomes->genomes()) {
    if (g.state() != v1::DONE) {
      Die("setup", absl::InternalError(g.name() + " not evaluated"));
    }
    user.genomes.push_back(g.name());
  }
  if (user.genomes.size() != kPopulationSize) {
    Die("setup", absl::InternalError("generation 0 is incomplete"));
  }
  return user;
}

// Every user's population, and a session on user 0's with every user a
// breeder.
Target Prepare(const std::string& address,
               const std::vector<std::string>& tokens) {
  Target target{address, {}, ""};
  for (size_t k = 0; k < tokens.size(); ++k) {
    target.users.push_back(PreparePopulation(address, tokens[k], 11 + k));
  }
  std::unique_ptr<client::EvoClient> owner = NewClient(address, tokens[0]);
  v1::CreateSessionRequest session;
  session.set_population(target.users[0].population);
  absl::StatusOr<v1::Session> s = owner->CreateSession(session);
  if (!s.ok()) Die("CreateSession", s.status());
  target.session = s->name();
  for (size_t k = 1; k < tokens.size(); ++k) {
    v1::InviteToSessionRequest invite;
    invite.set_session(s->name());
    invite.set_user(absl::StrCat("u", k));
    invite.set_role(v1::BREEDER);
    absl::StatusOr<v1::Session> invited = owner->InviteToSession(invite);
    if (!invited.ok()) Die("InviteToSession", invited.status());
  }
  return target;
}

// ---------------------------------------------------------------------------
// Watching the server: VmRSS every second, stderr at the end.

int64_t VmRssKb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (absl::StartsWith(line, "VmRSS:")) {
      int64_t kb = 0;
      std::string digits;
      for (char ch : line) {
        if (absl::ascii_isdigit(static_cast<unsigned char>(ch))) digits += ch;
      }
      return absl::SimpleAtoi(digits, &kb) ? kb : -1;
    }
  }
  return -1;
}

int64_t FileBytes(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : 0;
}

std::vector<std::string> BusyLines(const std::string& stderr_path) {
  std::ifstream in(stderr_path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    const std::string lower = absl::AsciiStrToLower(line);
    if (absl::StrContains(lower, "busy") ||
        absl::StrContains(lower, "locked")) {
      lines.push_back(line);
    }
  }
  return lines;
}

// ---------------------------------------------------------------------------
// The report.

struct Summary {
  int64_t count = 0, errors = 0;
  double p50 = 0, p99 = 0, max = 0;
};

Summary Summarize(std::vector<float> ms, int64_t errors) {
  Summary s;
  s.count = static_cast<int64_t>(ms.size());
  s.errors = errors;
  if (ms.empty()) return s;
  std::sort(ms.begin(), ms.end());
  s.p50 = ms[ms.size() / 2];
  s.p99 = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  s.max = ms.back();
  return s;
}

void PrintRow(const char* name, const Summary& s, double seconds) {
  std::printf("%-14s %9lld %9.1f %9.2f %9.2f %9.1f %7lld\n", name,
              static_cast<long long>(s.count), s.count / seconds, s.p50, s.p99,
              s.max, static_cast<long long>(s.errors));
}

// Prints the table; returns the total number of errors.
int64_t Report(const std::vector<ClientStats>& clients, double seconds) {
  std::printf("%-14s %9s %9s %9s %9s %9s %7s\n", "op", "count", "req/s",
              "p50 ms", "p99 ms", "max ms", "errors");
  std::vector<float> all;
  std::map<std::string, int64_t> codes;
  int64_t total_errors = 0;
  for (int op = 0; op < kOpCount; ++op) {
    std::vector<float> ms;
    int64_t errors = 0;
    for (const ClientStats& c : clients) {
      const OpStats& s = c.ops[op];
      ms.insert(ms.end(), s.latency_ms.begin(), s.latency_ms.end());
      for (const auto& [code, n] : s.errors) {
        errors += n;
        codes[absl::StrCat(kOpNames[op], " ", code)] += n;
      }
    }
    all.insert(all.end(), ms.begin(), ms.end());
    total_errors += errors;
    PrintRow(kOpNames[op], Summarize(std::move(ms), errors), seconds);
  }
  PrintRow("total", Summarize(std::move(all), total_errors), seconds);
  for (const auto& [what, n] : codes) {
    std::printf("  errors: %s x %lld\n", what.c_str(),
                static_cast<long long>(n));
  }
  return total_errors;
}

// evod's VmRSS and WAL size, sampled once a second.
struct ServerSamples {
  std::vector<int64_t> rss_kb;
  std::vector<int64_t> wal_bytes;
};

void ReportSamples(const ServerSamples& samples) {
  const std::vector<int64_t>& rss_kb = samples.rss_kb;
  if (rss_kb.empty()) return;
  const size_t at10 = std::min<size_t>(10, rss_kb.size()) - 1;
  std::printf(
      "evod VmRSS (MiB), %zu samples 1 s apart: at %zu s %.1f, at the end "
      "%.1f, max %.1f (first %.1f)\n",
      rss_kb.size(), at10 + 1, rss_kb[at10] / 1024.0, rss_kb.back() / 1024.0,
      *std::max_element(rss_kb.begin(), rss_kb.end()) / 1024.0,
      rss_kb.front() / 1024.0);
  std::printf("evod VmRSS every 10 s (MiB):");
  for (size_t i = 9; i < rss_kb.size(); i += 10) {
    std::printf(" %.1f", rss_kb[i] / 1024.0);
  }
  std::printf(
      "\nevod WAL file (MiB): at the end %.1f, max %.1f\n",
      samples.wal_bytes.back() / 1048576.0,
      *std::max_element(samples.wal_bytes.begin(), samples.wal_bytes.end()) /
          1048576.0);
}

int Main(int argc, char** argv) {
  const Flags flags = ParseFlags(argc, argv);
  const std::string dir = testing::MakeTempDir();
  const std::string stderr_path = dir + "/evod.stderr";
  const std::vector<std::string> tokens =
      flags.users > 0 ? AddUsers(dir + "/load.db", flags.users)
                      : std::vector<std::string>{""};
  testing::EvodProcess server =
      StartEvod(dir, flags.workers, flags.users > 0, stderr_path);
  const Target target = Prepare(server.address(), tokens);

  std::vector<std::unique_ptr<Requester>> requesters;
  for (int i = 0; i < flags.clients; ++i) {
    requesters.push_back(std::make_unique<Requester>(
        target, static_cast<size_t>(i) % tokens.size(), 1000 + i));
  }
  std::vector<ClientStats> stats(static_cast<size_t>(flags.clients));
  const Clock::time_point start = Clock::now();
  const Clock::time_point deadline =
      start +
      std::chrono::milliseconds(static_cast<int64_t>(flags.seconds * 1e3));
  std::atomic<bool> done{false};
  ServerSamples samples;
  const std::string wal_path = dir + "/load.db-wal";
  std::thread sampler([&] {
    for (Clock::time_point next = start + std::chrono::seconds(1); !done;
         next += std::chrono::seconds(1)) {
      std::this_thread::sleep_until(next);
      if (done) break;
      samples.rss_kb.push_back(VmRssKb(server.pid()));
      samples.wal_bytes.push_back(FileBytes(wal_path));
    }
  });
  std::vector<std::thread> threads;
  for (int i = 0; i < flags.clients; ++i) {
    threads.emplace_back(ClientLoop, requesters[i].get(), deadline,
                         flags.max_requests, &stats[i]);
  }
  for (std::thread& t : threads) t.join();
  const double seconds =
      std::chrono::duration<double>(Clock::now() - start).count();
  done = true;
  sampler.join();

  std::printf(
      "load_bench: evod on %s, %d workers, %d clients (one channel and TCP "
      "connection each), %s, %.1f s, walker2d, %.0f s evaluations\n\n",
      server.address().c_str(), flags.workers, flags.clients,
      flags.users > 0 ? absl::StrCat(flags.users, " users with tokens").c_str()
                      : "one user, --insecure-no-auth",
      seconds, kEvalSeconds);
  const int64_t errors = Report(stats, seconds);
  ReportSamples(samples);
  requesters.clear();
  const int exit_code = server.Stop();
  const std::vector<std::string> busy = BusyLines(stderr_path);
  std::printf("evod stderr lines mentioning busy/locked: %zu; evod exit %d\n",
              busy.size(), exit_code);
  for (const std::string& line : busy) std::printf("  %s\n", line.c_str());
  return errors == 0 && busy.empty() && exit_code == 0 ? 0 : 1;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }

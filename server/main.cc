// evod: the evo server. Holds populations in SQLite, evaluates genomes on
// worker threads and serves the evo.v1 gRPC API (with health checking and
// reflection), and with --http the web studio and the same API as JSON over
// HTTP (server/web, proto/evo/v1/HTTP.md), through the server's in-process
// channel.
//
//   evod [--db DB] [--listen HOST:PORT] [--workers N] [flags]  (evod --help)
//   evod user add|revoke NAME | list [--db DB]
//
// Flags are absl flags (below), parsed by server/base/command_line.h.
//
// Every call needs an API token (`evod user add`) unless --insecure-no-auth,
// which is refused unless --listen (and --http) are loopback addresses. TLS
// files serve gRPC and HTTP alike.
//
// Prints "evod web on http://HOST:PORT/" (https with TLS) when serving HTTP,
// then "evod listening on HOST:PORT" once both are ready. SIGINT / SIGTERM:
// stop the HTTP server (ending its streams), stop accepting, finish in-flight
// work (queued work stays pending in the database), close cleanly.
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "evo_version.h"
#include "server/base/command_line.h"
#include "server/base/status_macros.h"
#include "server/evod_evaluator.h"
#include "server/evod_serving.h"
#include "server/evod_user.h"
#include "server/service/engine.h"
#include "server/service/evaluator.h"
#include "server/service/evo_service.h"
#include "server/service/metrics.h"
#include "server/service/remote_evaluator.h"
#include "server/storage/open_store.h"
#include "server/storage/pg_store.h"
#include "server/web/http_gateway.h"

ABSL_FLAG(std::string, db, "evo.db",
          "the database: an SQLite file (default ./evo.db), created if "
          "missing (`evod user` only with --create), or a PostgreSQL URI, "
          "postgresql://USER@HOST:PORT/DBNAME (password in PGPASSWORD or "
          "~/.pgpass; docs/operations.md)");
ABSL_FLAG(std::string, listen, "127.0.0.1:50051",
          "address to serve on (default 127.0.0.1:50051, and 127.0.0.1:50052 "
          "for `evod evaluator`; port 0 picks a free port)");
ABSL_FLAG(int, workers, 0, "evaluation threads (default: one per core)");
ABSL_FLAG(std::string, http, "",
          "also serve the web studio and the API as JSON over HTTP "
          "(proto/evo/v1/HTTP.md; port 0 picks a free port; default: no HTTP)");
ABSL_FLAG(int, http_max_streams, 64, "HTTP streams open at once (default 64)");
ABSL_FLAG(std::string, tls_cert, "",
          "serve TLS (gRPC and HTTPS) with this PEM certificate ...");
ABSL_FLAG(std::string, tls_key, "", "... and its PEM private key");
ABSL_FLAG(bool, insecure_no_auth, false,
          "no API tokens: every caller may do anything (local single-user "
          "use; refused unless --listen and --http are loopback)");
ABSL_FLAG(int, max_queued_per_user, 100000,
          "evaluations a user may have queued (pending or running) in its "
          "populations (default 100000)");
ABSL_FLAG(int, max_population_size, 100000,
          "largest population size, in [2, 100000] (default 100000)");
ABSL_FLAG(int, max_populations_per_user, 1000,
          "populations a user may own (default 1000)");
ABSL_FLAG(int, max_evaluations_per_user, 8,
          "Evaluate and BatchEvaluate calls a user may run at once (default "
          "8; beyond the first, they run in the idle class, below population "
          "work)");
ABSL_FLAG(int, max_trace_mb_per_user, 256,
          "MiB of motion traces a user's evaluations may be making at once "
          "(default 256)");
ABSL_FLAG(std::string, metrics, "",
          "serve Prometheus metrics at http://HOST:PORT/metrics (no "
          "authentication: bind it to loopback or the scraper's network; port "
          "0 picks a free port; default: none)");
ABSL_FLAG(std::string, evaluators, "",
          "evaluate on a fleet of `evod evaluator`s instead of local workers: "
          "a gRPC target (ipv4:127.0.0.1:50052,127.0.0.1:50053 or "
          "dns:///evaluators:50052), balanced round-robin over the healthy "
          "ones; --workers is then the batches in flight (default: 2 per "
          "evaluator listed, or 8)");
ABSL_FLAG(std::string, evaluator_token_file, "",
          "with --evaluators: a file holding the token the evaluators accept "
          "(their --token-file)");
ABSL_FLAG(std::string, evaluator_ca, "",
          "with --evaluators: talk TLS to them, checking their certificates "
          "against this PEM file of CA certificates (default: plaintext)");
ABSL_FLAG(int, evaluator_deadline_ms, 5000,
          "with --evaluators: a batch not answered within this many "
          "milliseconds, plus 20 us per simulated step, goes to another "
          "evaluator (default 5000)");
ABSL_FLAG(int, evaluator_batch, 128,
          "with --evaluators: genomes sent to an evaluator at a time (default "
          "128; fewer near the end of a generation)");
ABSL_FLAG(bool, shared_db, false,
          "share the PostgreSQL database with other evods started with "
          "--shared-db: each drives the populations whose lease it holds, "
          "takes over those of one that stopped or died, and answers every "
          "call (docs/operations.md, \"Several coordinators\")");
ABSL_FLAG(int, lease_ms, 10000,
          "with --shared-db: a coordinator that stops renewing its leases "
          "(killed, cut off) loses them after this many milliseconds, and "
          "another takes its populations over (default 10000)");
ABSL_FLAG(bool, log_requests, false,
          "one line per call on standard error: request id, method, user, "
          "status and milliseconds (internal errors are always logged, with "
          "their detail)");

using evo::BoundAddress;
using evo::IsLoopback;
using evo::ListenHost;
using evo::ListenPort;

namespace {

struct Flags {
  std::string db;
  std::string listen;
  std::string http;  // empty: no HTTP
  std::string metrics;  // empty: no metrics endpoint
  int http_max_streams = 0;
  int workers = 0;  // 0: one per core
  bool insecure_no_auth = false;
  std::string tls_cert;  // PEM files; both or neither
  std::string tls_key;
  int max_queued_per_user = 0;
  int max_population_size = 0;
  int max_populations_per_user = 0;
  bool log_requests = false;
  int max_evaluations_per_user = 0;
  int64_t max_trace_mb_per_user = 0;
  std::string evaluators;  // empty: local workers
  std::string evaluator_token_file;
  std::string evaluator_ca;
  int evaluator_deadline_ms = 0;
  int evaluator_batch = 0;
  bool shared_db = false;
  int lease_ms = 0;
};

constexpr auto kShutdownGrace = std::chrono::milliseconds(1000);

const evo::base::CommandLine& ServeCommandLine() {
  using evo::base::Flag;
  static const evo::base::CommandLine* line = new evo::base::CommandLine{
      .synopsis =
          "evod [--db DB] [--listen HOST:PORT] [--workers N] [flags]\n"
          "       evod user add|revoke NAME | list [--db DB]  (evod user "
          "--help)\n",
      .flags = {Flag(FLAGS_db, "DB"),
                Flag(FLAGS_listen, "HOST:PORT"),
                Flag(FLAGS_workers, "N"),
                Flag(FLAGS_http, "HOST:PORT"),
                Flag(FLAGS_metrics, "HOST:PORT"),
                Flag(FLAGS_http_max_streams, "N"),
                Flag(FLAGS_tls_cert, "FILE"),
                Flag(FLAGS_tls_key, "FILE"),
                Flag(FLAGS_insecure_no_auth),
                Flag(FLAGS_max_queued_per_user, "N"),
                Flag(FLAGS_max_population_size, "N"),
                Flag(FLAGS_max_populations_per_user, "N"),
                Flag(FLAGS_max_evaluations_per_user, "N"),
                Flag(FLAGS_max_trace_mb_per_user, "N"),
                Flag(FLAGS_evaluators, "TARGET"),
                Flag(FLAGS_evaluator_token_file, "FILE"),
                Flag(FLAGS_evaluator_ca, "FILE"),
                Flag(FLAGS_evaluator_deadline_ms, "N"),
                Flag(FLAGS_evaluator_batch, "N"),
                Flag(FLAGS_shared_db),
                Flag(FLAGS_lease_ms, "N"),
                Flag(FLAGS_log_requests)},
      .max_positional = 0,
      .epilogue = "",
  };
  return *line;
}

// Checks between flags, once all are parsed.
bool CheckFlags(const Flags& flags, std::string* error) {
  if (flags.db.empty()) {
    *error = "--db must not be empty";
    return false;
  }
  const size_t user_info = flags.db.find("://") + 3;
  const size_t at = flags.db.find('@', user_info);
  if (evo::storage::IsPostgresUri(flags.db) && at != std::string::npos &&
      flags.db.find(':', user_info) < at) {
    // postgresql://USER:PASSWORD@...: the process list shows it to every
    // local user.
    std::fprintf(stderr,
                 "evod: warning: --db holds a password, which `ps` shows to "
                 "every user of this machine; give it in PGPASSWORD or "
                 "~/.pgpass instead\n");
  }
  if (flags.tls_cert.empty() != flags.tls_key.empty()) {
    *error = "--tls-cert and --tls-key go together";
    return false;
  }
  for (const auto& [flag, value] : {std::pair{"--http", &flags.http},
                                    std::pair{"--metrics", &flags.metrics}}) {
    if (value->empty()) continue;
    const absl::Status address = evo::CheckHostPort(flag, *value);
    if (!address.ok()) {
      *error = std::string(address.message());
      return false;
    }
  }
  for (const std::string& address : {flags.listen, flags.http}) {
    if (flags.insecure_no_auth && !address.empty() && !IsLoopback(address)) {
      *error = absl::StrCat(
          "--insecure-no-auth is refused on ", address,
          ": without authentication evod may only listen on a loopback "
          "address (127.0.0.0/8, [::1], localhost); add users with `evod user "
          "add` instead");
      return false;
    }
  }
  return true;
}

// The flags' values, range-checked. Precondition: the command line is
// parsed.
absl::Status ReadFlags(const evo::base::ParsedCommandLine& parsed,
                       Flags* flags) {
  struct Ranged {
    const char* name;
    int value;
    int low, high;
  };
  const Ranged ranged[] = {
      {"http_max_streams", absl::GetFlag(FLAGS_http_max_streams), 1, 10000},
      {"max_queued_per_user", absl::GetFlag(FLAGS_max_queued_per_user), 1,
       1000000000},
      {"max_populations_per_user",
       absl::GetFlag(FLAGS_max_populations_per_user), 1, 1000000000},
      {"max_evaluations_per_user",
       absl::GetFlag(FLAGS_max_evaluations_per_user), 1, 100000},
      {"max_trace_mb_per_user", absl::GetFlag(FLAGS_max_trace_mb_per_user), 1,
       1000000},
      {"max_population_size", absl::GetFlag(FLAGS_max_population_size), 2,
       100000},
      {"evaluator_deadline_ms", absl::GetFlag(FLAGS_evaluator_deadline_ms), 100,
       3600000},
      {"evaluator_batch", absl::GetFlag(FLAGS_evaluator_batch), 1, 1024},
      {"lease_ms", absl::GetFlag(FLAGS_lease_ms), 100, 3600000},
  };
  for (const Ranged& r : ranged) {
    EVO_RETURN_IF_ERROR(evo::base::CheckRange(r.name, r.value, r.low, r.high));
  }
  flags->workers = absl::GetFlag(FLAGS_workers);
  // 0 is the default (one per core), not a value to give.
  if (parsed.Given("workers")) {
    EVO_RETURN_IF_ERROR(
        evo::base::CheckRange("workers", flags->workers, 1, 256));
  }
  flags->db = absl::GetFlag(FLAGS_db);
  flags->listen = absl::GetFlag(FLAGS_listen);
  flags->http = absl::GetFlag(FLAGS_http);
  flags->metrics = absl::GetFlag(FLAGS_metrics);
  flags->http_max_streams = absl::GetFlag(FLAGS_http_max_streams);
  flags->insecure_no_auth = absl::GetFlag(FLAGS_insecure_no_auth);
  flags->tls_cert = absl::GetFlag(FLAGS_tls_cert);
  flags->tls_key = absl::GetFlag(FLAGS_tls_key);
  flags->max_queued_per_user = absl::GetFlag(FLAGS_max_queued_per_user);
  flags->max_population_size = absl::GetFlag(FLAGS_max_population_size);
  flags->max_populations_per_user =
      absl::GetFlag(FLAGS_max_populations_per_user);
  flags->max_evaluations_per_user =
      absl::GetFlag(FLAGS_max_evaluations_per_user);
  flags->max_trace_mb_per_user = absl::GetFlag(FLAGS_max_trace_mb_per_user);
  flags->log_requests = absl::GetFlag(FLAGS_log_requests);
  flags->evaluators = absl::GetFlag(FLAGS_evaluators);
  flags->evaluator_token_file = absl::GetFlag(FLAGS_evaluator_token_file);
  flags->evaluator_ca = absl::GetFlag(FLAGS_evaluator_ca);
  flags->evaluator_deadline_ms = absl::GetFlag(FLAGS_evaluator_deadline_ms);
  flags->evaluator_batch = absl::GetFlag(FLAGS_evaluator_batch);
  flags->shared_db = absl::GetFlag(FLAGS_shared_db);
  flags->lease_ms = absl::GetFlag(FLAGS_lease_ms);
  if (parsed.Given("lease_ms") && !flags->shared_db) {
    return absl::InvalidArgumentError("--lease-ms goes with --shared-db");
  }
  if (flags->shared_db && !evo::storage::IsPostgresUri(flags->db)) {
    return absl::InvalidArgumentError(
        "--shared-db needs a PostgreSQL database (--db postgresql://...): an "
        "SQLite file is served by one evod");
  }
  if (parsed.Given("evaluators") && flags->evaluators.empty()) {
    return absl::InvalidArgumentError(
        "--evaluators is empty; it must be a gRPC target such as "
        "ipv4:127.0.0.1:50052,127.0.0.1:50053");
  }
  if (flags->evaluators.empty()) {
    for (const char* only_with : {"evaluator_token_file", "evaluator_ca",
                                  "evaluator_deadline_ms", "evaluator_batch"}) {
      if (parsed.Given(only_with)) {
        return absl::InvalidArgumentError(absl::StrCat(
            evo::base::DashedName(only_with), " goes with --evaluators"));
      }
    }
  }
  return absl::OkStatus();
}

// Parses the command line; exits for --help and --version.
bool ParseFlags(int argc, char** argv, Flags* flags, std::string* error) {
  absl::StatusOr<evo::base::ParsedCommandLine> parsed =
      evo::base::Parse(ServeCommandLine(), argc, argv);
  absl::Status status = parsed.status();
  if (parsed.ok()) {
    using Action = evo::base::ParsedCommandLine::Action;
    if (parsed->action == Action::kHelp) {
      std::fputs(evo::base::Usage(ServeCommandLine()).c_str(), stdout);
      std::exit(0);
    }
    if (parsed->action == Action::kVersion) {
      std::printf("evod %s (commit %s)\n", EVO_VERSION, EVO_GIT_COMMIT);
      std::exit(0);
    }
    status = ReadFlags(*parsed, flags);
  }
  if (!status.ok()) {
    *error = std::string(status.message());
    return false;
  }
  return CheckFlags(*flags, error);
}

// The HTTP gateway of --http, calling `server` through its in-process channel.
absl::StatusOr<std::unique_ptr<evo::web::HttpGateway>> StartWeb(
    const Flags& flags, grpc::Server* server) {
  evo::web::GatewayOptions options;
  options.host = ListenHost(flags.http);
  options.port = ListenPort(flags.http);
  options.max_streams = flags.http_max_streams;
  options.tls_cert_file = flags.tls_cert;
  options.tls_key_file = flags.tls_key;
  options.loopback = IsLoopback(flags.http);
  options.auth_required = !flags.insecure_no_auth;
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);  // as the C++ client's default
  return evo::web::HttpGateway::Start(server->InProcessChannel(args), options);
}

int CoreCount() {
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Genomes a local worker takes at a time (lanes of sim::EvaluateBatch).
constexpr int kLocalBatch = 32;

// Batches in flight with --evaluators unless --workers says otherwise: two
// per evaluator, so each has its next batch waiting while it answers one (more
// only slow it: fleet_bench). An ipv4: or ipv6: target lists its evaluators;
// behind any other name (dns:///...) a fleet of four is assumed.
int DefaultRemoteWorkers(const std::string& target) {
  constexpr int kPerEvaluator = 2;
  constexpr int kAssumedEvaluators = 4;
  if (absl::StartsWith(target, "ipv4:") || absl::StartsWith(target, "ipv6:")) {
    const std::vector<absl::string_view> addresses =
        absl::StrSplit(target.substr(5), ',', absl::SkipEmpty());
    return kPerEvaluator * std::max<int>(1, static_cast<int>(addresses.size()));
  }
  return kPerEvaluator * kAssumedEvaluators;
}

// --workers, or one per core (DefaultRemoteWorkers with --evaluators).
int WorkerCount(const Flags& flags) {
  if (flags.workers > 0) return flags.workers;
  if (!flags.evaluators.empty()) return DefaultRemoteWorkers(flags.evaluators);
  return CoreCount();
}

// Waits for SIGINT or SIGTERM, then stops everything in order.
void ServeUntilSignal(evo::web::HttpGateway* web, evo::service::Engine* engine,
                      grpc::Server* server) {
  // Signals were blocked in every thread before any was made; wait for one
  // here.
  const int received = evo::WaitForShutdownSignal();
  std::fprintf(stderr, "evod: signal %d: shutting down\n", received);
  // The HTTP server first: its streams end (their calls cancelled) and no
  // request reaches the service any more. Then the engine: it finishes
  // in-flight batches and ends every progress stream. Then give unary calls in
  // flight a grace period; connections that idle clients keep open would
  // otherwise hold Shutdown until its deadline.
  if (web != nullptr) web->Stop();
  engine->Stop();
  server->Shutdown(std::chrono::system_clock::now() + kShutdownGrace);
  server->Wait();
}

// The engine's evaluator: the local workers', or with --evaluators the
// fleet's (then also `fleet`, for the metrics).
struct ChosenEvaluator {
  std::unique_ptr<evo::service::Evaluator> evaluator;
  const evo::service::RemoteEvaluator* fleet = nullptr;
};

absl::StatusOr<ChosenEvaluator> MakeEvaluator(const Flags& flags) {
  if (flags.evaluators.empty()) {
    return ChosenEvaluator{std::make_unique<evo::service::LocalEvaluator>()};
  }
  evo::service::RemoteEvaluatorOptions options;
  options.target = flags.evaluators;
  options.base_deadline = absl::Milliseconds(flags.evaluator_deadline_ms);
  if (!flags.evaluator_token_file.empty()) {
    absl::StatusOr<std::string> token = evo::ReadTokenFile(
        flags.evaluator_token_file, "--evaluator-token-file");
    if (!token.ok()) return token.status();
    options.token = *std::move(token);
  }
  if (!flags.evaluator_ca.empty()) {
    absl::StatusOr<std::string> roots = evo::ReadFile(flags.evaluator_ca);
    if (!roots.ok()) return roots.status();
    options.root_certificates = *std::move(roots);
  }
  absl::StatusOr<std::unique_ptr<evo::service::RemoteEvaluator>> remote =
      evo::service::RemoteEvaluator::Create(std::move(options));
  if (!remote.ok()) return remote.status();
  // Not fatal: evaluators may start after the coordinator (batches wait).
  if (!(*remote)->WaitForEvaluator(absl::Seconds(2))) {
    std::fprintf(stderr,
                 "evod: no evaluator of %s is ready yet; batches wait for "
                 "one\n",
                 flags.evaluators.c_str());
  }
  const evo::service::RemoteEvaluator* fleet = remote->get();
  return ChosenEvaluator{*std::move(remote), fleet};
}

// A name no other coordinator has, now or later: host, process and 64
// random bits (a restarted coordinator is a new one; its old leases expire).
std::string CoordinatorName() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0 || host[0] == '\0') {
    std::snprintf(host, sizeof(host), "evod");
  }
  for (char* c = host; *c != '\0'; ++c) {
    if (*c == ' ' || *c == '\t') *c = '_';
  }
  std::random_device random;
  const uint64_t bits = (static_cast<uint64_t>(random()) << 32) ^ random();
  return absl::StrCat(absl::string_view(host).substr(0, 64), "-", getpid(), "-",
                      absl::Hex(bits, absl::kZeroPad16));
}

int Run(const Flags& flags) {
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      evo::ServerCredentials(flags.tls_cert, flags.tls_key);
  if (!credentials.ok()) {
    std::fprintf(stderr, "evod: %s\n", credentials.status().ToString().c_str());
    return 1;
  }
  evo::storage::SharingOptions sharing;
  if (flags.shared_db) {
    sharing.coordinator = CoordinatorName();
    sharing.lease_time = absl::Milliseconds(flags.lease_ms);
  }
  absl::StatusOr<std::unique_ptr<evo::storage::Store>> store =
      evo::storage::OpenStore(flags.db, sharing);
  if (!store.ok()) {
    std::fprintf(stderr, "evod: %s\n", store.status().ToString().c_str());
    return 1;
  }
  evo::storage::Coordination* coordination =
      evo::storage::CoordinationOf(**store);
  if (coordination != nullptr) {
    // On standard error: standard output's first line stays the ready line
    // that scripts wait for.
    std::fprintf(stderr,
                 "evod: coordinator %s shares the PostgreSQL database\n",
                 coordination->name().c_str());
  }
  absl::StatusOr<ChosenEvaluator> evaluator = MakeEvaluator(flags);
  if (!evaluator.ok()) {
    std::fprintf(stderr, "evod: %s\n", evaluator.status().ToString().c_str());
    return 1;
  }
  evo::service::Engine engine(
      store->get(), evaluator->evaluator.get(),
      {.workers = WorkerCount(flags),
       .batch_size =
           flags.evaluators.empty() ? kLocalBatch : flags.evaluator_batch,
       .coordination = coordination});
  absl::Status started = engine.Start();
  if (!started.ok()) {
    std::fprintf(stderr, "evod: %s\n", started.ToString().c_str());
    return 1;
  }
  std::unique_ptr<evo::service::MetricsServer> metrics;
  if (!flags.metrics.empty()) {
    absl::StatusOr<std::unique_ptr<evo::service::MetricsServer>>
        started_metrics = evo::service::MetricsServer::Start(
            flags.metrics, {.engine = &engine,
                            .store = store->get(),
                            .fleet = evaluator->fleet});
    if (!started_metrics.ok()) {
      std::fprintf(stderr, "evod: %s\n",
                   started_metrics.status().ToString().c_str());
      engine.Stop();
      return 1;
    }
    metrics = *std::move(started_metrics);
    std::printf("evod metrics on http://%s/metrics\n",
                BoundAddress(flags.metrics, metrics->port()).c_str());
  }
  evo::service::CallLog call_log(
      flags.log_requests,
      [](absl::string_view line) {
        std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()),
                     line.data());
      },
      [metrics = metrics.get()](absl::string_view method,
                                grpc::StatusCode code, double seconds) {
        if (metrics != nullptr) metrics->Observe(method, code, seconds);
      });
  evo::service::EvoService service(
      store->get(), &engine,
      {.max_population_size = flags.max_population_size,
       .max_queued_per_user = flags.max_queued_per_user,
       .max_populations_per_user = flags.max_populations_per_user,
       .evaluations = {.max_per_user = flags.max_evaluations_per_user,
                       .max_trace_bytes_per_user = flags.max_trace_mb_per_user
                                                   << 20},
       // Direct evaluations run here, on the coordinator's own cores.
       .evaluation_threads =
           flags.evaluators.empty() ? WorkerCount(flags) : CoreCount(),
       .require_auth = !flags.insecure_no_auth,
       .call_log = &call_log});
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> serving = evo::StartGrpcServer(
      flags.listen, *credentials, &service, &call_log, &port);
  if (!serving.ok()) {
    std::fprintf(stderr, "evod: %s\n",
                 std::string(serving.status().message()).c_str());
    engine.Stop();
    return 1;
  }
  std::unique_ptr<grpc::Server> server = *std::move(serving);
  std::unique_ptr<evo::web::HttpGateway> web;
  if (!flags.http.empty()) {
    absl::StatusOr<std::unique_ptr<evo::web::HttpGateway>> started_web =
        StartWeb(flags, server.get());
    if (!started_web.ok()) {
      std::fprintf(stderr, "evod: %s\n",
                   started_web.status().ToString().c_str());
      engine.Stop();
      server->Shutdown(std::chrono::system_clock::now());
      server->Wait();
      return 1;
    }
    web = *std::move(started_web);
    std::printf("evod web on %s://%s/\n", web->scheme(),
                BoundAddress(flags.http, web->port()).c_str());
  }
  std::printf("evod listening on %s\n",
              BoundAddress(flags.listen, port).c_str());
  std::fflush(stdout);
  ServeUntilSignal(web.get(), &engine, server.get());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "user") {
    return evo::RunUserCommand(argc - 1, argv + 1);
  }
  if (argc >= 2 && std::string(argv[1]) == "evaluator") {
    evo::BlockShutdownSignals();
    return evo::RunEvaluatorCommand(argc - 1, argv + 1);
  }
  Flags flags;
  std::string error;
  if (!ParseFlags(argc, argv, &flags, &error)) {
    std::fprintf(stderr, "evod: %s (evod --help lists the flags)\n",
                 error.c_str());
    return 2;
  }
  evo::BlockShutdownSignals();
  return Run(flags);
}

#include "server/evod_evaluator.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/declare.h"
#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "evo_version.h"
#include "server/base/command_line.h"
#include "server/base/status_macros.h"
#include "server/evod_serving.h"
#include "server/service/auth.h"
#include "server/service/call_log.h"
#include "server/service/evaluator_service.h"
#include "server/service/metrics.h"

// evod's own (server/main.cc), which mean the same here.
ABSL_DECLARE_FLAG(std::string, listen);
ABSL_DECLARE_FLAG(int, workers);
ABSL_DECLARE_FLAG(std::string, tls_cert);
ABSL_DECLARE_FLAG(std::string, tls_key);
ABSL_DECLARE_FLAG(bool, insecure_no_auth);
ABSL_DECLARE_FLAG(std::string, metrics);
ABSL_DECLARE_FLAG(bool, log_requests);
ABSL_FLAG(std::string, token_file, "",
          "(evaluator) a file holding the fleet's token: only calls that "
          "carry it are served (coordinators read it with "
          "--evaluator-token-file)");

namespace evo {
namespace {

constexpr char kDefaultListen[] = "127.0.0.1:50052";
// A batch is milliseconds of work: this lets the ones in flight finish.
constexpr auto kShutdownGrace = std::chrono::seconds(2);

// Each coordinator connection is closed (GOAWAY, its batches in flight
// finishing within the grace) after this long: the coordinator reconnects and
// resolves its target again, so evaluators added behind a DNS name
// (Kubernetes scaling a Deployment) get batches within a minute. gRPC adds
// +-10 % jitter.
constexpr int kMaxConnectionAgeMs = 60000;
constexpr int kConnectionAgeGraceMs = 30000;

struct EvaluatorFlags {
  std::string listen;
  int threads = 0;
  std::string token;  // the shared token; empty with insecure_no_auth
  bool insecure_no_auth = false;
  std::string tls_cert;
  std::string tls_key;
  std::string metrics;
  bool log_requests = false;
};

const base::CommandLine& EvaluatorCommandLine() {
  static const base::CommandLine* line = new base::CommandLine{
      .synopsis =
          "evod evaluator [--listen HOST:PORT] [--workers N] "
          "(--token-file FILE | --insecure-no-auth) [flags]\n",
      .flags = {base::Flag(FLAGS_listen, "HOST:PORT"),
                base::Flag(FLAGS_workers, "N"),
                base::Flag(FLAGS_token_file, "FILE"),
                base::Flag(FLAGS_insecure_no_auth),
                base::Flag(FLAGS_tls_cert, "FILE"),
                base::Flag(FLAGS_tls_key, "FILE"),
                base::Flag(FLAGS_metrics, "HOST:PORT"),
                base::Flag(FLAGS_log_requests)},
      .max_positional = 1,  // "evaluator"
      .epilogue =
          "A stateless evaluator for coordinators started with `evod "
          "--evaluators TARGET`:\nit serves BatchEvaluate only, plus health "
          "checking and reflection, and keeps no\ndatabase. --listen "
          "defaults to 127.0.0.1:50052 here; --workers is the threads one\n"
          "batch is split across (default: one per core).\n",
  };
  return *line;
}

// The flags' values, checked against each other.
absl::Status ReadEvaluatorFlags(const base::ParsedCommandLine& parsed,
                                EvaluatorFlags* flags) {
  flags->listen =
      parsed.Given("listen") ? absl::GetFlag(FLAGS_listen) : kDefaultListen;
  EVO_RETURN_IF_ERROR(CheckHostPort("--listen", flags->listen));
  flags->threads =
      static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (parsed.Given("workers")) {
    flags->threads = absl::GetFlag(FLAGS_workers);
    EVO_RETURN_IF_ERROR(base::CheckRange("workers", flags->threads, 1, 256));
  }
  flags->insecure_no_auth = absl::GetFlag(FLAGS_insecure_no_auth);
  const std::string token_file = absl::GetFlag(FLAGS_token_file);
  if (flags->insecure_no_auth == !token_file.empty()) {
    return absl::InvalidArgumentError(
        flags->insecure_no_auth
            ? "--token-file and --insecure-no-auth exclude each other"
            : "an evaluator needs --token-file FILE (the fleet's shared "
              "token) or, on a loopback address only, --insecure-no-auth");
  }
  if (flags->insecure_no_auth && !IsLoopback(flags->listen)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--insecure-no-auth is refused on ", flags->listen,
        ": without a token an evaluator may only listen on a loopback "
        "address (127.0.0.0/8, [::1], localhost); give --token-file"));
  }
  if (!token_file.empty()) {
    absl::StatusOr<std::string> token =
        ReadTokenFile(token_file, "--token-file");
    if (!token.ok()) return token.status();
    flags->token = *std::move(token);
  }
  flags->tls_cert = absl::GetFlag(FLAGS_tls_cert);
  flags->tls_key = absl::GetFlag(FLAGS_tls_key);
  if (flags->tls_cert.empty() != flags->tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  flags->metrics = absl::GetFlag(FLAGS_metrics);
  if (!flags->metrics.empty()) {
    EVO_RETURN_IF_ERROR(CheckHostPort("--metrics", flags->metrics));
  }
  flags->log_requests = absl::GetFlag(FLAGS_log_requests);
  return absl::OkStatus();
}

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "evod: %s\n", status.ToString().c_str());
  return 1;
}

int Serve(const EvaluatorFlags& flags) {
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      ServerCredentials(flags.tls_cert, flags.tls_key);
  if (!credentials.ok()) return Fail(credentials.status());
  std::unique_ptr<service::MetricsServer> metrics;
  if (!flags.metrics.empty()) {
    absl::StatusOr<std::unique_ptr<service::MetricsServer>> started =
        service::MetricsServer::Start(flags.metrics, {});
    if (!started.ok()) return Fail(started.status());
    metrics = *std::move(started);
    std::printf("evod metrics on http://%s/metrics\n",
                BoundAddress(flags.metrics, metrics->port()).c_str());
  }
  service::CallLog call_log(
      flags.log_requests,
      [](absl::string_view line) {
        std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()),
                     line.data());
      },
      [metrics = metrics.get()](absl::string_view method, grpc::StatusCode code,
                                double seconds) {
        if (metrics != nullptr) metrics->Observe(method, code, seconds);
      });
  service::ServiceOptions options;
  options.version = absl::StrCat("evod ", EVO_VERSION, " evaluator");
  // Every caller is the fleet: no per-user share to keep, but a bound on the
  // traces in memory stays.
  options.evaluations.max_per_user = 100000;
  options.evaluations.share_by_user = false;
  options.evaluation_threads = flags.threads;
  options.batch_linger = absl::Milliseconds(5);
  options.require_auth = !flags.insecure_no_auth;
  if (!flags.token.empty()) {
    options.shared_token_sha256 = service::TokenSha256(flags.token);
  }
  options.call_log = &call_log;
  service::EvaluatorService service(options);
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> started = StartGrpcServer(
      flags.listen, *credentials, &service, &call_log, &port,
      {{GRPC_ARG_MAX_CONNECTION_AGE_MS, kMaxConnectionAgeMs},
       {GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS, kConnectionAgeGraceMs}});
  if (!started.ok()) return Fail(started.status());
  std::unique_ptr<grpc::Server> server = *std::move(started);
  std::printf("evod listening on %s\n",
              BoundAddress(flags.listen, port).c_str());
  std::fflush(stdout);
  const int received = WaitForShutdownSignal();
  std::fprintf(stderr, "evod: signal %d: shutting down\n", received);
  // NOT_SERVING first: coordinators' health checks take this evaluator out
  // of rotation while the batches it has finish.
  server->GetHealthCheckService()->Shutdown();
  server->Shutdown(std::chrono::system_clock::now() + kShutdownGrace);
  server->Wait();
  return 0;
}

}  // namespace

int RunEvaluatorCommand(int argc, char** argv) {
  absl::StatusOr<base::ParsedCommandLine> parsed =
      base::Parse(EvaluatorCommandLine(), argc, argv, 0);
  EvaluatorFlags flags;
  absl::Status status = parsed.status();
  if (parsed.ok()) {
    if (parsed->action == base::ParsedCommandLine::Action::kVersion) {
      std::printf("evod %s (commit %s)\n", EVO_VERSION, EVO_GIT_COMMIT);
      return 0;
    }
    if (parsed->action == base::ParsedCommandLine::Action::kHelp) {
      std::fputs(base::Usage(EvaluatorCommandLine()).c_str(), stdout);
      return 0;
    }
    status = ReadEvaluatorFlags(*parsed, &flags);
  }
  if (!status.ok()) {
    std::fprintf(stderr, "evod: %s (evod evaluator --help lists the flags)\n",
                 std::string(status.message()).c_str());
    return 2;
  }
  return Serve(flags);
}

}  // namespace evo

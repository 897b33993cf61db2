// evod: the evo server. Holds populations in SQLite, evaluates genomes on
// worker threads and serves the evo.v1 gRPC API (with health checking and
// reflection).
//
//   evod [--db PATH] [--listen HOST:PORT] [--workers N]
//
// Prints "evod listening on HOST:PORT" once ready. SIGINT / SIGTERM: stop
// accepting, finish in-flight work (queued work stays pending in the database),
// close cleanly.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/service/engine.h"
#include "server/service/evaluator.h"
#include "server/service/evo_service.h"
#include "server/storage/sqlite_store.h"

namespace {

struct Flags {
  std::string db = "evo.db";
  std::string listen = "127.0.0.1:50051";
  int workers = 0;  // 0: one per core
};

constexpr auto kShutdownGrace = std::chrono::milliseconds(1000);

constexpr char kUsage[] =
    "usage: evod [--db PATH] [--listen HOST:PORT] [--workers N]\n"
    "  --db PATH          SQLite database file (default ./evo.db; created if "
    "missing)\n"
    "  --listen HOST:PORT address to serve on (default 127.0.0.1:50051; port 0 "
    "picks\n"
    "                     a free port)\n"
    "  --workers N        evaluation threads (default: one per core)\n";

// Accepts "--flag value" and "--flag=value".
bool ParseFlags(int argc, char** argv, Flags* flags, std::string* error) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i], value;
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    }
    const size_t eq = arg.find('=');
    if (eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      *error = absl::StrCat(arg, " needs a value");
      return false;
    }
    if (arg == "--db") {
      flags->db = value;
    } else if (arg == "--listen") {
      flags->listen = value;
    } else if (arg == "--workers") {
      if (!absl::SimpleAtoi(value, &flags->workers) || flags->workers < 1 ||
          flags->workers > 256) {
        *error = absl::StrCat("--workers is \"", value,
                              "\"; it must be in [1, 256]");
        return false;
      }
    } else {
      *error = absl::StrCat("unknown flag ", arg);
      return false;
    }
  }
  if (flags->db.empty()) {
    *error = "--db must not be empty";
    return false;
  }
  return true;
}

// The HOST part of HOST:PORT with the port the server actually bound.
std::string BoundAddress(const std::string& listen, int port) {
  const size_t colon = listen.rfind(':');
  return absl::StrCat(listen.substr(0, colon), ":", port);
}

int Run(const Flags& flags) {
  absl::StatusOr<std::unique_ptr<evo::storage::Store>> store =
      evo::storage::OpenSqliteStore(flags.db);
  if (!store.ok()) {
    std::fprintf(stderr, "evod: %s\n", store.status().ToString().c_str());
    return 1;
  }
  const int workers =
      flags.workers > 0
          ? flags.workers
          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  evo::service::LocalEvaluator evaluator;
  evo::service::Engine engine(store->get(), &evaluator, {.workers = workers});
  absl::Status started = engine.Start();
  if (!started.ok()) {
    std::fprintf(stderr, "evod: %s\n", started.ToString().c_str());
    return 1;
  }
  evo::service::EvoService service(store->get(), &engine);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(flags.listen, grpc::InsecureServerCredentials(),
                           &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "evod: cannot listen on %s\n", flags.listen.c_str());
    return 1;
  }
  std::printf("evod listening on %s\n",
              BoundAddress(flags.listen, port).c_str());
  std::fflush(stdout);

  // Signals were blocked in every thread before any was made; wait for one
  // here.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  int received = 0;
  sigwait(&signals, &received);
  std::fprintf(stderr, "evod: signal %d: shutting down\n", received);
  // Stop the engine first: it finishes in-flight batches and ends every
  // progress stream. Then give unary calls in flight a grace period;
  // connections that idle clients keep open would otherwise hold Shutdown until
  // its deadline.
  engine.Stop();
  server->Shutdown(std::chrono::system_clock::now() + kShutdownGrace);
  server->Wait();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  std::string error;
  if (!ParseFlags(argc, argv, &flags, &error)) {
    std::fprintf(stderr, "evod: %s\n%s", error.c_str(), kUsage);
    return 2;
  }
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return Run(flags);
}

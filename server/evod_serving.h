// What evod's two serving commands share (`evod` the coordinator, main.cc, and
// `evod evaluator`, evod_evaluator.cc): listen addresses, TLS credentials,
// and the wait for a shutdown signal.
#ifndef EVO_SERVER_EVOD_SERVING_H_
#define EVO_SERVER_EVOD_SERVING_H_

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/server_credentials.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "server/service/call_log.h"

namespace evo {

// The HOST of HOST:PORT ("[::1]:80" gives "::1").
std::string ListenHost(const std::string& listen);
// Whether the HOST of HOST:PORT is 127.0.0.0/8, ::1 or localhost.
bool IsLoopback(const std::string& listen);
// The PORT of HOST:PORT, or -1 when it is not a number in [0, 65535].
int ListenPort(const std::string& listen);
// OK when `value` is HOST:PORT (ListenHost non-empty, ListenPort valid), else
// INVALID_ARGUMENT naming `flag`: "--metrics is \"x\"; it must be HOST:PORT".
absl::Status CheckHostPort(const std::string& flag, const std::string& value);
// The HOST part of HOST:PORT with the port the server actually bound.
std::string BoundAddress(const std::string& listen, int port);

// A whole file, or NOT_FOUND naming it.
absl::StatusOr<std::string> ReadFile(const std::string& path);

// The shared token of an evaluator fleet, from a file (`flag` names it in
// errors): its content without surrounding whitespace, which must be 16 to
// 4096 printable ASCII characters (`openssl rand -hex 32` makes a good one).
absl::StatusOr<std::string> ReadTokenFile(const std::string& path,
                                          const std::string& flag);

// Plaintext when both paths are empty, else TLS with the PEM certificate and
// key files (--tls-cert, --tls-key), checked to be a matching pair so that
// the error names the wrong file (gRPC would only say it cannot listen).
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentials(
    const std::string& cert_path, const std::string& key_path);

// Builds and starts a gRPC server for `service` on `listen` with health
// checking, reflection, the malformed-request interceptor and `call_log`'s;
// sets *port to the port bound. UNAVAILABLE naming the address when it cannot
// listen. `service` and `call_log` are borrowed and must outlive the server.
// `channel_args` are added to the server's (GRPC_ARG_* names, int values).
absl::StatusOr<std::unique_ptr<grpc::Server>> StartGrpcServer(
    const std::string& listen,
    const std::shared_ptr<grpc::ServerCredentials>& credentials,
    grpc::Service* service, service::CallLog* call_log, int* port,
    const std::vector<std::pair<std::string, int>>& channel_args = {});

// Blocks SIGINT and SIGTERM in the calling thread and every thread it makes
// afterwards (call it first thing in main), so WaitForShutdownSignal receives
// them.
void BlockShutdownSignals();
// Waits for SIGINT or SIGTERM (blocked by BlockShutdownSignals) and returns
// its number.
int WaitForShutdownSignal();

}  // namespace evo

#endif  // EVO_SERVER_EVOD_SERVING_H_

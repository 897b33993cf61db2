// evod's HTTP server (`evod --http HOST:PORT`): the web studio's page and
// files, and the whole evo.v1 API as JSON over HTTP, mapped as
// proto/evo/v1/HTTP.md says. It is a pure transcoder in front of the real gRPC
// service, reached through the server's in-process channel: every call goes
// through the same handlers, authentication, access rules, validation and
// interceptors as a gRPC client's, and only the Authorization header is
// forwarded (as the metadata "authorization"). No method is known here
// (json_transcoder.h finds them in the descriptors).
//
// It refuses what a browser must not be made to do: cross-origin API calls
// (Origin, Sec-Fetch-Site), CORS preflights, and, on a loopback address, any
// Host that is not a loopback name (DNS rebinding). Every response carries a
// strict Content-Security-Policy and the other security headers.
//
// Threads: cpp-httplib serves each connection on a worker of a pool of
// max_streams + 16, so streams cannot starve unary calls. A stream polls its
// gRPC call every 250 ms and cancels it when its client is gone or the gateway
// stops. All public methods are thread-safe.
#ifndef EVO_SERVER_WEB_HTTP_GATEWAY_H_
#define EVO_SERVER_WEB_HTTP_GATEWAY_H_

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/web/generic_call.h"
#include "server/web/gzip.h"
#include "server/web/json_transcoder.h"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace evo::web {

struct GatewayOptions {
  std::string host = "127.0.0.1";  // to bind: a name or an address literal
  int port = 0;                    // 0: any free port
  // Largest number of server streams open at once; past it RESOURCE_EXHAUSTED
  // (HTTP 429). At least 1.
  int max_streams = 64;
  // PEM files: serve HTTPS with them when both are set.
  std::string tls_cert_file;
  std::string tls_key_file;
  // Whether `host` is a loopback address: then the Host header must name a
  // loopback host too (localhost, 127.0.0.0/8, [::1]).
  bool loopback = false;
  // Whether evod checks API tokens (false with --insecure-no-auth). Only
  // reported to the page (GET /api/config), so it can ask for a token or not
  // without provoking an UNAUTHENTICATED answer; the service enforces it.
  bool auth_required = true;
};

class HttpGateway {
 public:
  // Binds the port (SO_REUSEADDR only, so a port in use is refused) and starts
  // serving. `channel` reaches the evo.v1 service (the server's in-process
  // channel) and must stay usable until Stop() returns. UNAVAILABLE naming
  // the address when it cannot listen; INVALID_ARGUMENT when the TLS files do
  // not load.
  static absl::StatusOr<std::unique_ptr<HttpGateway>> Start(
      std::shared_ptr<grpc::Channel> channel, const GatewayOptions& options);

  HttpGateway(const HttpGateway&) = delete;
  HttpGateway& operator=(const HttpGateway&) = delete;
  ~HttpGateway();  // Stop()s.

  // The port it listens on (the bound one when options.port was 0).
  int port() const { return port_; }
  // "http" or "https".
  const char* scheme() const;

  // Ends every open stream within about 250 ms (a last UNAVAILABLE line, its
  // gRPC call cancelled), gives unary calls in flight 1 s before cancelling
  // them, stops accepting and returns when every worker is done (an idle
  // keep-alive connection may take up to its 2 s timeout). New API calls
  // meanwhile get 503 UNAVAILABLE. Idempotent.
  void Stop();

 private:
  HttpGateway(std::shared_ptr<grpc::Channel> channel,
              const GatewayOptions& options);

  absl::Status Listen();
  void InstallRoutes();
  // The error JSON for what httplib answers by itself, and the headers every
  // /api response gets.
  void InstallErrorHandlers();
  void HandleStatic(const httplib::Request& request,
                    httplib::Response& response, absl::string_view path);
  void HandleApi(const httplib::Request& request, httplib::Response& response);
  // GET /api/config: {"authRequired": bool}.
  void HandleConfig(const httplib::Request& request,
                    httplib::Response& response);
  // Waits for a unary call's end and answers with its response or error.
  void FinishUnary(const Method& method, GenericCall& call,
                   const httplib::Request& request,
                   httplib::Response& response);
  // Takes a stream slot, waits for the call's first message (or its end) and
  // answers with the NDJSON stream (or the plain error).
  void StartStream(Method method, std::unique_ptr<GenericCall> call,
                   const httplib::Request& request,
                   httplib::Response& response);

  // Whether the request's Host header is acceptable (anything but on
  // loopback); otherwise answers 403.
  bool CheckHost(const httplib::Request& request, httplib::Response& response);
  // Whether Origin and Sec-Fetch-Site say same-origin (or are absent);
  // otherwise answers 403.
  bool CheckSameOrigin(const httplib::Request& request,
                       httplib::Response& response);

  // Sets `body` as the response, gzip-encoded when the request accepts it
  // and it is worth it.
  void SetBody(const httplib::Request& request, httplib::Response& response,
               std::string body, absl::string_view content_type);
  void SetError(const httplib::Request& request, httplib::Response& response,
                int http_status, const absl::Status& status);

  const GatewayOptions options_;
  grpc::GenericStub stub_;
  std::unique_ptr<httplib::Server> server_;
  GzipCache gzip_cache_;
  int port_ = 0;
  std::thread listener_;
  std::once_flag stop_once_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> open_streams_{0};

  friend class StreamState;
};

}  // namespace evo::web

#endif  // EVO_SERVER_WEB_HTTP_GATEWAY_H_

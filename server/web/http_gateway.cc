#include "server/web/http_gateway.h"

#include <httplib.h>
#include <sys/socket.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/web/generic_call.h"
#include "server/web/json_transcoder.h"
#include "server/web/request_checks.h"
#include "server/web/static_assets.h"

namespace evo::web {
namespace {

using Clock = std::chrono::steady_clock;

// How often a call is polled: the longest a gone client or a stopping gateway
// goes unnoticed.
constexpr auto kPoll = std::chrono::milliseconds(250);
// A stream with nothing to say sends a blank line this often.
constexpr auto kKeepAliveInterval = std::chrono::seconds(5);
// How long a stream waits for its first message before it answers 200 anyway.
constexpr auto kFirstMessageWait = std::chrono::seconds(5);
// How long unary calls in flight may go on once the gateway stops (as the
// gRPC server's own shutdown grace).
constexpr auto kStopGrace = std::chrono::seconds(1);
// gzip level of NDJSON streams (zlib's default balance of time and size);
// each line is flushed on its own.
constexpr int kStreamGzipLevel = 6;
constexpr size_t kMaxRequestBytes = 4 << 20;
constexpr time_t kReadTimeoutSeconds = 10;
constexpr time_t kWriteTimeoutSeconds = 10;
constexpr time_t kKeepAliveTimeoutSeconds = 2;
constexpr size_t kKeepAliveMaxRequests = 100;
// Workers beyond --http-max-streams, for unary calls and static files.
constexpr int kSpareWorkers = 16;
// Smaller bodies are sent as they are.
constexpr size_t kMinGzipBytes = 1024;
constexpr int kDynamicGzipLevel = 6;

constexpr char kApiPrefix[] = "/api/";
constexpr char kJson[] = "application/json";
constexpr char kNdjson[] = "application/x-ndjson";
constexpr char kContentSecurityPolicy[] =
    "default-src 'none'; script-src 'self'; style-src 'self'; "
    "img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

httplib::Headers SecurityHeaders() {
  return {
      {"Content-Security-Policy", kContentSecurityPolicy},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"X-Frame-Options", "DENY"},
      {"Cross-Origin-Opener-Policy", "same-origin"},
      {"Cross-Origin-Resource-Policy", "same-origin"},
  };
}

absl::Status ToAbsl(const grpc::Status& status) {
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      status.error_message());
}

// Serves `data` (kept alive by `owner`) with a known length. Not set_content:
// that would let httplib compress it with brotli at quality 11 (gzip.h).
void SetView(httplib::Response& response, absl::string_view data,
             absl::string_view content_type,
             std::shared_ptr<const void> owner) {
  if (data.empty()) {
    response.set_content("", std::string(content_type));
    return;
  }
  response.set_content_provider(
      data.size(), std::string(content_type),
      [data, owner = std::move(owner)](size_t offset, size_t length,
                                       httplib::DataSink& sink) {
        return sink.write(data.data() + offset, length);
      });
}

bool WantsGzip(const httplib::Request& request, absl::string_view data) {
  return data.size() >= kMinGzipBytes &&
         AcceptsGzip(request.get_header_value("Accept-Encoding"));
}

// The error JSON for an error httplib answered by itself (no handler ran).
absl::Status StatusForHttpError(const httplib::Request& request, int status) {
  switch (status) {
    case 404:
      return absl::NotFoundError(
          absl::StrCat("nothing at ", request.method, " ", request.path));
    case 413:
      return absl::ResourceExhaustedError(absl::StrCat(
          "the request body is larger than ", kMaxRequestBytes, " bytes"));
    case 400:
    case 414:
    case 416:
      return absl::InvalidArgumentError(
          absl::StrCat("malformed HTTP request (HTTP ", status, ")"));
    default:
      return absl::UnknownError(absl::StrCat("HTTP ", status));
  }
}

}  // namespace

// One open server stream: its slot in the gateway's count, its gRPC call and
// the line not yet written. Shared by the response's content provider, which
// httplib calls again and again (Pump) on the connection's worker thread;
// destroying it cancels the call if it is still running and frees the slot.
class StreamState {
 public:
  // Takes the slot the caller counted in gateway->open_streams_.
  StreamState(HttpGateway* gateway, Method method,
              std::unique_ptr<GenericCall> call)
      : gateway_(gateway), method_(std::move(method)), call_(std::move(call)) {}
  StreamState(const StreamState&) = delete;
  StreamState& operator=(const StreamState&) = delete;
  ~StreamState() {
    call_.reset();
    --gateway_->open_streams_;
  }

  GenericCall& call() { return *call_; }
  const Method& method() const { return method_; }
  // The line the body starts with (the first message's).
  void set_pending(std::string line) { pending_ = std::move(line); }
  // gzip-encodes the body from now on (before the first write).
  void set_gzip() { gzip_ = std::make_unique<GzipStream>(kStreamGzipLevel); }

  // Writes what is due and waits up to one poll for the next message.
  // Returns false to abort the body (the client is gone).
  bool Pump(httplib::DataSink& sink) {
    if (!pending_.empty() && !Write(sink, std::exchange(pending_, ""))) {
      return false;
    }
    if (!sink.is_writable()) return false;
    if (gateway_->stopping_) {
      // A complete body, and then false: httplib closes the connection at
      // once instead of keeping it alive for a next request.
      End(sink, absl::UnavailableError("evod is shutting down"));
      return false;
    }
    std::string message;
    switch (call_->Next(kPoll, &message)) {
      case GenericCall::Event::kMessage: {
        absl::StatusOr<std::string> json = ResponseToJson(method_, message);
        if (!json.ok()) return End(sink, json.status());
        return Write(sink, ResultLine(*json));
      }
      case GenericCall::Event::kFinished:
        return End(sink, ToAbsl(call_->status()));
      case GenericCall::Event::kTimeout:
        if (Clock::now() - last_write_ >= kKeepAliveInterval) {
          return Write(sink, "\n");
        }
        return true;
    }
    return false;
  }

 private:
  // Each line is flushed through gzip on its own, so it reaches the client
  // at once.
  bool Write(httplib::DataSink& sink, const std::string& line) {
    last_write_ = Clock::now();
    if (gzip_ == nullptr) return sink.write(line.data(), line.size());
    const std::string encoded = gzip_->Write(line);
    return gzip_->ok() && sink.write(encoded.data(), encoded.size());
  }

  // The end of the body: an error line unless `status` is OK.
  bool End(httplib::DataSink& sink, const absl::Status& status) {
    if (!status.ok() && !Write(sink, ErrorLine(status))) return false;
    if (gzip_ != nullptr) {
      const std::string last = gzip_->Finish();
      if (!gzip_->ok() || !sink.write(last.data(), last.size())) return false;
    }
    sink.done();
    return true;
  }

  HttpGateway* const gateway_;
  const Method method_;
  std::unique_ptr<GenericCall> call_;
  std::string pending_;
  std::unique_ptr<GzipStream> gzip_;  // null: identity encoding
  Clock::time_point last_write_ = Clock::now();
};

absl::StatusOr<std::unique_ptr<HttpGateway>> HttpGateway::Start(
    std::shared_ptr<grpc::Channel> channel, const GatewayOptions& options) {
  std::unique_ptr<HttpGateway> gateway(
      new HttpGateway(std::move(channel), options));
  if (!gateway->server_->is_valid()) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot serve HTTPS with ", options.tls_cert_file, " and ",
                     options.tls_key_file));
  }
  gateway->InstallRoutes();
  absl::Status listening = gateway->Listen();
  if (!listening.ok()) return listening;
  return gateway;
}

HttpGateway::HttpGateway(std::shared_ptr<grpc::Channel> channel,
                         const GatewayOptions& options)
    : options_(options),
      stub_(std::move(channel)),
      gzip_cache_(StaticAssets().size()) {
  if (options_.tls_cert_file.empty()) {
    server_ = std::make_unique<httplib::Server>();
  } else {
    server_ = std::make_unique<httplib::SSLServer>(
        options_.tls_cert_file.c_str(), options_.tls_key_file.c_str());
  }
}

HttpGateway::~HttpGateway() { Stop(); }

const char* HttpGateway::scheme() const {
  return options_.tls_cert_file.empty() ? "http" : "https";
}

absl::Status HttpGateway::Listen() {
  const int workers = options_.max_streams + kSpareWorkers;
  server_->new_task_queue = [workers] {
    return new httplib::ThreadPool(static_cast<size_t>(workers));
  };
  // Not httplib's default SO_REUSEPORT, which would let a second server
  // share the port.
  server_->set_socket_options([](socket_t socket) {
    int yes = 1;
    setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // Headers and body go out in separate writes: without TCP_NODELAY the body
  // waits for the client's delayed ACK (40 ms a call).
  server_->set_tcp_nodelay(true);
  server_->set_read_timeout(kReadTimeoutSeconds);
  server_->set_write_timeout(kWriteTimeoutSeconds);
  server_->set_keep_alive_timeout(kKeepAliveTimeoutSeconds);
  server_->set_keep_alive_max_count(kKeepAliveMaxRequests);
  server_->set_payload_max_length(kMaxRequestBytes);
  errno = 0;
  port_ =
      options_.port == 0
          ? server_->bind_to_any_port(options_.host)
          : (server_->bind_to_port(options_.host, options_.port) ? options_.port
                                                                 : -1);
  if (port_ <= 0) {
    const int error = errno;
    const bool v6 = options_.host.find(':') != std::string::npos;
    return absl::UnavailableError(absl::StrCat(
        "cannot listen on ", v6 ? "[" : "", options_.host, v6 ? "]" : "", ":",
        options_.port,
        " for HTTP: ", error == 0 ? "no such address" : std::strerror(error)));
  }
  listener_ = std::thread([this] { server_->listen_after_bind(); });
  // Stop() only works once the accept loop runs (at once, in practice).
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (!server_->is_running() && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return absl::OkStatus();
}

void HttpGateway::Stop() {
  std::call_once(stop_once_, [this] {
    stopping_ = true;
    if (!listener_.joinable()) return;
    // Streams see stopping_ within a poll and end with an UNAVAILABLE line;
    // only then close the listener (httplib stops calling them after that).
    const auto deadline = Clock::now() + kStopGrace;
    while (open_streams_ > 0 && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server_->stop();
    listener_.join();
  });
}

void HttpGateway::InstallRoutes() {
  server_->set_default_headers(SecurityHeaders());
  server_->Get("/", [this](const httplib::Request& request,
                           httplib::Response& response) {
    HandleStatic(request, response, "index.html");
  });
  server_->Get("/static/(.+)", [this](const httplib::Request& request,
                                      httplib::Response& response) {
    HandleStatic(request, response, request.matches[1].str());
  });
  server_->Get("/api/config", [this](const httplib::Request& request,
                                     httplib::Response& response) {
    HandleConfig(request, response);
  });
  server_->Get(".*", [this](const httplib::Request& request,
                            httplib::Response& response) {
    if (!CheckHost(request, response)) return;
    SetError(request, response, 404, StatusForHttpError(request, 404));
  });
  server_->Post(
      "/api/evo\\.v1\\.Evo/(.*)",
      [this](const httplib::Request& request, httplib::Response& response) {
        HandleApi(request, response);
      });
  server_->Options(".*", [this](const httplib::Request& request,
                                httplib::Response& response) {
    SetError(request, response, 403,
             absl::PermissionDeniedError(
                 "cross-origin request refused: evod answers no CORS "
                 "preflight"));
  });
  InstallErrorHandlers();
}

void HttpGateway::InstallErrorHandlers() {
  // What httplib answers by itself (no route, a body too large, a malformed
  // request) gets the same error JSON.
  server_->set_error_handler(httplib::Server::HandlerWithResponse(
      [this](const httplib::Request& request, httplib::Response& response) {
        if (!response.body.empty() || response.content_provider_) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        SetError(request, response, response.status,
                 StatusForHttpError(request, response.status));
        return httplib::Server::HandlerResponse::Handled;
      }));
  server_->set_exception_handler([this](const httplib::Request& request,
                                        httplib::Response& response,
                                        std::exception_ptr error) {
    std::string what = "unknown exception";
    try {
      std::rethrow_exception(error);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    SetError(request, response, 500,
             absl::InternalError(absl::StrCat("the gateway failed: ", what)));
  });
  server_->set_post_routing_handler(
      [](const httplib::Request& request, httplib::Response& response) {
        if (absl::StartsWith(request.path, kApiPrefix)) {
          response.set_header("Cache-Control", "no-store");
        }
      });
}

void HttpGateway::HandleConfig(const httplib::Request& request,
                               httplib::Response& response) {
  if (!CheckHost(request, response) || !CheckSameOrigin(request, response)) {
    return;
  }
  response.set_header("Cache-Control", "no-store");
  SetBody(request, response,
          absl::StrCat("{\"authRequired\":",
                       options_.auth_required ? "true" : "false", "}"),
          "application/json");
}

void HttpGateway::HandleStatic(const httplib::Request& request,
                               httplib::Response& response,
                               absl::string_view path) {
  if (!CheckHost(request, response)) return;
  const StaticAsset* asset = FindStaticAsset(path);
  if (asset == nullptr) {
    SetError(request, response, 404,
             absl::NotFoundError(absl::StrCat("no file /static/", path)));
    return;
  }
  absl::string_view data = asset->data;
  if (asset->compressible) {
    response.set_header("Vary", "Accept-Encoding");
    if (WantsGzip(request, data)) {
      const size_t slot = static_cast<size_t>(asset - StaticAssets().data());
      const absl::string_view encoded = gzip_cache_.Get(slot, data);
      if (!encoded.empty()) {
        data = encoded;
        response.set_header("Content-Encoding", "gzip");
      }
    }
  }
  // The status stays unset: httplib makes it 206 for a Range request.
  SetView(response, data, asset->content_type, nullptr);
}

void HttpGateway::HandleApi(const httplib::Request& request,
                            httplib::Response& response) {
  if (!CheckHost(request, response) || !CheckSameOrigin(request, response)) {
    return;
  }
  const std::string name = request.matches[1].str();
  absl::StatusOr<Method> method = FindMethod(name);
  if (!method.ok()) {
    SetError(request, response, 404,
             absl::UnimplementedError(method.status().message()));
    return;
  }
  const std::string content_type = request.get_header_value("Content-Type");
  if (!IsJsonContentType(content_type)) {
    SetError(request, response, 415,
             absl::InvalidArgumentError(
                 absl::StrCat("Content-Type must be application/json, not \"",
                              content_type, "\"")));
    return;
  }
  if (method->shape == CallShape::kClientStreaming) {
    SetError(request, response, 501,
             absl::UnimplementedError(absl::StrCat(
                 method->path.substr(1),
                 " streams requests, which HTTP/JSON cannot carry: use gRPC")));
    return;
  }
  const std::string authorization = request.get_header_value("Authorization");
  if (!IsPrintableAscii(authorization)) {
    SetError(request, response, 400,
             absl::InvalidArgumentError(
                 "the Authorization header must be printable ASCII"));
    return;
  }
  absl::StatusOr<std::string> body = JsonToRequest(*method, request.body);
  if (!body.ok()) {
    SetError(request, response, 400, body.status());
    return;
  }
  if (stopping_) {
    SetError(request, response, 503,
             absl::UnavailableError("evod is shutting down"));
    return;
  }
  auto call =
      std::make_unique<GenericCall>(&stub_, method->path, *body, authorization);
  if (method->shape == CallShape::kUnary) {
    FinishUnary(*method, *call, request, response);
  } else {
    StartStream(*std::move(method), std::move(call), request, response);
  }
}

void HttpGateway::FinishUnary(const Method& method, GenericCall& call,
                              const httplib::Request& request,
                              httplib::Response& response) {
  std::string message, received;
  bool got_message = false;
  std::optional<Clock::time_point> cancel_at;
  for (;;) {
    const GenericCall::Event event = call.Next(kPoll, &received);
    if (event == GenericCall::Event::kFinished) break;
    if (event == GenericCall::Event::kMessage) {
      message = std::move(received);
      got_message = true;
    } else if (stopping_) {
      if (!cancel_at) cancel_at = Clock::now() + kStopGrace;
      if (Clock::now() >= *cancel_at) call.Cancel();
    }
  }
  const absl::Status status = ToAbsl(call.status());
  if (!status.ok()) {
    SetError(request, response, HttpStatusFor(status.code()), status);
    return;
  }
  absl::StatusOr<std::string> json =
      got_message ? ResponseToJson(method, message)
                  : absl::InternalError(absl::StrCat(method.path.substr(1),
                                                     " answered no message"));
  if (!json.ok()) {
    SetError(request, response, 500, json.status());
    return;
  }
  response.status = 200;
  SetBody(request, response, *std::move(json), kJson);
}

void HttpGateway::StartStream(Method method, std::unique_ptr<GenericCall> call,
                              const httplib::Request& request,
                              httplib::Response& response) {
  if (++open_streams_ > options_.max_streams) {
    --open_streams_;
    call.reset();  // cancelled
    SetError(
        request, response, 429,
        absl::ResourceExhaustedError(absl::StrCat(
            "too many open streams: evod serves at most ", options_.max_streams,
            " at once over HTTP (evod --http-max-streams)")));
    return;
  }
  auto state =
      std::make_shared<StreamState>(this, std::move(method), std::move(call));
  // Wait for the first message or the end: a call that fails at once gets a
  // plain error response with its HTTP status.
  const auto give_up = Clock::now() + kFirstMessageWait;
  std::string first;
  bool got_first = false;
  for (;;) {
    const GenericCall::Event event = state->call().Next(kPoll, &first);
    if (event == GenericCall::Event::kMessage) {
      got_first = true;
      break;
    }
    if (event == GenericCall::Event::kFinished) {
      const absl::Status status = ToAbsl(state->call().status());
      if (!status.ok()) {
        SetError(request, response, HttpStatusFor(status.code()), status);
        return;
      }
      break;
    }
    if (stopping_) state->call().Cancel();
    if (Clock::now() >= give_up) break;  // then keep-alives until it speaks
  }
  if (got_first) {
    absl::StatusOr<std::string> json = ResponseToJson(state->method(), first);
    if (!json.ok()) {
      SetError(request, response, 500, json.status());
      return;
    }
    state->set_pending(ResultLine(*json));
  }
  response.status = 200;
  response.set_header("Vary", "Accept-Encoding");
  if (AcceptsGzip(request.get_header_value("Accept-Encoding"))) {
    state->set_gzip();
    response.set_header("Content-Encoding", "gzip");
  }
  response.set_chunked_content_provider(
      kNdjson,
      [state](size_t, httplib::DataSink& sink) { return state->Pump(sink); });
}

bool HttpGateway::CheckHost(const httplib::Request& request,
                            httplib::Response& response) {
  const absl::Status status =
      CheckHostHeader(request.get_header_value("Host"), options_.loopback);
  if (status.ok()) return true;
  SetError(request, response, 403, status);
  return false;
}

bool HttpGateway::CheckSameOrigin(const httplib::Request& request,
                                  httplib::Response& response) {
  const absl::Status status =
      evo::web::CheckSameOrigin(request.get_header_value("Origin"),
                                request.get_header_value("Sec-Fetch-Site"),
                                request.get_header_value("Host"), scheme());
  if (status.ok()) return true;
  SetError(request, response, 403, status);
  return false;
}

void HttpGateway::SetBody(const httplib::Request& request,
                          httplib::Response& response, std::string body,
                          absl::string_view content_type) {
  // A Range header is for the static files only: httplib would cut a JSON
  // body to it. (The request is httplib's own, not const; handlers only see
  // it as const.)
  const_cast<httplib::Request&>(request).ranges.clear();
  if (WantsGzip(request, body)) {
    std::string encoded = Gzip(body, kDynamicGzipLevel);
    if (!encoded.empty()) {
      body = std::move(encoded);
      response.set_header("Content-Encoding", "gzip");
    }
  }
  response.set_header("Vary", "Accept-Encoding");
  auto owned = std::make_shared<const std::string>(std::move(body));
  SetView(response, *owned, content_type, owned);
}

void HttpGateway::SetError(const httplib::Request& request,
                           httplib::Response& response, int http_status,
                           const absl::Status& status) {
  response.status = http_status;
  SetBody(request, response, ErrorJson(status), kJson);
}

}  // namespace evo::web

// evod's HTTP/JSON gateway (`--http`, proto/evo/v1/HTTP.md) against real evod
// processes on loopback: unary calls give what gRPC gives, server streams
// arrive as NDJSON lines, tokens and access rules are the service's own (the
// same codes and messages), bad requests are refused with the right status,
// cross-site and DNS-rebinding requests are refused, every response carries
// the security headers, the page and vendor files are served, streams are
// bounded (--http-max-streams) and freed when their client leaves, the HTTP
// port cannot be shared, and shutdown ends open streams.
#include <arpa/inet.h>
#include <httplib.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

constexpr char kApi[] = "/api/evo.v1.Evo/";
constexpr char kCsp[] =
    "default-src 'none'; script-src 'self'; style-src 'self'; "
    "img-src 'self' data: blob:; connect-src 'self'; font-src 'self'; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

// protobuf's JSON mapping of a message, as the gateway prints it.
std::string JsonOf(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  std::string json;
  EXPECT_TRUE(
      google::protobuf::util::MessageToJsonString(message, &json, options)
          .ok());
  return json;
}

template <typename M>
M Parse(const std::string& json) {
  M message;
  const auto status =
      google::protobuf::util::JsonStringToMessage(json, &message);
  EXPECT_TRUE(status.ok()) << status << ": " << json;
  return message;
}

// The "message" of an error JSON.
std::string MessageOf(const std::string& error_json) {
  const auto error = Parse<google::protobuf::Struct>(error_json);
  const auto it = error.fields().find("message");
  return it == error.fields().end() ? "" : it->second.string_value();
}

// The NDJSON lines of a stream's body, keep-alive (blank) lines dropped.
std::vector<std::string> Lines(const std::string& body) {
  std::vector<std::string> lines;
  for (absl::string_view line : absl::StrSplit(body, '\n')) {
    if (!line.empty()) lines.emplace_back(line);
  }
  return lines;
}

// The message of a {"result":...} line.
std::string ResultOf(const std::string& line) {
  EXPECT_THAT(line, StartsWith("{\"result\":"));
  const size_t start = sizeof "{\"result\":" - 1;
  return line.size() > start ? line.substr(start, line.size() - start - 1) : "";
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream contents;
  contents << in.rdbuf();
  return contents.str();
}

// A raw HTTP/1.1 connection, for what httplib::Client hides: holding a stream
// open, dropping it mid-way, reading the chunked body as it comes.
class RawConnection {
 public:
  explicit RawConnection(const std::string& address) {
    const size_t colon = address.rfind(':');
    int port = 0;
    EXPECT_TRUE(absl::SimpleAtoi(address.substr(colon + 1), &port));
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, address.substr(0, colon).c_str(), &to.sin_addr);
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    EXPECT_EQ(connect(fd_, reinterpret_cast<sockaddr*>(&to), sizeof to), 0);
  }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;
  ~RawConnection() { Close(); }

  // POSTs `json` to the API method.
  void Post(const std::string& method, const std::string& json,
            const std::string& host) {
    const std::string request = absl::StrCat(
        "POST ", kApi, method, " HTTP/1.1\r\nHost: ", host,
        "\r\nContent-Type: application/json\r\nContent-Length: ", json.size(),
        "\r\n\r\n", json);
    ASSERT_EQ(send(fd_, request.data(), request.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(request.size()));
  }

  // Reads until what was read contains `needle`, the peer closes, or the
  // timeout passes; returns everything read so far.
  const std::string& ReadUntil(const std::string& needle, int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(timeout_ms);
    while (!absl::StrContains(read_, needle) && !closed_ &&
           std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      char buffer[4096];
      const ssize_t n = recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) {
        closed_ = true;
      } else {
        read_.append(buffer, static_cast<size_t>(n));
      }
    }
    return read_;
  }

  bool closed() const { return closed_; }

  void Close() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  std::string read_;
  bool closed_ = false;
};

class EvodHttpTest : public EvodTest {
 protected:
  // Starts evod with --http 127.0.0.1:0 (plus `extra`), a gRPC client and an
  // HTTP client.
  void StartWeb(std::vector<std::string> extra = {},
                Auth auth = Auth::kInsecureNoAuth) {
    extra.insert(extra.begin(), {"--http", "127.0.0.1:0"});
    absl::StatusOr<EvodProcess> server =
        EvodProcess::Start(db_, 1, std::move(extra), auth);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::make_unique<EvodProcess>(*std::move(server));
    ASSERT_THAT(server_->web_url(), StartsWith("http://127.0.0.1:"));
    ASSERT_EQ(server_->web_url(), "http://" + server_->web_address() + "/");
    client_ = Connect(server_->address());
    http_ = NewHttpClient();
  }

  std::unique_ptr<httplib::Client> NewHttpClient() {
    auto http = std::make_unique<httplib::Client>(server_->web_address());
    http->set_read_timeout(60);
    return http;
  }

  // POSTs `json` to an evo.v1 method, with `headers`.
  httplib::Result Call(const std::string& method, const std::string& json,
                       const httplib::Headers& headers = {}) {
    return http_->Post(absl::StrCat(kApi, method).c_str(), headers, json,
                       "application/json");
  }

  static httplib::Headers Bearer(const std::string& token) {
    return {{"Authorization", "Bearer " + token}};
  }

  // `evod user add NAME`: its token.
  std::string AddUser(const std::string& name) {
    CommandResult added =
        RunCommand({EvodPath(), "user", "add", name, "--db", db_});
    EXPECT_EQ(added.exit_code, 0) << added.err;
    return std::string(absl::StripSuffix(added.out, "\n"));
  }

  // Expects an error response: the HTTP status and the JSON error body.
  static void ExpectError(const httplib::Result& result, int http_status,
                          absl::string_view code_name, int code,
                          absl::string_view message_part) {
    ASSERT_TRUE(result) << httplib::to_string(result.error());
    EXPECT_EQ(result->status, http_status) << result->body;
    EXPECT_EQ(result->get_header_value("Content-Type"), "application/json");
    EXPECT_THAT(result->body,
                StartsWith(absl::StrCat("{\"code\":", code, ",\"status\":\"",
                                        code_name, "\",\"message\":\"")));
    EXPECT_THAT(result->body, HasSubstr(message_part));
  }

  std::string CreateOverHttp(int size, const httplib::Headers& headers = {}) {
    httplib::Result created =
        Call("CreatePopulation",
             absl::StrCat(R"({"species":"walker2d","size":)", size,
                          R"(,"seed":"5","displayName":"web"})"),
             headers);
    EXPECT_TRUE(created);
    if (!created) return "";
    EXPECT_EQ(created->status, 200) << created->body;
    return Parse<v1::Population>(created->body).name();
  }

  std::unique_ptr<httplib::Client> http_;
};

TEST_F(EvodHttpTest, UnaryCallsGiveWhatGrpcGives) {
  StartWeb();
  const std::string name = CreateOverHttp(6);
  ASSERT_EQ(name, "populations/1");
  WaitIdle(client_.get(), name);
  httplib::Result got = Call("GetPopulation", R"({"name":"populations/1"})");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(got->get_header_value("Content-Type"), "application/json");
  v1::GetPopulationRequest request;
  request.set_name(name);
  ASSERT_OK_AND_ASSIGN(population, client_->GetPopulation(request));
  EXPECT_EQ(got->body, JsonOf(population));
  EXPECT_EQ(population.display_name(), "web");
  EXPECT_EQ(population.seed(), 5u);
  // Zeros are present; int64 is a string.
  EXPECT_THAT(got->body, HasSubstr(R"("generation":"0")"));
  EXPECT_THAT(got->body, HasSubstr(R"("failed":"0")"));
  // An empty body is {}.
  httplib::Result listed = Call("ListPopulations", "");
  ASSERT_TRUE(listed);
  EXPECT_EQ(listed->status, 200) << listed->body;
  ASSERT_OK_AND_ASSIGN(grpc_listed, client_->ListPopulations({}));
  EXPECT_EQ(listed->body, JsonOf(grpc_listed));
  // A response of 1 KiB or more is gzip-encoded when the client accepts it.
  httplib::Result page =
      Call("ListGenomes", R"({"population":"populations/1"})",
           {{"Accept-Encoding", "gzip"}});
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200) << page->body;
  EXPECT_GT(page->body.size(), 1024u);
  EXPECT_EQ(page->get_header_value("Content-Encoding"), "gzip");
  EXPECT_EQ(Parse<v1::ListGenomesResponse>(page->body).genomes_size(), 6);
}

// Over one keep-alive connection a call takes well under the 40 ms a delayed
// ACK would add (the gateway sets TCP_NODELAY; headers and body are separate
// writes).
TEST_F(EvodHttpTest, KeepAliveCallsAreNotDelayedByNagle) {
  StartWeb();
  http_->set_keep_alive(true);
  http_->set_tcp_nodelay(true);
  ASSERT_TRUE(Call("GetServerStatus", "{}"));  // connected
  constexpr int kCalls = 20;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kCalls; ++i) {
    httplib::Result status = Call("GetServerStatus", "{}");
    ASSERT_TRUE(status);
    ASSERT_EQ(status->status, 200);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start,
            kCalls * std::chrono::milliseconds(20));
}

TEST_F(EvodHttpTest, ServerStreamsAreNdjsonLines) {
  StartWeb();
  const std::string name = CreateOverHttp(6);
  httplib::Result evolved =
      Call("Evolve",
           absl::StrCat(R"({"population":")", name, R"(","generations":2})"));
  ASSERT_TRUE(evolved);
  EXPECT_EQ(evolved->status, 200);
  EXPECT_EQ(evolved->get_header_value("Content-Type"), "application/x-ndjson");
  EXPECT_EQ(evolved->get_header_value("Transfer-Encoding"), "chunked");
  std::vector<std::string> lines = Lines(evolved->body);
  ASSERT_FALSE(lines.empty());
  for (const std::string& line : lines) {
    Parse<v1::EvolutionProgress>(ResultOf(line));
  }
  const auto last = Parse<v1::EvolutionProgress>(ResultOf(lines.back()));
  EXPECT_EQ(last.generation(), 2);
  EXPECT_EQ(last.target_generation(), 2);
  EXPECT_EQ(last.evaluated(), 6);

  httplib::Result watched =
      Call("WatchEvolution", absl::StrCat(R"({"population":")", name, "\"}"));
  ASSERT_TRUE(watched);
  EXPECT_EQ(watched->status, 200);
  lines = Lines(watched->body);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(Parse<v1::EvolutionProgress>(ResultOf(lines.back())).state(),
            v1::IDLE);

  httplib::Result trace =
      Call("GetTrace", absl::StrCat(R"({"genome":")", last.best_genome(),
                                    R"(","framesPerChunk":100})"));
  ASSERT_TRUE(trace);
  EXPECT_EQ(trace->status, 200);
  lines = Lines(trace->body);
  ASSERT_GE(lines.size(), 2u);
  EXPECT_TRUE(Parse<v1::TraceChunk>(ResultOf(lines[0])).has_header());
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_TRUE(Parse<v1::TraceChunk>(ResultOf(lines[i])).has_frames());
  }

  // StreamGenomes: pages as lines, the same genomes as ListGenomes gives.
  httplib::Result streamed =
      Call("StreamGenomes",
           absl::StrCat(R"({"population":")", name, R"(","pageSize":4})"));
  ASSERT_TRUE(streamed);
  EXPECT_EQ(streamed->status, 200);
  lines = Lines(streamed->body);
  v1::ListGenomesRequest all;
  all.set_population(name);
  ASSERT_OK_AND_ASSIGN(listed, client_->ListAllGenomesByPage(all));
  ASSERT_EQ(listed.size(), 18u);  // generations 0 to 2 of 6
  ASSERT_EQ(lines.size(), 5u);    // 4 a line
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto page = Parse<v1::ListGenomesResponse>(ResultOf(lines[i]));
    ASSERT_EQ(page.genomes_size(), i < 4 ? 4 : 2);
    EXPECT_EQ(page.genomes(0).name(), listed[4 * i].name());
    EXPECT_EQ(page.has_total_size(), i == 0);
  }

  // A client that accepts gzip gets the stream gzip-encoded, line by line;
  // it decodes to the same lines (httplib's client inflates it).
  httplib::Result gzipped =
      Call("GetTrace",
           absl::StrCat(R"({"genome":")", last.best_genome(),
                        R"(","framesPerChunk":100})"),
           {{"Accept-Encoding", "gzip"}});
  ASSERT_TRUE(gzipped);
  EXPECT_EQ(gzipped->status, 200);
  EXPECT_EQ(gzipped->get_header_value("Content-Encoding"), "gzip");
  EXPECT_EQ(gzipped->body, trace->body);
  EXPECT_EQ(trace->get_header_value("Content-Encoding"), "");
}

// A stream whose call fails before its first message is a plain error.
TEST_F(EvodHttpTest, AStreamThatFailsAtOnceIsAPlainError) {
  StartWeb();
  ExpectError(Call("WatchEvolution", R"({"population":"populations/9"})"), 404,
              "NOT_FOUND", 5, "population 9 does not exist");
  ExpectError(Call("GetTrace", R"({"genome":"genomes/77"})"), 404, "NOT_FOUND",
              5, "genome 77 does not exist");
  ExpectError(
      Call("Evolve", R"({"population":"populations/1","generations":1})"), 404,
      "NOT_FOUND", 5, "population 1 does not exist");
}

TEST_F(EvodHttpTest, TokensAndAccessAreTheServicesOwn) {
  StartWeb({}, Auth::kRequired);
  // No token: the service's own UNAUTHENTICATED, word for word.
  client::ChannelOptions anonymous;
  anonymous.default_timeout = absl::Seconds(30);
  ASSERT_OK_AND_ASSIGN(grpc_anonymous, client::EvoClient::Connect(
                                           server_->address(), anonymous));
  const absl::Status grpc_refused = grpc_anonymous->GetServerStatus().status();
  ASSERT_EQ(grpc_refused.code(), absl::StatusCode::kUnauthenticated);
  httplib::Result refused = Call("GetServerStatus", "{}");
  ExpectError(refused, 401, "UNAUTHENTICATED", 16,
              "authorization: Bearer TOKEN");
  EXPECT_EQ(MessageOf(refused->body), grpc_refused.message());
  ExpectError(Call("WatchEvolution", R"({"population":"populations/1"})"), 401,
              "UNAUTHENTICATED", 16, "authorization: Bearer TOKEN");
  ExpectError(Call("GetServerStatus", "{}", Bearer("evo_not-a-real-token")),
              401, "UNAUTHENTICATED", 16, "unknown or revoked");

  const std::string alice = AddUser("alice");
  const std::string bob = AddUser("bob");
  const std::string name = CreateOverHttp(4, Bearer(alice));
  ASSERT_EQ(name, "populations/1");
  httplib::Result mine =
      Call("GetPopulation", R"({"name":"populations/1"})", Bearer(alice));
  ASSERT_TRUE(mine);
  EXPECT_EQ(mine->status, 200) << mine->body;
  EXPECT_EQ(Parse<v1::Population>(mine->body).owner(), "alice");
  // The token travels only in the Authorization header.
  ExpectError(
      http_->Post(absl::StrCat(kApi, "GetServerStatus?token=", alice,
                               "&access_token=", alice)
                      .c_str(),
                  {{"Cookie", "token=" + alice}}, "{}", "application/json"),
      401, "UNAUTHENTICATED", 16, "authorization: Bearer TOKEN");

  // A stranger: alice's private population does not exist, word for word as
  // an id that never existed.
  httplib::Result hidden =
      Call("GetPopulation", R"({"name":"populations/1"})", Bearer(bob));
  httplib::Result missing =
      Call("GetPopulation", R"({"name":"populations/2"})", Bearer(bob));
  ExpectError(hidden, 404, "NOT_FOUND", 5, "population 1 does not exist");
  ExpectError(missing, 404, "NOT_FOUND", 5, "population 2 does not exist");
  EXPECT_EQ(hidden->body, absl::StrReplaceAll(missing->body, {{"2", "1"}}));
  ExpectError(
      Call("WatchEvolution", R"({"population":"populations/1"})", Bearer(bob)),
      404, "NOT_FOUND", 5, "population 1 does not exist");

  // Revoked: the very next call fails.
  CommandResult revoked =
      RunCommand({EvodPath(), "user", "revoke", "alice", "--db", db_});
  ASSERT_EQ(revoked.exit_code, 0) << revoked.err;
  ExpectError(
      Call("GetPopulation", R"({"name":"populations/1"})", Bearer(alice)), 401,
      "UNAUTHENTICATED", 16, "unknown or revoked");
}

// The page learns whether to ask for a token without calling anything that
// would refuse it; the answer follows --insecure-no-auth and is not cached.
TEST_F(EvodHttpTest, ConfigTellsThePageWhetherTokensAreNeeded) {
  StartWeb();
  httplib::Result open = http_->Get("/api/config");
  ASSERT_TRUE(open);
  EXPECT_EQ(open->status, 200);
  EXPECT_EQ(open->body, R"({"authRequired":false})");
  EXPECT_EQ(open->get_header_value("Cache-Control"), "no-store");
  EXPECT_EQ(http_->Get("/api/config", {{"Origin", "http://evil.example"}})->status,
            403);
  server_->Stop();
  StartWeb({}, Auth::kRequired);
  httplib::Result closed = http_->Get("/api/config");
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->body, R"({"authRequired":true})");
}

TEST_F(EvodHttpTest, BadRequestsAreRefusedWithTheirStatus) {
  StartWeb();
  ExpectError(Call("GetPopulation", R"({"name":)"), 400, "INVALID_ARGUMENT", 3,
              "invalid JSON for evo.v1.GetPopulationRequest");
  ExpectError(Call("GetPopulation", R"({"name":"populations/1","colour":1})"),
              400, "INVALID_ARGUMENT", 3, "colour");
  ExpectError(Call("CreatePopulation", R"({"size":"big"})"), 400,
              "INVALID_ARGUMENT", 3, "size");
  // The service's own validation, verbatim.
  ExpectError(Call("CreatePopulation", R"({"species":"walker2d","size":1})"),
              400, "INVALID_ARGUMENT", 3, "size");
  ExpectError(http_->Post(absl::StrCat(kApi, "GetServerStatus").c_str(), "{}",
                          "text/plain"),
              415, "INVALID_ARGUMENT", 3,
              "Content-Type must be application/json");
  ExpectError(Call("NoSuchMethod", "{}"), 404, "UNIMPLEMENTED", 12,
              "evo.v1.Evo has no method \\\"NoSuchMethod\\\"");
  ExpectError(Call("BatchEvaluate", "{}"), 501, "UNIMPLEMENTED", 12,
              "use gRPC");
  // Range is for the static files: ignored here and on errors.
  httplib::Result ranged =
      Call("GetServerStatus", "{}", {{"Range", "bytes=0-3"}});
  ASSERT_TRUE(ranged);
  EXPECT_EQ(ranged->status, 200);
  EXPECT_THAT(ranged->body, StartsWith("{\"workers\":1,"));
  ExpectError(Call("NoSuchMethod", "{}", {{"Range", "bytes=0-3"}}), 404,
              "UNIMPLEMENTED", 12, "NoSuchMethod");
  ExpectError(Call("GetServerStatus", std::string((4 << 20) + 1, ' ')), 413,
              "RESOURCE_EXHAUSTED", 8, "larger than 4194304 bytes");
  ExpectError(http_->Get("/api/evo.v1.Evo/GetServerStatus"), 404, "NOT_FOUND",
              5, "nothing at GET");
  ExpectError(http_->Get("/elsewhere"), 404, "NOT_FOUND", 5, "nothing at GET");
}

TEST_F(EvodHttpTest, CrossSiteAndRebindingRequestsAreRefused) {
  StartWeb();
  const std::string self = "http://" + server_->web_address();
  ExpectError(
      Call("GetServerStatus", "{}", {{"Origin", "http://evil.example"}}), 403,
      "PERMISSION_DENIED", 7, "cross-origin request refused");
  ExpectError(Call("GetServerStatus", "{}", {{"Sec-Fetch-Site", "cross-site"}}),
              403, "PERMISSION_DENIED", 7, "cross-origin request refused");
  ExpectError(Call("GetServerStatus", "{}", {{"Sec-Fetch-Site", "same-site"}}),
              403, "PERMISSION_DENIED", 7, "cross-origin request refused");
  httplib::Result same =
      Call("GetServerStatus", "{}",
           {{"Origin", self}, {"Sec-Fetch-Site", "same-origin"}});
  ASSERT_TRUE(same);
  EXPECT_EQ(same->status, 200) << same->body;

  // DNS rebinding: a loopback evod answers only loopback names.
  const std::string port =
      server_->web_address().substr(server_->web_address().rfind(':') + 1);
  const httplib::Headers evil = {{"Host", "evil.example:" + port}};
  ExpectError(Call("GetServerStatus", "{}", evil), 403, "PERMISSION_DENIED", 7,
              "DNS rebinding");
  ExpectError(http_->Get("/", evil), 403, "PERMISSION_DENIED", 7,
              "DNS rebinding");
  ExpectError(http_->Get("/static/vendor/three.module.js", evil), 403,
              "PERMISSION_DENIED", 7, "DNS rebinding");
  for (const std::string& host : {"localhost:" + port, "127.0.0.2:" + port}) {
    httplib::Result ok = http_->Get("/", {{"Host", host}});
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200) << host;
  }

  // No CORS, ever: a preflight is refused without Access-Control-* headers.
  httplib::Result preflight = http_->Options(
      absl::StrCat(kApi, "GetServerStatus").c_str(),
      {{"Origin", "http://evil.example"},
       {"Access-Control-Request-Method", "POST"},
       {"Access-Control-Request-Headers", "authorization,content-type"}});
  ExpectError(preflight, 403, "PERMISSION_DENIED", 7,
              "cross-origin request refused");
  for (const auto& [header, value] : preflight->headers) {
    EXPECT_FALSE(absl::StartsWithIgnoreCase(header, "Access-Control-"))
        << header;
  }
}

TEST_F(EvodHttpTest, EveryResponseCarriesTheSecurityHeaders) {
  StartWeb();
  const std::vector<std::pair<std::string, httplib::Result>> responses = [&] {
    std::vector<std::pair<std::string, httplib::Result>> r;
    r.emplace_back("/", http_->Get("/"));
    r.emplace_back("static", http_->Get("/static/vendor/uPlot.min.css"));
    r.emplace_back("404", http_->Get("/nothing"));
    r.emplace_back("api", Call("GetServerStatus", "{}"));
    r.emplace_back("api error", Call("GetPopulation", R"({"name":"x"})"));
    r.emplace_back("api stream", Call("WatchEvolution", "{}"));
    return r;
  }();
  for (const auto& [what, result] : responses) {
    ASSERT_TRUE(result) << what;
    EXPECT_EQ(result->get_header_value("Content-Security-Policy"), kCsp)
        << what;
    EXPECT_EQ(result->get_header_value("X-Content-Type-Options"), "nosniff");
    EXPECT_EQ(result->get_header_value("Referrer-Policy"), "no-referrer");
    EXPECT_EQ(result->get_header_value("X-Frame-Options"), "DENY");
    EXPECT_EQ(result->get_header_value("Cross-Origin-Opener-Policy"),
              "same-origin");
    EXPECT_EQ(result->get_header_value("Cross-Origin-Resource-Policy"),
              "same-origin");
    EXPECT_EQ(result->get_header_value("Cache-Control"),
              absl::StartsWith(what, "api") ? "no-store" : "")
        << what;
    for (const auto& [header, value] : result->headers) {
      EXPECT_FALSE(absl::StartsWithIgnoreCase(header, "Access-Control-"))
          << what << ": " << header;
    }
  }
}

TEST_F(EvodHttpTest, ThePageAndTheVendorFilesAreServed) {
  StartWeb();
  httplib::Result page = http_->Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(page->body, ReadFileBytes(absl::StrCat(
                            EVO_SOURCE_DIR, "/server/web/static/index.html")));
  const std::string module_js = ReadFileBytes(absl::StrCat(
      EVO_SOURCE_DIR, "/server/web/node_modules/three/build/three.module.js"));
  httplib::Result three = http_->Get("/static/vendor/three.module.js");
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  EXPECT_EQ(three->get_header_value("Content-Type"), "text/javascript");
  EXPECT_EQ(three->body, module_js);
  httplib::Result license = http_->Get("/static/vendor/uPlot-LICENSE.txt");
  ASSERT_TRUE(license);
  EXPECT_EQ(license->get_header_value("Content-Type"),
            "text/plain; charset=utf-8");
  EXPECT_THAT(license->body, HasSubstr("MIT"));
  httplib::Result range =
      http_->Get("/static/vendor/uPlot-LICENSE.txt", {{"Range", "bytes=4-9"}});
  ASSERT_TRUE(range);
  EXPECT_EQ(range->status, 206);
  EXPECT_EQ(range->body, license->body.substr(4, 6));

  // gzip when accepted, never brotli (httplib's would cost seconds).
  const httplib::Headers browser = {{"Accept-Encoding", "gzip, deflate, br"}};
  httplib::Result decoded =
      http_->Get("/static/vendor/three.module.js", browser);
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded->body, module_js);  // httplib's client decoded it
  http_->set_decompress(false);
  httplib::Result gzipped =
      http_->Get("/static/vendor/three.module.js", browser);
  ASSERT_TRUE(gzipped);
  EXPECT_EQ(gzipped->get_header_value("Content-Encoding"), "gzip");
  EXPECT_EQ(gzipped->get_header_value("Vary"), "Accept-Encoding");
  EXPECT_LT(gzipped->body.size(), module_js.size() / 2);
  httplib::Result core =
      http_->Get("/static/vendor/three.core.js", {{"Accept-Encoding", "br"}});
  ASSERT_TRUE(core);
  EXPECT_EQ(core->get_header_value("Content-Encoding"), "");
  EXPECT_GT(core->body.size(), 1000000u);

  ExpectError(http_->Get("/static/nope.js"), 404, "NOT_FOUND", 5,
              "no file /static/nope.js");
  ExpectError(http_->Get("/static/../CMakeLists.txt"), 404, "NOT_FOUND", 5, "");
  ExpectError(http_->Get("/index.html"), 404, "NOT_FOUND", 5, "");
}

TEST_F(EvodHttpTest, ASecondEvodOnTheSameHttpPortFails) {
  StartWeb();
  const std::string second_db = dir_ + "/second.db";
  // `timeout`: were the port shared, the second evod would serve on.
  CommandResult second = RunCommand(
      {"/usr/bin/timeout", "30", EvodPath(), "--db", second_db, "--listen",
       "127.0.0.1:0", "--http", server_->web_address(), "--insecure-no-auth"});
  EXPECT_EQ(second.exit_code, 1) << second.out << second.err;
  EXPECT_THAT(second.err,
              HasSubstr(absl::StrCat("cannot listen on ",
                                     server_->web_address(), " for HTTP")));
  EXPECT_THAT(second.err, HasSubstr("in use"));
  EXPECT_THAT(second.out, Not(HasSubstr("evod listening on")));
  // The first one still serves.
  httplib::Result page = http_->Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
}

TEST_F(EvodHttpTest, InsecureNoAuthNeedsALoopbackHttpAddress) {
  for (const char* http : {"0.0.0.0:0", "[::]:0", "10.1.2.3:0"}) {
    CommandResult run =
        RunCommand({EvodPath(), "--db", db_, "--listen", "127.0.0.1:0",
                    "--http", http, "--insecure-no-auth"});
    EXPECT_EQ(run.exit_code, 2) << http << ": " << run.err;
    EXPECT_THAT(run.err, HasSubstr(absl::StrCat(
                             "--insecure-no-auth is refused on ", http)));
  }
  CommandResult bad = RunCommand(
      {EvodPath(), "--db", db_, "--http", "127.0.0.1", "--insecure-no-auth"});
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("--http is \"127.0.0.1\""));
}

// Opens a stream on a raw connection and waits for its first line.
void OpenStream(RawConnection& connection, const std::string& method,
                const std::string& json, const std::string& host) {
  connection.Post(method, json, host);
  const std::string& read = connection.ReadUntil("}}\n", 30000);
  ASSERT_THAT(read, StartsWith("HTTP/1.1 200 OK\r\n"));
  ASSERT_THAT(read, HasSubstr("\r\n{\"result\":"));
}

TEST_F(EvodHttpTest, ADroppedStreamFreesItsSlot) {
  constexpr int kMaxStreams = 3;
  StartWeb({"--http-max-streams", absl::StrCat(kMaxStreams)});
  const std::string name = CreateOverHttp(10);
  httplib::Result started =
      Call("Evolve", absl::StrCat(R"({"population":")", name,
                                  R"(","generations":10000,"detach":true})"));
  ASSERT_TRUE(started);
  ASSERT_EQ(started->status, 200) << started->body;
  const std::string watch = absl::StrCat(R"({"population":")", name, "\"}");
  const std::string host = server_->web_address();
  // Open and drop max + 5 streams mid-way, one after another. A slot is freed
  // within a poll (250 ms) of its client leaving; a full house is retried.
  for (int i = 0; i < kMaxStreams + 5; ++i) {
    bool opened = false;
    for (int attempt = 0; attempt < 40 && !opened; ++attempt) {
      RawConnection connection(host);
      connection.Post("WatchEvolution", watch, host);
      const std::string& read = connection.ReadUntil("\r\n\r\n", 30000);
      opened = absl::StartsWith(read, "HTTP/1.1 200 OK\r\n");
      if (!opened) {
        ASSERT_THAT(read, StartsWith("HTTP/1.1 429 "));
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      connection.ReadUntil("}}\n", 30000);
    }  // dropped here, mid-stream
    ASSERT_TRUE(opened) << "stream " << i;
  }
  // Every slot comes back: max streams open at once.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  std::vector<std::unique_ptr<RawConnection>> held;
  for (int i = 0; i < kMaxStreams; ++i) {
    held.push_back(std::make_unique<RawConnection>(host));
    OpenStream(*held.back(), "WatchEvolution", watch, host);
  }
  ExpectError(Call("WatchEvolution", watch), 429, "RESOURCE_EXHAUSTED", 8,
              "--http-max-streams");
  // Unary calls still go through with every stream slot taken.
  httplib::Result status = Call("GetServerStatus", "{}");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->status, 200);
  held.clear();
  httplib::Result cancelled =
      Call("CancelEvolution", absl::StrCat(R"({"population":")", name, "\"}"));
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
}

TEST_F(EvodHttpTest, AWatchSessionStreamLastsAndShutdownEndsIt) {
  StartWeb({"--http-max-streams", "2"});
  const std::string name = CreateOverHttp(4);
  httplib::Result session =
      Call("CreateSession", absl::StrCat(R"({"population":")", name, "\"}"));
  ASSERT_TRUE(session);
  ASSERT_EQ(session->status, 200) << session->body;
  const std::string watch = absl::StrCat(
      R"({"session":")", Parse<v1::Session>(session->body).name(), "\"}");
  const std::string host = server_->web_address();
  RawConnection first(host);
  auto second = std::make_unique<RawConnection>(host);
  OpenStream(first, "WatchSession", watch, host);
  OpenStream(*second, "WatchSession", watch, host);
  EXPECT_THAT(first.ReadUntil("SNAPSHOT", 10000), HasSubstr("\"SNAPSHOT\""));
  ExpectError(Call("WatchSession", watch), 429, "RESOURCE_EXHAUSTED", 8,
              "at most 2 at once over HTTP (evod --http-max-streams)");
  // A quiet stream whose client leaves frees its slot too (within a poll):
  // nothing is written to it, so the gateway notices the closed socket.
  second.reset();
  bool reopened = false;
  for (int attempt = 0; attempt < 40 && !reopened; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    second = std::make_unique<RawConnection>(host);
    second->Post("WatchSession", watch, host);
    reopened = absl::StartsWith(second->ReadUntil("\r\n\r\n", 10000),
                                "HTTP/1.1 200 OK\r\n");
  }
  ASSERT_TRUE(reopened);
  // A quiet stream sends blank keep-alive lines (every 5 s).
  EXPECT_THAT(first.ReadUntil("\r\n1\r\n\n\r\n", 15000),
              HasSubstr("\r\n1\r\n\n\r\n"));

  // SIGTERM: the streams end with UNAVAILABLE and a complete body.
  const auto stop_start = std::chrono::steady_clock::now();
  EXPECT_EQ(server_->Stop(), 0);
  const auto stop_time = std::chrono::steady_clock::now() - stop_start;
  EXPECT_LT(stop_time, std::chrono::seconds(10));
  for (RawConnection* stream : {&first, second.get()}) {
    const std::string& read = stream->ReadUntil("\r\n0\r\n\r\n", 10000);
    EXPECT_THAT(read, HasSubstr("{\"error\":{\"code\":14,\"status\":"
                                "\"UNAVAILABLE\",\"message\":\"evod is "
                                "shutting down\"}}\n"));
    EXPECT_THAT(read, HasSubstr("\r\n0\r\n\r\n"));
  }
}

// HTTPS with the --tls-cert/--tls-key of gRPC.
TEST_F(EvodHttpTest, TlsServesHttps) {
  const std::string cert = dir_ + "/cert.pem", key = dir_ + "/key.pem";
  CommandResult made = MakeSelfSignedCertificate(cert, key);
  ASSERT_EQ(made.exit_code, 0) << made.err;
  absl::StatusOr<EvodProcess> server = EvodProcess::Start(
      db_, 1, {"--http", "127.0.0.1:0", "--tls-cert", cert, "--tls-key", key});
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = std::make_unique<EvodProcess>(*std::move(server));
  ASSERT_EQ(server_->web_url(), "https://" + server_->web_address() + "/");
  const std::string address = server_->web_address();
  const size_t colon = address.rfind(':');
  int port = 0;
  ASSERT_TRUE(absl::SimpleAtoi(address.substr(colon + 1), &port));
  httplib::SSLClient https(address.substr(0, colon), port);
  https.set_ca_cert_path(cert.c_str());
  https.enable_server_certificate_verification(true);
  httplib::Result page = https.Get("/");
  ASSERT_TRUE(page) << httplib::to_string(page.error());
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Security-Policy"), kCsp);
  httplib::Result status =
      https.Post(absl::StrCat(kApi, "GetServerStatus").c_str(),
                 {{"Origin", "https://" + address}}, "{}", "application/json");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->status, 200) << status->body;
  // Plain HTTP to the HTTPS port gets nowhere.
  httplib::Client plain(address);
  plain.set_read_timeout(5);
  httplib::Result refused = plain.Get("/");
  EXPECT_TRUE(!refused || refused->status != 200);
}

}  // namespace
}  // namespace evo::testing

// evo.v1 over JSON, the pure half of the HTTP gateway (http_gateway.h): finds a
// method of evo.v1.Evo by name in protobuf's generated descriptor pool, turns a
// request's JSON (protobuf's JSON mapping) into the binary message the gRPC
// service reads and a binary response back into JSON, and maps a gRPC status
// to an HTTP status and the gateway's error JSON. No method is named here:
// everything comes from the descriptors, so an RPC added to evo.proto works
// over HTTP as soon as it is compiled in. The mapping is documented in
// proto/evo/v1/HTTP.md.
//
// No I/O, no state: every function is thread-safe.
#ifndef EVO_SERVER_WEB_JSON_TRANSCODER_H_
#define EVO_SERVER_WEB_JSON_TRANSCODER_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/descriptor.h"

namespace evo::web {

// The gRPC service the gateway serves.
inline constexpr char kServiceName[] = "evo.v1.Evo";

// How messages flow in a method.
enum class CallShape {
  kUnary,            // one request, one response
  kServerStreaming,  // one request, a stream of responses
  kClientStreaming,  // a stream of requests (with one or many responses)
};

struct Method {
  // In the generated pool: lives as long as the process.
  const google::protobuf::MethodDescriptor* descriptor = nullptr;
  std::string path;  // the gRPC method path, "/evo.v1.Evo/GetPopulation"
  CallShape shape = CallShape::kUnary;
};

// The method of evo.v1.Evo called `name` ("GetPopulation"); NOT_FOUND naming
// it when the service has none.
absl::StatusOr<Method> FindMethod(absl::string_view name);

// The binary request message of `method` from its JSON. Empty (or blank) JSON
// means `{}`. INVALID_ARGUMENT with the parser's message (which names an
// unknown field or the value that does not fit) when it does not parse.
absl::StatusOr<std::string> JsonToRequest(const Method& method,
                                          absl::string_view json);

// The JSON of a binary response message of `method`: protobuf's JSON mapping
// with lowerCamelCase names and every primitive field present (zeros too),
// int64 as strings. INTERNAL if the bytes do not parse.
absl::StatusOr<std::string> ResponseToJson(const Method& method,
                                           absl::string_view binary);

// The HTTP status for a gRPC status code, as grpc-gateway maps it (OK 200,
// INVALID_ARGUMENT 400, NOT_FOUND 404, ...; anything unknown 500).
int HttpStatusFor(absl::StatusCode code);

// {"code":5,"status":"NOT_FOUND","message":"..."}: the code's number and name
// and the message verbatim (JSON-escaped; bytes that are not UTF-8 become
// U+FFFD).
std::string ErrorJson(const absl::Status& status);

// One line of a streamed response: {"result":<json>}\n.
std::string ResultLine(absl::string_view message_json);
// The last line of a stream that ends with an error: {"error":{...}}\n.
std::string ErrorLine(const absl::Status& status);

// `text` as a JSON string literal, quotes included.
std::string JsonQuote(absl::string_view text);

}  // namespace evo::web

#endif  // EVO_SERVER_WEB_JSON_TRANSCODER_H_

// One record per evo.v1 call, kept by a server interceptor:
//   * every call gets a request id (16 hex digits), sent back to the client in
//     the trailing metadata "x-request-id";
//   * an INTERNAL (or UNKNOWN, DATA_LOSS) answer never reaches the client
//     with its detail, which may hold SQL or file paths: the detail goes to
//     the log with the id, and the client reads "internal error (request id
//     ID); the server's log has the detail";
//   * with `every_call`, one line per call: method, user, status, duration and
//     id (evod --log-requests).
//
// Handlers tell the log who the caller is (NoteUser, from authentication);
// the interceptor forgets it when the call ends.
//
// Thread-safe. The CallLog must outlive the server it is installed in.
#ifndef EVO_SERVER_SERVICE_CALL_LOG_H_
#define EVO_SERVER_SERVICE_CALL_LOG_H_

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>

#include "absl/base/thread_annotations.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"

namespace evo::service {

// gRPC's names for status codes, as clients print them ("NOT_FOUND"; "?"
// for a code it does not define).
const char* StatusCodeName(grpc::StatusCode code);

class CallLog {
 public:
  // Receives each finished log line (no trailing newline). Called from gRPC's
  // threads, concurrently.
  using Sink = std::function<void(absl::string_view line)>;

  // Told of every finished call: its method ("/evo.v1.Evo/Mutate"), the
  // status code the client gets, and how long the call took. Called from
  // gRPC's threads, concurrently.
  using Observer = std::function<void(absl::string_view method,
                                      grpc::StatusCode code, double seconds)>;

  // `every_call`: a line for every call; otherwise only for internal errors.
  // `observer` may be null.
  CallLog(bool every_call, Sink sink, Observer observer = nullptr);
  CallLog(const CallLog&) = delete;
  CallLog& operator=(const CallLog&) = delete;

  // Records the authenticated user of the call in `context`.
  void NoteUser(const grpc::ServerContextBase* context,
                const std::string& user);

  // A new interceptor factory for grpc::ServerBuilder; it refers to this log.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
  NewInterceptorFactory();

  // For the interceptor (call_log.cc).
  std::string NextRequestId();
  std::string TakeUser(const grpc::ServerContextBase* context);
  bool every_call() const { return every_call_; }
  void Write(absl::string_view line) { sink_(line); }
  void Observe(absl::string_view method, grpc::StatusCode code,
               double seconds) {
    if (observer_) observer_(method, code, seconds);
  }

 private:
  const bool every_call_;
  const Sink sink_;
  const Observer observer_;
  const uint64_t seed_;
  std::atomic<uint64_t> counter_{0};
  absl::Mutex mu_;
  std::unordered_map<const grpc::ServerContextBase*, std::string> users_
      ABSL_GUARDED_BY(mu_);
};

}  // namespace evo::service

#endif  // EVO_SERVER_SERVICE_CALL_LOG_H_

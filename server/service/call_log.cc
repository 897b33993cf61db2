#include "server/service/call_log.h"

#include <chrono>
#include <random>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace evo::service {
namespace {

using grpc::experimental::InterceptionHookPoints;

// Mixes a counter into well-spread 64-bit ids (splitmix64's finaliser), so
// that ids are unique within the process and do not reveal the call count.
uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

bool IsInternal(grpc::StatusCode code) {
  return code == grpc::StatusCode::INTERNAL ||
         code == grpc::StatusCode::UNKNOWN ||
         code == grpc::StatusCode::DATA_LOSS;
}


class CallLogInterceptor : public grpc::experimental::Interceptor {
 public:
  CallLogInterceptor(CallLog* log, grpc::experimental::ServerRpcInfo* info)
      : log_(log),
        context_(info->server_context()),
        method_(info->method()),
        id_(log->NextRequestId()),
        start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            InterceptionHookPoints::PRE_SEND_STATUS)) {
      Finish(methods);
    }
    methods->Proceed();
  }

 private:
  void Finish(grpc::experimental::InterceptorBatchMethods* methods) {
    methods->GetSendTrailingMetadata()->emplace("x-request-id", id_);
    grpc::Status status = methods->GetSendStatus();
    const std::string user = log_->TakeUser(context_);
    const double ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start_)
                          .count();
    const bool internal = IsInternal(status.error_code());
    if (internal || log_->every_call()) {
      std::string line = absl::StrFormat(
          "evod call %s %s user=%s status=%s ms=%.1f", id_, method_,
          user.empty() ? "-" : user, StatusCodeName(status.error_code()), ms);
      if (internal) absl::StrAppend(&line, " detail=", status.error_message());
      log_->Write(line);
    }
    log_->Observe(method_, status.error_code(), ms / 1e3);
    if (internal) {
      methods->ModifySendStatus(grpc::Status(
          status.error_code(),
          absl::StrCat("internal error (request id ", id_,
                       "); the server's log has the detail")));
    }
  }

  CallLog* const log_;
  const grpc::ServerContextBase* const context_;
  const std::string method_;
  const std::string id_;
  const std::chrono::steady_clock::time_point start_;
};

class CallLogFactory
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit CallLogFactory(CallLog* log) : log_(log) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new CallLogInterceptor(log_, info);
  }

 private:
  CallLog* const log_;
};

}  // namespace

const char* StatusCodeName(grpc::StatusCode code) {
  static constexpr const char* kNames[] = {
      "OK",           "CANCELLED",          "UNKNOWN",
      "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
      "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED",
      "FAILED_PRECONDITION", "ABORTED",       "OUT_OF_RANGE",
      "UNIMPLEMENTED", "INTERNAL",          "UNAVAILABLE",
      "DATA_LOSS",     "UNAUTHENTICATED"};
  const int i = static_cast<int>(code);
  return i >= 0 && i < 17 ? kNames[i] : "?";
}

CallLog::CallLog(bool every_call, Sink sink, Observer observer)
    : every_call_(every_call),
      sink_(std::move(sink)),
      observer_(std::move(observer)),
      seed_((static_cast<uint64_t>(std::random_device()()) << 32) ^
            std::random_device()()) {}

void CallLog::NoteUser(const grpc::ServerContextBase* context,
                       const std::string& user) {
  absl::MutexLock lock(&mu_);
  users_[context] = user;
}

std::string CallLog::TakeUser(const grpc::ServerContextBase* context) {
  absl::MutexLock lock(&mu_);
  auto found = users_.find(context);
  if (found == users_.end()) return "";
  std::string user = std::move(found->second);
  users_.erase(found);
  return user;
}

std::string CallLog::NextRequestId() {
  return absl::StrFormat("%016x", Mix(seed_ + counter_.fetch_add(1)));
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
CallLog::NewInterceptorFactory() {
  return std::make_unique<CallLogFactory>(this);
}

}  // namespace evo::service

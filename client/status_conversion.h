// grpc::Status <-> absl::Status, the one place where the two meet on the client
// side. gRPC and Abseil number the canonical codes identically (0 OK .. 16
// UNAUTHENTICATED), so the conversion keeps the code and the message.
#ifndef EVO_CLIENT_STATUS_CONVERSION_H_
#define EVO_CLIENT_STATUS_CONVERSION_H_

#include <string>

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace evo::client {

// The gRPC status as an absl::Status with the same code and message. A code
// outside gRPC's canonical range (which a conforming peer never sends) becomes
// UNKNOWN, with the number kept in the message.
inline absl::Status ToAbslStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  const int code = static_cast<int>(status.error_code());
  if (code < 0 || code > static_cast<int>(absl::StatusCode::kUnauthenticated)) {
    return absl::UnknownError("gRPC status " + std::to_string(code) + ": " +
                              status.error_message());
  }
  return absl::Status(static_cast<absl::StatusCode>(code),
                      status.error_message());
}

// The reverse, for tests and fakes that implement the service in-process.
inline grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      std::string(status.message()));
}

}  // namespace evo::client

#endif  // EVO_CLIENT_STATUS_CONVERSION_H_

// Early-return helpers for absl::Status and absl::StatusOr (this Abseil has
// none), for every layer of the server. The gRPC handlers' forms, which
// return a grpc::Status, are EVO_GRPC_RETURN_IF_ERROR and
// EVO_GRPC_ASSIGN_OR_RETURN (server/service/evo_service.h).
#ifndef EVO_SERVER_BASE_STATUS_MACROS_H_
#define EVO_SERVER_BASE_STATUS_MACROS_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Returns the status of `expr` (an absl::Status) when it is not OK.
#define EVO_RETURN_IF_ERROR(expr)           \
  do {                                      \
    const absl::Status evo_status = (expr); \
    if (!evo_status.ok()) {                 \
      return evo_status;                    \
    }                                       \
  } while (false)

// `lhs = value of expr` (an absl::StatusOr), or returns its status when not
// OK. `lhs` may declare a variable: EVO_ASSIGN_OR_RETURN(auto x, F());
#define EVO_ASSIGN_OR_RETURN(lhs, expr) \
  EVO_ASSIGN_OR_RETURN_IMPL(EVO_STATUS_CONCAT(evo_statusor_, __LINE__), lhs, expr)

#define EVO_ASSIGN_OR_RETURN_IMPL(statusor, lhs, expr) \
  auto statusor = (expr);                              \
  if (!statusor.ok()) {                                \
    return std::move(statusor).status();               \
  }                                                    \
  lhs = *std::move(statusor)

#define EVO_STATUS_CONCAT_INNER(a, b) a##b
#define EVO_STATUS_CONCAT(a, b) EVO_STATUS_CONCAT_INNER(a, b)

#endif  // EVO_SERVER_BASE_STATUS_MACROS_H_

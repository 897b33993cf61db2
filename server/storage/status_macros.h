// Internal to server/storage: early-return helpers for absl::Status (this
// Abseil has none).
#ifndef EVO_SERVER_STORAGE_STATUS_MACROS_H_
#define EVO_SERVER_STORAGE_STATUS_MACROS_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Returns the status of `expr` (an absl::Status) when it is not OK.
#define EVO_STORAGE_RETURN_IF_ERROR(expr)           \
  do {                                              \
    const absl::Status evo_storage_status = (expr); \
    if (!evo_storage_status.ok()) {                 \
      return evo_storage_status;                    \
    }                                               \
  } while (false)

// `lhs = value of expr` (an absl::StatusOr), or returns its status when not OK.
// `lhs` may declare a variable: EVO_STORAGE_ASSIGN_OR_RETURN(auto x, F());
#define EVO_STORAGE_ASSIGN_OR_RETURN(lhs, expr) \
  EVO_STORAGE_ASSIGN_OR_RETURN_IMPL(            \
      EVO_STORAGE_CONCAT(evo_storage_statusor_, __LINE__), lhs, expr)

#define EVO_STORAGE_ASSIGN_OR_RETURN_IMPL(statusor, lhs, expr) \
  auto statusor = (expr);                                      \
  if (!statusor.ok()) {                                        \
    return std::move(statusor).status();                       \
  }                                                            \
  lhs = *std::move(statusor)

#define EVO_STORAGE_CONCAT_INNER(a, b) a##b
#define EVO_STORAGE_CONCAT(a, b) EVO_STORAGE_CONCAT_INNER(a, b)

#endif  // EVO_SERVER_STORAGE_STATUS_MACROS_H_

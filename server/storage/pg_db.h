// Internal to server/storage: a thin C++ layer over libpq for the PostgreSQL
// store (pg_store.h). Every value crosses the wire in PostgreSQL's binary
// format, so doubles (-0.0, denormals, infinities) and uint64 bit patterns
// arrive exactly as they were sent; there is no text conversion anywhere.
//
// A PgConnection is used by one thread at a time (the store's pool hands it
// out). It prepares each distinct SQL text once and keeps the prepared
// statement for its lifetime.
#ifndef EVO_SERVER_STORAGE_PG_DB_H_
#define EVO_SERVER_STORAGE_PG_DB_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"

struct pg_conn;
struct pg_result;

namespace evo::storage::internal {

// Parameters $1, $2, ... of one statement, in order, each with its type.
class PgParams {
 public:
  PgParams& Int(int64_t value);    // bigint
  PgParams& Double(double value);  // double precision, bit-exact
  PgParams& Text(absl::string_view value);
  PgParams& Bytes(absl::string_view value);  // bytea
  PgParams& Bool(bool value);
  PgParams& IntArray(const std::vector<int64_t>& values);  // bigint[]
  // bigint[], double precision[] and text[] with NULL elements (nullopt).
  PgParams& NullableIntArray(const std::vector<std::optional<int64_t>>& values);
  PgParams& DoubleArray(const std::vector<std::optional<double>>& values);
  PgParams& TextArray(const std::vector<std::string>& values);
  PgParams& BytesArray(const std::vector<std::string>& values);  // bytea[]
  PgParams& NullDouble();
  PgParams& NullInt();

  int size() const { return static_cast<int>(values_.size()); }
  const std::vector<unsigned int>& types() const { return types_; }
  const std::vector<std::string>& values() const { return values_; }
  const std::vector<bool>& nulls() const { return nulls_; }

 private:
  PgParams& Add(unsigned int type, std::string bytes, bool null = false);
  // One-dimensional array of `element` type, each element's binary bytes or
  // nullopt for NULL.
  PgParams& AddArray(unsigned int array_type, unsigned int element,
                     const std::vector<std::optional<std::string>>& elements);
  std::vector<unsigned int> types_;  // OIDs
  std::vector<std::string> values_;  // binary
  std::vector<bool> nulls_;
};

// The rows of one statement's result, binary. Column accessors check nothing
// beyond the column's type: callers read the columns their SQL selects.
class PgResult {
 public:
  explicit PgResult(pg_result* result);
  PgResult(PgResult&& other) noexcept;
  PgResult& operator=(PgResult&& other) noexcept;
  PgResult(const PgResult&) = delete;
  PgResult& operator=(const PgResult&) = delete;
  ~PgResult();

  int rows() const;
  // Rows an INSERT, UPDATE or DELETE touched.
  int64_t affected() const;
  bool IsNull(int row, int column) const;
  // smallint, integer or bigint; 0 for NULL.
  int64_t Int(int row, int column) const;
  double Double(int row, int column) const;  // 0 for NULL
  bool Bool(int row, int column) const;
  std::string Text(int row, int column) const;  // text or bytea, raw bytes
  std::vector<int64_t> IntArray(int row, int column) const;  // bigint[]

 private:
  pg_result* result_;
};

class PgConnection;
// Opens a connection ready for use (a store's session settings applied).
using PgConnect =
    std::function<absl::StatusOr<std::unique_ptr<PgConnection>>()>;

class PgConnection {
 public:
  // Connects with a libpq connection string or URI (postgresql://...).
  // UNAVAILABLE when the server cannot be reached, naming it without its
  // password.
  static absl::StatusOr<std::unique_ptr<PgConnection>> Open(
      const std::string& conninfo);
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;
  ~PgConnection();

  // Runs one or more statements without parameters (BEGIN, a migration).
  absl::Status Exec(absl::string_view sql);
  // Runs one statement, prepared on first use, with binary parameters and
  // results.
  absl::StatusOr<PgResult> Query(const std::string& sql,
                                 const PgParams& params = PgParams());
  // The first column of the first row as an integer (a COUNT, a MAX).
  absl::StatusOr<int64_t> QueryInt(const std::string& sql,
                                   const PgParams& params = PgParams());

  // Whether the connection to the server is gone (it must be replaced).
  bool Broken() const;
  // The server process serving this connection (pg_locks.pid).
  int BackendPid() const;

  // Notifications (LISTEN channel, then NOTIFY from any session): waits up to
  // `timeout` for at least one to arrive, and returns the payloads of all
  // that have, in order (empty on timeout). Only for a connection that runs
  // nothing else. UNAVAILABLE when the connection is lost.
  absl::StatusOr<std::vector<std::string>> WaitForNotifications(
      absl::Duration timeout);

  // The shared coordinator (coordination.h) this connection's session writes
  // for, or empty; set when the store opens the session.
  const std::string& coordinator() const { return coordinator_; }
  void set_coordinator(std::string name) { coordinator_ = std::move(name); }

 private:
  explicit PgConnection(pg_conn* conn) : conn_(conn) {}
  absl::Status ErrorOf(pg_result* result, absl::string_view what) const;

  pg_conn* conn_;
  std::string coordinator_;
  std::unordered_map<std::string, std::string> prepared_;  // SQL -> name
};

// Whether `status` came from a transaction PostgreSQL rolled back that may
// succeed when run again: a serialization failure (40001), a deadlock
// (40P01), a unique violation (23505, from a concurrent insert that the
// transaction's reads could not see), a connection lost before COMMIT, or
// the server shutting down or starting (57P0x). Class 53 (disk full, out of
// memory) is RESOURCE_EXHAUSTED, not retried here: the engine waits it out.
bool IsRetryable(const absl::Status& status);
// Whether `status` reports a lost connection (the connection must be
// replaced).
bool IsConnectionLost(const absl::Status& status);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_PG_DB_H_

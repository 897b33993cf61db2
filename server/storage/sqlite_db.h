// Internal to server/storage: a thin C++ layer over the SQLite C API. A
// Connection owns one sqlite3 handle and a cache of its prepared statements; a
// Statement is a lease on one of them, reset and unbound when it goes out of
// scope. Values only ever reach SQL through bound parameters.
//
// Not thread-safe: a Connection (and its Statements) is used by one thread at a
// time (the writer thread, or the holder of a read-pool lease).
#ifndef EVO_SERVER_STORAGE_SQLITE_DB_H_
#define EVO_SERVER_STORAGE_SQLITE_DB_H_

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::storage::internal {

// INTERNAL: "sqlite: <context>: <SQLite's message> (code N)"; for SQLITE_FULL
// RESOURCE_EXHAUSTED "disk full: the database PATH cannot grow; ..." (no SQL).
absl::Status SqliteError(sqlite3* db, int rc, absl::string_view context);

class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  ~Statement();

  // Rewinds for another run; the bindings stay.
  void Reset();

  // Parameters are numbered from 1, as in SQL's ?1, ?2, ...
  void BindInt(int param, int64_t value);
  void BindDouble(int param, double value);
  void BindText(int param, absl::string_view value);
  void BindBlob(int param, absl::string_view bytes);
  void BindNull(int param);

  // Runs one step: true with a row to read, false when done. Any bind error
  // surfaces here.
  absl::StatusOr<bool> Step();
  // Steps to the end (for statements that return no rows).
  absl::Status Run();

  // Columns are numbered from 0.
  bool IsNull(int column) const;
  int64_t Int(int column) const;
  double Double(int column) const;
  std::string Text(int column) const;
  std::string Blob(int column) const;

 private:
  friend class Connection;
  // `cached`: the statement belongs to the connection's cache (and `in_use` is
  // its lease flag); otherwise it is finalized with the Statement.
  Statement(sqlite3_stmt* stmt, bool* in_use);
  void NoteBind(int rc, int param);

  sqlite3_stmt* stmt_;
  bool* in_use_;  // null for an uncached statement
  absl::Status bind_status_;
};

class Connection {
 public:
  // Opens `path` with sqlite3_open_v2 `flags` (SQLITE_OPEN_NOMUTEX is added)
  // and sets busy_timeout.
  static absl::StatusOr<std::unique_ptr<Connection>> Open(
      const std::string& path, int flags, int busy_timeout_ms);
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();  // finalizes every statement and closes

  sqlite3* db() const { return db_; }

  // Runs fixed SQL (PRAGMAs, migration scripts): never values. Parsed each
  // time.
  absl::Status Exec(const char* sql);
  // Runs one fixed statement without parameters or rows (BEGIN, COMMIT,
  // SAVEPOINT ...), prepared once and reused.
  absl::Status Run(const char* sql);
  // The single value of a one-row statement (e.g. "PRAGMA journal_mode").
  absl::StatusOr<std::string> QueryText(const char* sql);
  absl::StatusOr<int64_t> QueryInt(const char* sql);

  // A statement for `sql`, prepared once per connection and then reused. A
  // statement already leased out (a nested use of the same SQL) is prepared
  // anew.
  absl::StatusOr<Statement> Prepare(const std::string& sql);

  int64_t LastInsertRowId() const;
  // Rows changed by the last INSERT, UPDATE or DELETE (not counting cascades).
  int64_t Changes() const;
  bool InTransaction() const;
  absl::Status Error(int rc, absl::string_view context) const {
    return SqliteError(db_, rc, context);
  }

 private:
  explicit Connection(sqlite3* db) : db_(db) {}

  struct CachedStatement {
    sqlite3_stmt* stmt = nullptr;
    bool in_use = false;
  };
  sqlite3* db_;
  // Node-based: the in_use flags' addresses stay put as the map grows.
  std::unordered_map<std::string, CachedStatement> cache_;
};

// Replaces db's busy handler (busy_timeout) with one that polls the lock every
// 100 us for the first 20 ms, then every ms, and gives up after timeout_ms.
// SQLite's own sleeps 1, 2, 5, 10 ms... and so would hold a commit up to
// twice as long as the lock it waits for (a RESTART checkpoint's few ms).
void PollWhenBusy(sqlite3* db, int timeout_ms);

// One BEGIN IMMEDIATE ... COMMIT on a connection (a write transaction that
// takes SQLite's write lock at once, so a read-then-write cannot be raced).
// A Transaction not committed when it is destroyed is rolled back, unless
// SQLite has ended it already (as it does on some errors). Not thread-safe;
// the connection must outlive it.
class Transaction {
 public:
  // BEGIN IMMEDIATE; its error as it is.
  static absl::StatusOr<Transaction> Begin(Connection* connection);
  Transaction(Transaction&& other) noexcept;
  Transaction& operator=(Transaction&&) = delete;
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();

  // COMMIT; on failure the transaction is rolled back (now, not later).
  absl::Status Commit();

 private:
  explicit Transaction(Connection* connection) : connection_(connection) {}
  void RollBack();
  Connection* connection_;  // null once committed, rolled back or moved from
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_SQLITE_DB_H_

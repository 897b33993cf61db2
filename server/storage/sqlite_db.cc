#include "server/storage/sqlite_db.h"

#include <chrono>
#include <cstdint>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {

absl::Status SqliteError(sqlite3* db, int rc, absl::string_view context) {
  if ((rc & 0xff) == SQLITE_FULL) {
    // The operator's problem, not a bug: no SQL in the message, which the
    // client sees.
    const char* file = db != nullptr ? sqlite3_db_filename(db, "main") : "";
    return absl::ResourceExhaustedError(absl::StrCat(
        "disk full: the database ", file != nullptr ? file : "",
        " cannot grow until space is freed on its disk"));
  }
  const char* message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return absl::InternalError(
      absl::StrCat("sqlite: ", context, ": ", message, " (code ", rc, ")"));
}

Statement::Statement(sqlite3_stmt* stmt, bool* in_use)
    : stmt_(stmt), in_use_(in_use) {}

Statement::Statement(Statement&& other) noexcept
    : stmt_(std::exchange(other.stmt_, nullptr)),
      in_use_(std::exchange(other.in_use_, nullptr)),
      bind_status_(std::move(other.bind_status_)) {}

Statement::~Statement() {
  if (stmt_ == nullptr) return;
  if (in_use_ == nullptr) {
    sqlite3_finalize(stmt_);
    return;
  }
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  *in_use_ = false;
}

void Statement::Reset() { sqlite3_reset(stmt_); }

void Statement::NoteBind(int rc, int param) {
  if (rc != SQLITE_OK && bind_status_.ok()) {
    bind_status_ = SqliteError(
        sqlite3_db_handle(stmt_), rc,
        absl::StrCat("binding parameter ", param, " of ", sqlite3_sql(stmt_)));
  }
}

void Statement::BindInt(int param, int64_t value) {
  NoteBind(sqlite3_bind_int64(stmt_, param, value), param);
}

void Statement::BindDouble(int param, double value) {
  NoteBind(sqlite3_bind_double(stmt_, param, value), param);
}

void Statement::BindText(int param, absl::string_view value) {
  // A non-null pointer even when empty: a null one would bind NULL.
  NoteBind(sqlite3_bind_text64(stmt_, param, value.empty() ? "" : value.data(),
                               value.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
           param);
}

void Statement::BindBlob(int param, absl::string_view bytes) {
  NoteBind(sqlite3_bind_blob64(stmt_, param, bytes.empty() ? "" : bytes.data(),
                               bytes.size(), SQLITE_TRANSIENT),
           param);
}

void Statement::BindNull(int param) {
  NoteBind(sqlite3_bind_null(stmt_, param), param);
}

absl::StatusOr<bool> Statement::Step() {
  if (!bind_status_.ok()) return bind_status_;
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return SqliteError(sqlite3_db_handle(stmt_), rc, sqlite3_sql(stmt_));
}

absl::Status Statement::Run() {
  while (true) {
    absl::StatusOr<bool> row = Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
  }
}

bool Statement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

int64_t Statement::Int(int column) const {
  return sqlite3_column_int64(stmt_, column);
}

double Statement::Double(int column) const {
  return sqlite3_column_double(stmt_, column);
}

std::string Statement::Text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  if (text == nullptr) return std::string();
  return std::string(reinterpret_cast<const char*>(text),
                     static_cast<size_t>(size));
}

std::string Statement::Blob(int column) const {
  const void* blob = sqlite3_column_blob(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  if (blob == nullptr) return std::string();
  return std::string(static_cast<const char*>(blob), static_cast<size_t>(size));
}

absl::StatusOr<std::unique_ptr<Connection>> Connection::Open(
    const std::string& path, int flags, int busy_timeout_ms) {
  sqlite3* db = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &db, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    absl::Status status = SqliteError(db, rc, absl::StrCat("opening ", path));
    sqlite3_close_v2(db);
    return status;
  }
  sqlite3_extended_result_codes(db, 1);
  std::unique_ptr<Connection> connection(new Connection(db));
  const int busy_rc = sqlite3_busy_timeout(db, busy_timeout_ms);
  if (busy_rc != SQLITE_OK) return connection->Error(busy_rc, "busy_timeout");
  return connection;
}

Connection::~Connection() {
  for (auto& [sql, cached] : cache_) sqlite3_finalize(cached.stmt);
  sqlite3_close_v2(db_);
}

absl::Status Connection::Exec(const char* sql) {
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return Error(rc, sql);
  return absl::OkStatus();
}

absl::Status Connection::Run(const char* sql) {
  absl::StatusOr<Statement> statement = Prepare(sql);
  if (!statement.ok()) return statement.status();
  return statement->Run();
}

absl::StatusOr<Statement> Connection::Prepare(const std::string& sql) {
  auto [it, inserted] = cache_.try_emplace(sql);
  CachedStatement& cached = it->second;
  if (inserted || cached.in_use) {
    sqlite3_stmt* stmt = nullptr;
    const int rc = sqlite3_prepare_v3(
        db_, sql.data(), static_cast<int>(sql.size()),
        inserted ? SQLITE_PREPARE_PERSISTENT : 0, &stmt, nullptr);
    if (rc != SQLITE_OK) {
      if (inserted) cache_.erase(it);
      return Error(rc, absl::StrCat("preparing ", sql));
    }
    if (!inserted) return Statement(stmt, nullptr);  // a nested use
    cached.stmt = stmt;
  }
  cached.in_use = true;
  return Statement(cached.stmt, &cached.in_use);
}

absl::StatusOr<std::string> Connection::QueryText(const char* sql) {
  absl::StatusOr<Statement> statement = Prepare(sql);
  if (!statement.ok()) return statement.status();
  absl::StatusOr<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::InternalError(absl::StrCat("no row from ", sql));
  return statement->Text(0);
}

absl::StatusOr<int64_t> Connection::QueryInt(const char* sql) {
  absl::StatusOr<Statement> statement = Prepare(sql);
  if (!statement.ok()) return statement.status();
  absl::StatusOr<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::InternalError(absl::StrCat("no row from ", sql));
  return statement->Int(0);
}

int64_t Connection::LastInsertRowId() const {
  return sqlite3_last_insert_rowid(db_);
}

int64_t Connection::Changes() const { return sqlite3_changes64(db_); }

bool Connection::InTransaction() const {
  return sqlite3_get_autocommit(db_) == 0;
}

namespace {

// A busy handler's nominal wait so far after `count` calls: 100 us polls for
// the first 20 ms, then 1 ms ones.
int64_t WaitedUs(int count) {
  constexpr int kFinePolls = 200;
  return count < kFinePolls
             ? count * int64_t{100}
             : kFinePolls * int64_t{100} + (count - kFinePolls) * int64_t{1000};
}

// `timeout_ms` is the handler's argument, carried in the pointer.
int PollUntilTimeout(void* timeout_ms, int count) {
  const int64_t timeout_us =
      static_cast<int64_t>(reinterpret_cast<intptr_t>(timeout_ms)) * 1000;
  if (WaitedUs(count) >= timeout_us) return 0;  // give up: SQLITE_BUSY
  std::this_thread::sleep_for(
      std::chrono::microseconds(WaitedUs(count + 1) - WaitedUs(count)));
  return 1;
}

}  // namespace

void PollWhenBusy(sqlite3* db, int timeout_ms) {
  sqlite3_busy_handler(
      db, &PollUntilTimeout,
      reinterpret_cast<void*>(static_cast<intptr_t>(timeout_ms)));
}

absl::StatusOr<Transaction> Transaction::Begin(Connection* connection) {
  EVO_RETURN_IF_ERROR(connection->Run("BEGIN IMMEDIATE"));
  return Transaction(connection);
}

Transaction::Transaction(Transaction&& other) noexcept
    : connection_(other.connection_) {
  other.connection_ = nullptr;
}

Transaction::~Transaction() { RollBack(); }

absl::Status Transaction::Commit() {
  if (connection_ == nullptr) {
    return absl::FailedPreconditionError("the transaction has ended");
  }
  const absl::Status committed = connection_->Run("COMMIT");
  if (!committed.ok()) {
    RollBack();
    return committed;
  }
  connection_ = nullptr;
  return absl::OkStatus();
}

void Transaction::RollBack() {
  if (connection_ != nullptr && connection_->InTransaction()) {
    connection_->Run("ROLLBACK").IgnoreError();
  }
  connection_ = nullptr;
}

}  // namespace evo::storage::internal

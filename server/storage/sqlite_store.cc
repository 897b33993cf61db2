#include "server/storage/sqlite_store.h"

#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <unordered_set>
#include <utility>

#include "absl/functional/function_ref.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/base/status_macros.h"
#include "server/storage/batch_writer.h"
#include "server/storage/migrations.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_statements.h"
#include "server/storage/sqlite_store_impl.h"

namespace evo::storage {

using internal::Connection;
using internal::NowMs;

namespace {

using internal::FileLock;
using internal::SqliteBackend;
using internal::SqliteStoreImpl;

absl::Status CheckOptions(const std::string& path,
                          const SqliteStoreOptions& options) {
  if (path.empty() || path == ":memory:" || path.rfind("file:", 0) == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the SQLite store needs a file name, not \"", path, "\""));
  }
  if (options.read_connections < 1 || options.read_connections > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "read_connections ", options.read_connections, " is outside [1, 64]"));
  }
  if (options.read_cache_mib < 0 || options.read_cache_mib > 4096) {
    return absl::InvalidArgumentError(absl::StrCat(
        "read_cache_mib ", options.read_cache_mib, " is outside [0, 4096]"));
  }
  if (options.max_batch < 1 || options.max_batch > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_batch ", options.max_batch, " is outside [1, 100000]"));
  }
  if (options.busy_timeout_ms < 0) {
    return absl::InvalidArgumentError("busy_timeout_ms is negative");
  }
  if (sqlite3_threadsafe() == 0) {
    return absl::FailedPreconditionError("SQLite is built without threads");
  }
  if (sqlite3_libversion_number() < 3037000) {
    return absl::FailedPreconditionError(
        absl::StrCat("SQLite ", sqlite3_libversion(),
                     " is too old: STRICT tables need 3.37"));
  }
  return absl::OkStatus();
}

// PRAGMA quick_check: every page, b-tree and record format (not UNIQUE
// constraints, which would need every index rebuilt), O(size of the file).
// A corrupt page would otherwise be served until some write touched it. Runs
// first, before any PRAGMA that would trip over a damaged schema page.
absl::Status CheckIntegrity(Connection& db, const std::string& path) {
  const auto refuse = [&path](absl::string_view problem) {
    return absl::FailedPreconditionError(
        absl::StrCat("the database ", path, " ", problem,
                     "; restore it from a backup"));
  };
  sqlite3_stmt* check = nullptr;
  int rc = sqlite3_prepare_v2(db.db(), "PRAGMA quick_check(3)", -1, &check,
                              nullptr);
  std::vector<std::string> problems;
  while (rc == SQLITE_OK || rc == SQLITE_ROW) {
    rc = sqlite3_step(check);
    if (rc == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(check, 0);
      problems.emplace_back(text != nullptr ? reinterpret_cast<const char*>(text)
                                            : "");
    }
  }
  sqlite3_finalize(check);
  if ((rc & 0xff) == SQLITE_NOTADB) {
    return refuse("is not an SQLite database (or is encrypted)");
  }
  if (rc != SQLITE_DONE) {
    return refuse(absl::StrCat("is damaged and cannot be checked (",
                               sqlite3_errstr(rc), ")"));
  }
  if (problems.size() == 1 && problems[0] == "ok") return absl::OkStatus();
  return refuse(absl::StrCat("is corrupt (PRAGMA quick_check: ",
                             absl::StrJoin(problems, "; "), ")"));
}

// The writer connection: WAL, synchronous, foreign keys, the schema up to date.
absl::StatusOr<std::unique_ptr<Connection>> OpenWriter(
    const std::string& path, const SqliteStoreOptions& options) {
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                       options.busy_timeout_ms));
  EVO_RETURN_IF_ERROR(CheckIntegrity(*db, path));
  EVO_ASSIGN_OR_RETURN(const std::string mode,
                               db->QueryText("PRAGMA journal_mode = WAL"));
  if (mode != "wal") {
    return absl::InternalError(absl::StrCat(
        "sqlite: ", path, " cannot use WAL (journal_mode is ", mode, ")"));
  }
  EVO_RETURN_IF_ERROR(db->Exec(options.synchronous_full
                                           ? "PRAGMA synchronous = FULL"
                                           : "PRAGMA synchronous = NORMAL"));
  // After a big transaction (a large CreatePopulation or DeletePopulation) the
  // WAL file is cut back to the Checkpointer's limit when it starts over,
  // instead of keeping its peak size.
  EVO_ASSIGN_OR_RETURN(const int64_t page_size,
                               db->QueryInt("PRAGMA page_size"));
  const std::string size_limit =
      absl::StrCat("PRAGMA journal_size_limit = ",
                   internal::Checkpointer::kLimitFrames * (page_size + 24));
  EVO_RETURN_IF_ERROR(db->Exec(size_limit.c_str()));
  // Checkpoints run on the Checkpointer's thread, not inside commits.
  EVO_RETURN_IF_ERROR(db->Exec("PRAGMA wal_autocheckpoint = 0"));
  // The writer may wait for a RESTART checkpoint's write lock: poll for it.
  internal::PollWhenBusy(db->db(), options.busy_timeout_ms);
  EVO_RETURN_IF_ERROR(db->Exec("PRAGMA foreign_keys = ON"));
  EVO_ASSIGN_OR_RETURN(const int64_t foreign_keys,
                               db->QueryInt("PRAGMA foreign_keys"));
  if (foreign_keys != 1) {
    return absl::InternalError("sqlite: foreign keys cannot be enabled");
  }
  const absl::Status migrated =
      internal::ApplyMigrations(*db, internal::EmbeddedMigrations());
  if (!migrated.ok()) {
    return absl::Status(migrated.code(),
                        absl::StrCat(path, ": ", migrated.message()));
  }
  return db;
}

// OpenSqliteStore with the lock already taken.
absl::StatusOr<std::unique_ptr<Store>> OpenLocked(
    std::unique_ptr<FileLock> lock, const std::string& path,
    const SqliteStoreOptions& options) {
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Connection> writer,
                               OpenWriter(path, options));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*writer));
  std::vector<std::unique_ptr<Connection>> readers;
  for (int i = 0; i < options.read_connections; ++i) {
    EVO_ASSIGN_OR_RETURN(
        std::unique_ptr<Connection> reader,
        Connection::Open(path, SQLITE_OPEN_READONLY, options.busy_timeout_ms));
    if (options.read_cache_mib > 0) {
      // A negative cache_size is in KiB.
      const std::string cache = absl::StrCat(
          "PRAGMA cache_size = -", int64_t{options.read_cache_mib} * 1024);
      EVO_RETURN_IF_ERROR(reader->Exec(cache.c_str()));
    }
    readers.push_back(std::move(reader));
  }
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> checkpointer,
      Connection::Open(path, SQLITE_OPEN_READWRITE, options.busy_timeout_ms));
  return std::unique_ptr<Store>(
      new SqliteStoreImpl(std::make_unique<SqliteBackend>(
          std::move(lock), std::move(writer), std::move(readers),
          std::move(checkpointer), options.max_batch, version)));
}

constexpr int64_t kUsersSchemaVersion = 2;  // migrations/0002_users.sql

// The admin path while a server holds the store: one plain connection, no
// lock file, no migrations, `work` in one short BEGIN IMMEDIATE transaction.
// WAL lets this second writer commit between the server's transactions; each
// side waits up to busy_timeout for the other's write lock.
absl::Status AdminWrite(const std::string& path,
                        absl::FunctionRef<absl::Status(Connection&)> work) {
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READWRITE, /*busy_timeout_ms=*/5000));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*db));
  if (version < kUsersSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the database ", path, " is at schema version ", version,
        " and in use by a server that has not migrated it to version ",
        kUsersSchemaVersion, " (users); restart evod with this version"));
  }
  EVO_ASSIGN_OR_RETURN(internal::Transaction transaction,
                       internal::Transaction::Begin(db.get()));
  EVO_RETURN_IF_ERROR(work(*db));  // rolled back by the destructor
  return transaction.Commit();
}

// Runs `with_store` on the full store when no server holds the database, else
// `without` through AdminWrite.
absl::Status Administer(const std::string& path,
                        absl::FunctionRef<absl::Status(Store&)> with_store,
                        absl::FunctionRef<absl::Status(Connection&)> without) {
  const SqliteStoreOptions options{.read_connections = 1};
  EVO_RETURN_IF_ERROR(CheckOptions(path, options));
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<FileLock> lock,
                               FileLock::TryAcquire(path));
  if (lock == nullptr) return AdminWrite(path, without);
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Store> store,
                               OpenLocked(std::move(lock), path, options));
  return with_store(*store);
}

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(
    const std::string& path, const SqliteStoreOptions& options) {
  EVO_RETURN_IF_ERROR(CheckOptions(path, options));
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<FileLock> lock,
                               FileLock::Acquire(path));
  return OpenLocked(std::move(lock), path, options);
}

absl::StatusOr<UserRecord> AdminAddUser(const std::string& path,
                                        const std::string& name,
                                        const std::string& token_sha256) {
  absl::StatusOr<UserRecord> user;
  EVO_RETURN_IF_ERROR(Administer(
      path,
      [&](Store& store) {
        user = store.AddUser(name, token_sha256);
        return user.status();
      },
      [&](Connection& db) {
        user = internal::UpsertUser(db, name, token_sha256, NowMs());
        return user.status();
      }));
  return user;
}

absl::Status AdminRevokeUser(const std::string& path, const std::string& name) {
  return Administer(
      path, [&](Store& store) { return store.RevokeUser(name); },
      [&](Connection& db) {
        return internal::RevokeUserRow(db, name, NowMs());
      });
}

absl::StatusOr<std::vector<UserRecord>> AdminListUsers(
    const std::string& path) {
  struct stat info;
  if (::stat(path.c_str(), &info) != 0) {
    return absl::NotFoundError(absl::StrCat("no database at ", path));
  }
  EVO_ASSIGN_OR_RETURN(
      std::unique_ptr<Connection> db,
      Connection::Open(path, SQLITE_OPEN_READONLY, /*busy_timeout_ms=*/5000));
  EVO_ASSIGN_OR_RETURN(const int64_t version,
                               internal::SchemaVersion(*db));
  if (version < kUsersSchemaVersion) return std::vector<UserRecord>();
  return internal::ListUserRows(*db);
}

SqliteStoreStats GetSqliteStoreStats(const Store& store) {
  const auto* sqlite = dynamic_cast<const SqliteStoreImpl*>(&store);
  return sqlite != nullptr ? sqlite->backend().Stats() : SqliteStoreStats();
}

}  // namespace evo::storage

// The SQLite implementation of Store (store.h).
//
// The server alone owns the database file: OpenSqliteStore takes an exclusive
// flock on the file itself for the store's lifetime, so a second store on the
// same file (another process or the same one, by any name: a symlink, a bind
// mount) is refused instead of fighting over the write lock; a file with more
// than one hard link is refused outright (file_lock.h says why). A new file is
// created mode 0600, and SQLite gives its -wal and -shm files the same mode. Read-only tools (the sqlite3 shell) may still look at
// it, and AdminAddUser / AdminRevokeUser (below) write users beside it.
//
// Connections:
//  * One writer connection, used only by the store's writer thread. Every write
//    method queues a request and blocks; the thread runs everything queued (up
//    to max_batch requests) in one BEGIN IMMEDIATE transaction, each request in
//    its own SAVEPOINT (one failing request rolls back only itself and gets its
//    own error), COMMITs, and only then returns to the callers. Read-then-write
//    methods (AdvanceGeneration, AddGenomes' index assignment,
//    AddTargetGenerations, ...) run whole inside that transaction, so they are
//    atomic. Since only this thread writes, no write ever sees "database is
//    locked".
//  * read_connections read-only connections, each used by one thread at a time.
//    A read method takes a free one (waiting when all are busy) and runs in one
//    read transaction, so it sees one consistent snapshot. WAL readers never
//    wait for the writer, nor it for them.
//
// Durability: journal_mode=WAL with synchronous=NORMAL (default). A write that
// returned OK is in the WAL file when it returns, so it survives a crash or
// kill -9 of the process. On power loss or an OS crash, the last transactions
// before the crash may be lost (WAL is synced at checkpoints, not at each
// commit), but the database is never corrupted. synchronous_full makes every
// commit sync the WAL (durable against power loss too, at the price of one
// fsync per batch).
//
// Bit-exactness: genes are a BLOB of little-endian IEEE doubles; every other
// double is an 8-byte IEEE double in a STRICT table's ANY column (REAL columns
// would turn -0.0 into +0.0); uint64 values are stored as the int64 with the
// same bits. NaN cannot be stored: methods given one return INVALID_ARGUMENT.
#ifndef EVO_SERVER_STORAGE_SQLITE_STORE_H_
#define EVO_SERVER_STORAGE_SQLITE_STORE_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/storage/store.h"

namespace evo::storage {

struct SqliteStoreOptions {
  // Read-only connections, [1, 64]: at most this many reads run at once.
  int read_connections = 4;
  // Each read connection's page cache, in MiB, [0, 4096] (0: SQLite's own
  // 2 MiB); memory is taken only as pages are read. A listing by fitness
  // visits the rows in fitness order, all over the table: with SQLite's
  // default every page of 10,000 genomes is read from the OS again (a quarter
  // of the listing's time, docs/performance.md).
  int read_cache_mib = 32;
  // Most write requests committed in one transaction, [1, 100000].
  int max_batch = 512;
  // How long a connection waits for a lock held by someone else (only another
  // process's reader during a checkpoint, or a tool), in ms.
  int busy_timeout_ms = 5000;
  // synchronous=FULL instead of NORMAL: durable against power loss too.
  bool synchronous_full = false;
};

// Opens (creating when missing) the database at `path`, a file name (not
// ":memory:"), and brings its schema up to date (migrations/*.sql, embedded in
// the binary). Errors: FAILED_PRECONDITION when the database's schema is newer
// than this binary knows, another store holds the file, the file has more than
// one hard link, or PRAGMA quick_check finds it corrupt; INVALID_ARGUMENT for
// bad options; INTERNAL for SQLite and file-system failures.
//
// The destructor finishes every queued write, stops the writer thread, and
// checkpoints and closes the database. No method may still be running then.
absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(
    const std::string& path, const SqliteStoreOptions& options = {});

// Account administration (`evod user add|revoke`), whether or not a server is
// running on the database. When no store holds `path`, these open the full
// store (creating the file and applying migrations as OpenSqliteStore does) and
// call its AddUser / RevokeUser. When a running server holds the lock file,
// they open one plain SQLite connection instead (no lock file, busy_timeout
// 5 s, never migrating: FAILED_PRECONDITION unless the schema is at version 2,
// users, or later) and write in one short BEGIN IMMEDIATE transaction. That is
// safe beside the server: in WAL mode SQLite serialises the two writers with
// its own write lock, and the server's writer waits out this brief transaction
// (its busy_timeout) instead of failing. The server reads users afresh on each
// call, so the change counts at once. Errors as Store::AddUser / RevokeUser.
absl::StatusOr<UserRecord> AdminAddUser(const std::string& path,
                                        const std::string& name,
                                        const std::string& token_sha256);
absl::Status AdminRevokeUser(const std::string& path, const std::string& name);
// Every user of the database at `path` (`evod user list`), by name, through
// one read-only connection, whether or not a server is running on it. Never
// creates or migrates the file: NOT_FOUND when there is no file; no users
// before schema version 2.
absl::StatusOr<std::vector<UserRecord>> AdminListUsers(const std::string& path);

struct SqliteStoreStats {
  int64_t write_requests = 0;   // write requests run so far
  int64_t failed_requests = 0;  // ... of which returned an error
  int64_t transactions = 0;     // write transactions begun
  int64_t commits = 0;          // ... of which committed
  int64_t largest_batch = 0;    // most requests in one batch
  int64_t schema_version = 0;   // the newest migration applied
  // Write transactions by how long they took, BEGIN to COMMIT (what a write
  // request waits once its batch starts): transaction_buckets[i] counts those
  // of at most kTransactionBucketsMs[i] ms (not cumulative); the last bucket,
  // those longer than every bound.
  static constexpr std::array<double, 10> kTransactionBucketsMs = {
      0.25, 0.5, 1, 2, 5, 10, 25, 50, 100, 250};
  std::array<int64_t, kTransactionBucketsMs.size() + 1> transaction_buckets{};
  double transaction_seconds = 0;  // their sum
  int64_t wal_frames = 0;          // frames in the WAL after the last commit
};

// The counters of a store made by OpenSqliteStore; all zero for another Store.
SqliteStoreStats GetSqliteStoreStats(const Store& store);

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_SQLITE_STORE_H_

// The PostgreSQL implementation of Store (store.h): `evod --db
// postgresql://...`. The same logic as the SQLite store (store_logic.h), the
// same errors and the same bit-exact values; only the transactions differ.
//
// Transactions. Reads: a pool of connections, each used by one call at a
// time; a read runs in one REPEATABLE READ READ ONLY transaction (one
// snapshot), beside any number of others. Writes: one writer thread
// (pg_writer.h) runs every queued write request (up to max_batch) in one READ
// COMMITTED transaction, each in its own SAVEPOINT, and commits them together,
// as SQLite's writer thread does. The transaction first takes a transaction
// advisory lock, the writer lock, held until it commits: one write
// transaction at a time on the database, whatever process makes it. So
// read-then-write methods (AdvanceGeneration, quotas, index assignment) are
// atomic, exactly one of concurrent AdvanceNow calls succeeds, and genome and
// session event ids commit in increasing order (a reader following "ids
// after N" never misses one that commits late). Serialisable transactions
// without the lock were tried first: 16 threads of mixed writes needed 1.4
// retries per write and took 25 % longer; one commit per write behind the
// lock gave 244 single-genome writes a second from 8 threads
// (docs/performance.md). A batch that fails as a whole before COMMIT (a lost
// connection) runs again from the start, up to max_attempts times. A write's
// callback that writes to the store (a Breeder must not) gets
// FAILED_PRECONDITION instead of waiting for itself.
//
// Durability: a write that returned OK is committed. With the server's
// default synchronous_commit = on it survives a crash of PostgreSQL or of the
// machine; a connection lost while COMMIT was in flight returns UNAVAILABLE
// ("may or may not have been applied") rather than a guess.
//
// Coordinators: a store opened with `exclusive` holds the coordinator lock, a
// session advisory lock on the database, for its lifetime. Alone (no
// `coordinator` name) it holds it exclusively, and a second one is refused
// (FAILED_PRECONDITION), as the SQLite store refuses a second server on its
// file. With a `coordinator` name it holds it shared with other named
// coordinators (`evod --shared-db`), which then drive populations under
// leases (coordination.h, pg_coordination.h); an exclusive coordinator and
// shared ones refuse each other.
//
// Bit-exactness: every value is sent and read in PostgreSQL's binary format
// (pg_db.h): doubles keep their IEEE bits, -0.0 and denormals included; genes
// are a bytea of little-endian doubles; uint64 values are the int64 with the
// same bits. NaN is refused before it is sent.
#ifndef EVO_SERVER_STORAGE_PG_STORE_H_
#define EVO_SERVER_STORAGE_PG_STORE_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "server/storage/coordination.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/store.h"

namespace evo::storage {

struct PostgresStoreOptions {
  // Connections in the pool, [1, 64]: at most this many calls run at once.
  int connections = 8;
  // Hold the database's coordinator lock (see above). Tools that only add or
  // list users (`evod user`) open the store without it.
  bool exclusive = true;
  // Non-empty: share the database with other coordinators under this name,
  // unique among them (at most 200 bytes, no spaces). Needs `exclusive`.
  std::string coordinator{};
  // How long a shared coordinator's leases last without renewal, [0.1 s,
  // 1 h].
  absl::Duration lease_time = absl::Seconds(10);
  // Most write requests committed in one transaction, [1, 100000].
  int max_batch = 512;
  // Runs of one transaction (a batch of writes, or a read) before a lost
  // connection or a deadlock is returned, [1, 1000].
  int max_attempts = 100;
};

// Whether `db` names a PostgreSQL database: a postgresql:// or postgres://
// URI (libpq's connection URI; a password is best given in PGPASSWORD or
// ~/.pgpass rather than in the URI, which shows in `ps`).
bool IsPostgresUri(absl::string_view db);

// Connects to the database `conninfo` names (a URI or libpq key=value
// string), brings its schema up to date (migrations/postgresql/*.sql,
// embedded in the binary; concurrent openers wait for each other) and opens
// the pool. Errors: UNAVAILABLE when the server cannot be reached;
// FAILED_PRECONDITION when the schema is newer than this binary knows or
// another exclusive store holds the database; INVALID_ARGUMENT for bad
// options; INTERNAL for other PostgreSQL failures. Messages never show the
// URI (it may hold a password).
absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(
    const std::string& conninfo, const PostgresStoreOptions& options = {});

// Every user of the database (`evod user list`), by name, revoked ones too.
absl::StatusOr<std::vector<UserRecord>> ListPostgresUsers(
    const std::string& conninfo);

struct PostgresStoreStats {
  int64_t transactions = 0;  // write transactions begun, attempts included
  int64_t commits = 0;       // ... of which committed
  int64_t retries = 0;       // attempts run again after a conflict
  int64_t schema_version = 0;
  // Write transactions by how long they took, BEGIN to COMMIT's answer (the
  // writer lock's wait included), in SqliteStoreStats' buckets (ms; the last,
  // those longer than every bound); their sum in seconds.
  std::array<int64_t, SqliteStoreStats::kTransactionBucketsMs.size() + 1>
      transaction_buckets{};
  double transaction_seconds = 0;
};

// The leases and change feed of a store made by OpenPostgresStore with a
// `coordinator` name; nullptr for any other store. Owned by the store.
Coordination* GetPostgresCoordination(const Store& store);

// The counters of a store made by OpenPostgresStore; all zero for another.
PostgresStoreStats GetPostgresStoreStats(const Store& store);

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_PG_STORE_H_

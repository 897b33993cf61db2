// Opening the store that `evod --db DB` names: a postgresql:// (or
// postgres://) URI selects the PostgreSQL store (pg_store.h), anything else is
// an SQLite file (sqlite_store.h). The account administration of `evod user`
// goes to the same place.
#ifndef EVO_SERVER_STORAGE_OPEN_STORE_H_
#define EVO_SERVER_STORAGE_OPEN_STORE_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "server/storage/coordination.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/store.h"

namespace evo::storage {

// How a server shares its database with other servers.
struct SharingOptions {
  // Non-empty: `evod --shared-db`, a coordinator of this name among several
  // on one PostgreSQL database (pg_store.h, coordination.h). An SQLite file
  // has one server: INVALID_ARGUMENT.
  std::string coordinator{};
  absl::Duration lease_time = absl::Seconds(10);
};

// The server's store, with each backend's defaults (the PostgreSQL one holds
// the database's coordinator lock, exclusively unless shared). Errors as
// OpenSqliteStore / OpenPostgresStore.
absl::StatusOr<std::unique_ptr<Store>> OpenStore(
    const std::string& db, const SharingOptions& sharing = {});

// The leases and change feed of a shared store (OpenStore with a
// coordinator name); nullptr for a store its server has alone.
Coordination* CoordinationOf(const Store& store);

// How to name `db` in messages: the file name, or "the PostgreSQL database"
// (a URI may hold a password).
std::string DescribeDatabase(const std::string& db);

// Whether there is a database to administer: the SQLite file exists; a
// PostgreSQL database always counts (connecting tells).
bool DatabaseExists(const std::string& db);

// `evod user add|revoke|list`, whether or not a server runs on `db`: SQLite's
// Admin* (sqlite_store.h), or a PostgreSQL store opened beside the server
// (without its coordinator lock). Errors as Store::AddUser / RevokeUser.
absl::StatusOr<UserRecord> AddUserTo(const std::string& db,
                                     const std::string& name,
                                     const std::string& token_sha256);
absl::Status RevokeUserIn(const std::string& db, const std::string& name);
absl::StatusOr<std::vector<UserRecord>> ListUsersIn(const std::string& db);

// The write transactions of a store made by OpenStore, whatever its backend,
// for evod's metrics; wal_frames only for SQLite.
struct StoreWriteStats {
  bool postgres = false;
  int64_t transactions = 0;
  int64_t retries = 0;  // PostgreSQL: attempts run again
  std::array<int64_t, SqliteStoreStats::kTransactionBucketsMs.size() + 1>
      transaction_buckets{};
  double transaction_seconds = 0;
  int64_t wal_frames = 0;
};
StoreWriteStats GetStoreWriteStats(const Store& store);

}  // namespace evo::storage

#endif  // EVO_SERVER_STORAGE_OPEN_STORE_H_

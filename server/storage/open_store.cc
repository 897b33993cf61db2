#include "server/storage/open_store.h"

#include <sys/stat.h>

#include "server/base/status_macros.h"
#include "server/storage/pg_store.h"
#include "server/storage/sqlite_store.h"

namespace evo::storage {
namespace {

// `evod user`'s PostgreSQL store: one connection, beside a running server.
absl::StatusOr<std::unique_ptr<Store>> OpenForAdmin(const std::string& db) {
  return OpenPostgresStore(db, {.connections = 1, .exclusive = false});
}

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenStore(
    const std::string& db, const SharingOptions& sharing) {
  if (IsPostgresUri(db)) {
    PostgresStoreOptions options;
    options.coordinator = sharing.coordinator;
    options.lease_time = sharing.lease_time;
    return OpenPostgresStore(db, options);
  }
  if (!sharing.coordinator.empty()) {
    return absl::InvalidArgumentError(
        "--shared-db needs a PostgreSQL database (--db postgresql://...): "
        "an SQLite file is served by one evod");
  }
  return OpenSqliteStore(db);
}

Coordination* CoordinationOf(const Store& store) {
  return GetPostgresCoordination(store);
}

std::string DescribeDatabase(const std::string& db) {
  return IsPostgresUri(db) ? "the PostgreSQL database" : db;
}

bool DatabaseExists(const std::string& db) {
  if (IsPostgresUri(db)) return true;
  struct stat info;
  return ::stat(db.c_str(), &info) == 0;
}

absl::StatusOr<UserRecord> AddUserTo(const std::string& db,
                                     const std::string& name,
                                     const std::string& token_sha256) {
  if (!IsPostgresUri(db)) return AdminAddUser(db, name, token_sha256);
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Store> store, OpenForAdmin(db));
  return store->AddUser(name, token_sha256);
}

absl::Status RevokeUserIn(const std::string& db, const std::string& name) {
  if (!IsPostgresUri(db)) return AdminRevokeUser(db, name);
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<Store> store, OpenForAdmin(db));
  return store->RevokeUser(name);
}

absl::StatusOr<std::vector<UserRecord>> ListUsersIn(const std::string& db) {
  if (!IsPostgresUri(db)) return AdminListUsers(db);
  return ListPostgresUsers(db);
}

StoreWriteStats GetStoreWriteStats(const Store& store) {
  StoreWriteStats stats;
  const PostgresStoreStats pg = GetPostgresStoreStats(store);
  if (pg.schema_version > 0) {
    stats.postgres = true;
    stats.transactions = pg.transactions;
    stats.retries = pg.retries;
    stats.transaction_buckets = pg.transaction_buckets;
    stats.transaction_seconds = pg.transaction_seconds;
    return stats;
  }
  const SqliteStoreStats sqlite = GetSqliteStoreStats(store);
  stats.transactions = sqlite.transactions;
  stats.transaction_buckets = sqlite.transaction_buckets;
  stats.transaction_seconds = sqlite.transaction_seconds;
  stats.wal_frames = sqlite.wal_frames;
  return stats;
}

}  // namespace evo::storage

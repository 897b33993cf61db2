// Internal to server/storage: the schema migrations, migrations/NNNN_name.sql,
// embedded into the binary at build time (embed_migrations.cmake).
//
// The database records what it has applied in
//   schema_migrations(version INTEGER PRIMARY KEY, name TEXT, applied_at_ms
//   INTEGER)
// and ApplyMigrations brings it up to date: every migration newer than the
// newest recorded one runs in its own transaction (BEGIN IMMEDIATE, the script,
// its row in schema_migrations, COMMIT), so a failing migration leaves the
// database at the version before it.
#ifndef EVO_SERVER_STORAGE_MIGRATIONS_H_
#define EVO_SERVER_STORAGE_MIGRATIONS_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "server/storage/sqlite_db.h"

namespace evo::storage::internal {

struct Migration {
  int version;       // NNNN, 1, 2, 3, ... with no gap
  const char* name;  // "initial" for 0001_initial.sql
  const char* sql;   // the whole file
};

// Every migrations/*.sql (SQLite), by version (generated source).
absl::Span<const Migration> EmbeddedMigrations();
// Every migrations/postgresql/*.sql, by version (generated source; applied by
// pg_store.cc).
absl::Span<const Migration> EmbeddedPostgresMigrations();

// The newest applied version, 0 for a database without schema_migrations.
absl::StatusOr<int64_t> SchemaVersion(Connection& connection);

// Creates schema_migrations if missing and applies every migration newer than
// the newest applied one, in order. FAILED_PRECONDITION when the database is
// newer than `migrations` (it was written by a newer binary); INTERNAL naming
// the migration when one fails. `migrations` is sorted by version.
absl::Status ApplyMigrations(Connection& connection,
                             absl::Span<const Migration> migrations);

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_MIGRATIONS_H_

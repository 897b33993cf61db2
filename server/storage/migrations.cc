#include "server/storage/migrations.h"

#include <chrono>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"

namespace evo::storage::internal {
namespace {

constexpr char kCreateSchemaMigrations[] =
    "CREATE TABLE IF NOT EXISTS schema_migrations ("
    "version INTEGER PRIMARY KEY, name TEXT NOT NULL, "
    "applied_at_ms INTEGER NOT NULL)";

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Describe(const Migration& migration) {
  char number[16];
  snprintf(number, sizeof(number), "%04d", migration.version);
  return absl::StrCat(number, "_", migration.name);
}

// One migration, in its own transaction. The version is checked again inside it
// (under the write lock), so a migration is never applied twice.
absl::Status Apply(Connection& connection, const Migration& migration) {
  EVO_ASSIGN_OR_RETURN(Transaction transaction,
                       Transaction::Begin(&connection));
  absl::StatusOr<int64_t> applied = SchemaVersion(connection);
  absl::Status status = applied.status();
  if (status.ok() && *applied >= migration.version) {
    return transaction.Commit();
  }
  if (status.ok()) status = connection.Exec(migration.sql);
  if (status.ok()) {
    absl::StatusOr<Statement> insert = connection.Prepare(
        "INSERT INTO schema_migrations (version, name, applied_at_ms) "
        "VALUES (?1, ?2, ?3)");
    status = insert.status();
    if (insert.ok()) {
      insert->BindInt(1, migration.version);
      insert->BindText(2, migration.name);
      insert->BindInt(3, NowMs());
      status = insert->Run();
    }
  }
  if (status.ok()) status = transaction.Commit();
  if (!status.ok()) {
    return absl::InternalError(absl::StrCat("migration ", Describe(migration),
                                            " failed: ", status.message()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<int64_t> SchemaVersion(Connection& connection) {
  EVO_ASSIGN_OR_RETURN(
      const int64_t tables,
      connection.QueryInt(
          "SELECT COUNT(*) FROM sqlite_schema "
          "WHERE type = 'table' AND name = 'schema_migrations'"));
  if (tables == 0) return 0;
  return connection.QueryInt(
      "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
}

absl::Status ApplyMigrations(Connection& connection,
                             absl::Span<const Migration> migrations) {
  EVO_RETURN_IF_ERROR(connection.Exec(kCreateSchemaMigrations));
  EVO_ASSIGN_OR_RETURN(const int64_t applied, SchemaVersion(connection));
  const int64_t known = migrations.empty() ? 0 : migrations.back().version;
  if (applied > known) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the database's schema version is ", applied,
        ", newer than this binary's ", known,
        " (it was written by a newer evo server; run that version or later)"));
  }
  for (const Migration& migration : migrations) {
    if (migration.version <= applied) continue;
    EVO_RETURN_IF_ERROR(Apply(connection, migration));
  }
  return absl::OkStatus();
}

}  // namespace evo::storage::internal

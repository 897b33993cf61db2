// Schema migrations: embedded, applied once each, in their own transactions; a
// database newer than the binary is refused.
#include "server/storage/migrations.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using internal::Connection;
using internal::Migration;
using ::testing::HasSubstr;

std::unique_ptr<Connection> OpenRaw(const std::string& path) {
  return Connection::Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                          5000)
      .value();
}

TEST(MigrationsTest, EmbeddedAreNumberedFromOneWithoutGaps) {
  const absl::Span<const Migration> migrations = internal::EmbeddedMigrations();
  ASSERT_FALSE(migrations.empty());
  for (size_t i = 0; i < migrations.size(); ++i) {
    EXPECT_EQ(migrations[i].version, static_cast<int>(i) + 1);
  }
  EXPECT_STREQ(migrations[0].name, "initial");
  EXPECT_THAT(migrations[0].sql, HasSubstr("CREATE TABLE genomes"));
}

TEST(MigrationsTest, AppliedOnceAndRecorded) {
  const std::string path = FreshDatabasePath();
  const int64_t newest = internal::EmbeddedMigrations().back().version;
  std::string first_applied_at;
  {
    std::unique_ptr<Store> store = OpenSqliteStore(path).value();
    EXPECT_EQ(GetSqliteStoreStats(*store).schema_version, newest);
  }
  {
    RawDb raw(path);
    EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM schema_migrations"), newest);
    EXPECT_EQ(raw.Int("SELECT MAX(version) FROM schema_migrations"), newest);
    EXPECT_EQ(raw.Text("SELECT name FROM schema_migrations WHERE version = 1"),
              "initial");
    EXPECT_GT(raw.Int("SELECT MIN(applied_at_ms) FROM schema_migrations"), 0);
    first_applied_at =
        raw.Text("SELECT group_concat(applied_at_ms) FROM schema_migrations");
    EXPECT_EQ(raw.Text("PRAGMA journal_mode"), "wal");
  }
  for (int i = 0; i < 2; ++i) {
    std::unique_ptr<Store> store = OpenSqliteStore(path).value();
    EXPECT_EQ(GetSqliteStoreStats(*store).schema_version, newest);
  }
  RawDb raw(path);
  EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM schema_migrations"), newest);
  EXPECT_EQ(
      raw.Text("SELECT group_concat(applied_at_ms) FROM schema_migrations"),
      first_applied_at);
}

TEST(MigrationsTest, NewerSchemaIsRefused) {
  const std::string path = FreshDatabasePath();
  { ASSERT_TRUE(OpenSqliteStore(path).ok()); }
  {
    RawDb raw(path);
    raw.Exec(
        "INSERT INTO schema_migrations (version, name, applied_at_ms) "
        "VALUES (9999, 'from_the_future', 1)");
  }
  const absl::Status status = OpenSqliteStore(path).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(status.message(), HasSubstr("schema version is 9999"));
  EXPECT_THAT(status.message(), HasSubstr("newer than this binary's"));
  EXPECT_THAT(status.message(), HasSubstr(path));
}

TEST(MigrationsTest, EachRunsInItsOwnTransaction) {
  const std::string path = FreshDatabasePath();
  const Migration broken[] = {
      {1, "one", "CREATE TABLE one (x INTEGER);"},
      {2, "two",
       "CREATE TABLE two (x INTEGER); INSERT INTO nowhere VALUES (1);"},
  };
  std::unique_ptr<Connection> db = OpenRaw(path);
  const absl::Status status = internal::ApplyMigrations(*db, broken);
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(status.message(), HasSubstr("migration 0002_two failed"));
  EXPECT_THAT(status.message(), HasSubstr("no such table: nowhere"));
  EXPECT_EQ(internal::SchemaVersion(*db).value(), 1);
  EXPECT_EQ(
      db->QueryInt("SELECT COUNT(*) FROM sqlite_schema WHERE name = 'two'")
          .value(),
      0);  // rolled back with its migration
  EXPECT_FALSE(db->InTransaction());

  const Migration fixed[] = {
      {1, "one", "CREATE TABLE one (x INTEGER);"},
      {2, "two", "CREATE TABLE two (x INTEGER);"},
      {3, "three", "INSERT INTO two VALUES (3);"},
  };
  ASSERT_TRUE(internal::ApplyMigrations(*db, fixed).ok());
  EXPECT_EQ(internal::SchemaVersion(*db).value(), 3);
  EXPECT_EQ(db->QueryInt("SELECT x FROM two").value(), 3);
  // Applying again changes nothing.
  ASSERT_TRUE(internal::ApplyMigrations(*db, fixed).ok());
  EXPECT_EQ(db->QueryInt("SELECT COUNT(*) FROM two").value(), 1);
}

// Inserts population 1, owned by alice, with only the columns of 0001-0002.
bool InsertOldPopulation(Connection& db) {
  return db
      .Exec(
          "INSERT INTO populations (display_name, species, size, seed, "
          "duration_s, frame_rate, steps_per_second, gravity, "
          "restitution, restitution_threshold, friction, linear_damping, "
          "angular_damping, impulse_iterations, muscle_strength, "
          "mutation_rate, mutation_sigma, crossover, reproduction, "
          "selection, tournament_size, elitism, vote_weight, picks_only, "
          "fitness_metric, generation, target_generation, create_time_ms, "
          "owner) VALUES ('old', 'walker2d', 4, 1, 10.0, 30.0, 120, 9.81, "
          "0.2, 0.5, 0.9, 0.1, 0.5, 4, 3.0, 0.1, 0.1, 0, 0, 0, 3, 2, 0.0, "
          "0, 0, 0, 0, 1, 'alice')")
      .ok();
}

// A population stored before 0003 (with an owner, from 0002) becomes private;
// a visibility outside (1, 2) is refused by the schema.
TEST(MigrationsTest, VisibilityOfOlderPopulationsIsPrivate) {
  const std::string path = FreshDatabasePath();
  {
    std::unique_ptr<Connection> db = OpenRaw(path);
    ASSERT_TRUE(internal::ApplyMigrations(
                    *db, internal::EmbeddedMigrations().subspan(0, 2))
                    .ok());
    ASSERT_TRUE(InsertOldPopulation(*db));
  }
  std::unique_ptr<Store> store = OpenSqliteStore(path).value();
  const PopulationRecord old = store->GetPopulation(1).value();
  EXPECT_EQ(old.owner, "alice");
  EXPECT_EQ(old.visibility, Visibility::kPrivate);
  EXPECT_TRUE(store->ListPopulations(0, 10, "bob").value().empty());
  store.reset();
  std::unique_ptr<Connection> db = OpenRaw(path);
  EXPECT_FALSE(db->Exec("UPDATE populations SET visibility = 3").ok());
}

// Everything stored before 0007 was evaluated with physics version 1, and
// reads back so, with its genomes' motor clock at exactly 1; the schema
// refuses a version other than 1 or 2.
TEST(MigrationsTest, PopulationsStoredBeforePhysicsVersionsAreVersion1) {
  const std::string path = FreshDatabasePath();
  {
    std::unique_ptr<Connection> db = OpenRaw(path);
    ASSERT_TRUE(internal::ApplyMigrations(
                    *db, internal::EmbeddedMigrations().subspan(0, 6))
                    .ok());
    ASSERT_TRUE(InsertOldPopulation(*db));
    ASSERT_TRUE(db->Exec("INSERT INTO genomes (population_id, generation, "
                         "idx, genes, origin, seed, creator, state, fitness, "
                         "displacement, distance, head_height, trace_hash, "
                         "create_time_ms) VALUES (1, 0, 0, zeroblob(136), 0, "
                         "7, '', 2, 1.5, 1.5, 1.5, 0.2, 42, 1)")
                    .ok());
  }
  std::unique_ptr<Store> store = OpenSqliteStore(path).value();
  const PopulationRecord old = store->GetPopulation(1).value();
  EXPECT_EQ(old.settings.physics_version, 1);
  EXPECT_EQ(old.settings.muscle_strength, 3.0);
  EXPECT_EQ(old.settings.muscle_power, 1.0);
  EXPECT_EQ(old.settings.upright_fraction, 0.5);
  const GenomeRecord genome = store->GetGenome(1).value();
  EXPECT_EQ(genome.motor_clock, 1.0);
  EXPECT_EQ(genome.upright_displacement, 0.0);
  // And before 0008: no fitness path, and no path error.
  EXPECT_TRUE(old.fitness_path.empty());
  EXPECT_FALSE(old.map_elites.has_value());  // and before 0009: no grid
  EXPECT_EQ(genome.path_error, 0.0);
  store.reset();
  std::unique_ptr<Connection> db = OpenRaw(path);
  EXPECT_FALSE(db->Exec("UPDATE populations SET physics_version = 3").ok());
  EXPECT_TRUE(db->Exec("UPDATE populations SET physics_version = 2").ok());
}

TEST(OpenTest, SecondStoreOnTheSameFileIsRefused) {
  const std::string path = FreshDatabasePath();
  {
    std::unique_ptr<Store> store = OpenSqliteStore(path).value();
    const absl::Status status = OpenSqliteStore(path).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(status.message(), HasSubstr("in use by another evod or store"));
  }
  EXPECT_TRUE(OpenSqliteStore(path).ok());
}

TEST(OpenTest, BadOptionsAndPathsAreRejected) {
  const std::string path = FreshDatabasePath();
  SqliteStoreOptions options;
  options.read_connections = 0;
  EXPECT_EQ(OpenSqliteStore(path, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = SqliteStoreOptions();
  options.max_batch = 0;
  EXPECT_EQ(OpenSqliteStore(path, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = SqliteStoreOptions();
  for (int mib : {-1, 4097}) {
    options.read_cache_mib = mib;
    const absl::Status bad = OpenSqliteStore(path, options).status();
    EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(bad.message(), HasSubstr("read_cache_mib"));
  }
  EXPECT_EQ(OpenSqliteStore(":memory:").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(OpenSqliteStore("").status().code(),
            absl::StatusCode::kInvalidArgument);
  const absl::Status missing_dir =
      OpenSqliteStore(::testing::TempDir() + "no/such/dir/x.db").status();
  EXPECT_EQ(missing_dir.code(), absl::StatusCode::kInternal);
}

TEST(OpenTest, SynchronousFullWorks) {
  SqliteStoreOptions options;
  options.synchronous_full = true;
  const std::string path = FreshDatabasePath();
  std::unique_ptr<Store> store = OpenSqliteStore(path, options).value();
  EXPECT_TRUE(
      store->CreatePopulation(SamplePopulation(), SampleGeneration(2)).ok());
}

TEST(OpenTest, ForeignKeysAndStrictTypesAreEnforced) {
  const std::string path = FreshDatabasePath();
  { ASSERT_TRUE(OpenSqliteStore(path).ok()); }
  RawDb raw(path);
  // STRICT: a text where a double belongs is refused (the CHECK on ANY
  // columns).
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const int rc = sqlite3_exec(
      db,
      "INSERT INTO populations (display_name, species, size, seed, duration_s, "
      "frame_rate, steps_per_second, gravity, restitution, "
      "restitution_threshold, friction, linear_damping, angular_damping, "
      "impulse_iterations, muscle_strength, mutation_rate, mutation_sigma, "
      "crossover, reproduction, selection, tournament_size, elitism, "
      "vote_weight, picks_only, fitness_metric, generation, target_generation, "
      "create_time_ms) VALUES ('p', 's', 1, 1, 'ten', 30.0, 120, 9.81, 0.2, "
      "0.5, 0.9, 0.1, 0.5, 4, 3.0, 0.1, 0.1, 0, 0, 0, 3, 2, 0.0, 0, 0, 0, 0, "
      "0)",
      nullptr, nullptr, nullptr);
  EXPECT_EQ(rc, SQLITE_CONSTRAINT) << sqlite3_errmsg(db);
  sqlite3_close(db);
}

}  // namespace
}  // namespace evo::storage::testing

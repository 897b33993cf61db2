// What only the PostgreSQL store has: its binary round trip as PostgreSQL
// itself sees it, the one-coordinator lock, migrations, id order under
// concurrent inserts, lost connections and errors. The Store methods
// themselves are the store suite's (store_*_test.cc), run on both backends.
#include "server/storage/pg_store.h"

#include <libpq-fe.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A plain libpq connection for looking at what the store wrote.
class RawPg {
 public:
  explicit RawPg(const std::string& conninfo)
      : conn_(PQconnectdb(conninfo.c_str())) {
    EXPECT_EQ(PQstatus(conn_), CONNECTION_OK) << PQerrorMessage(conn_);
  }
  RawPg(const RawPg&) = delete;
  RawPg& operator=(const RawPg&) = delete;
  ~RawPg() { PQfinish(conn_); }

  // The first column of the first row, as text ("" when none).
  std::string Text(const std::string& sql) {
    PGresult* r = PQexec(conn_, sql.c_str());
    const ExecStatusType status = PQresultStatus(r);
    EXPECT_TRUE(status == PGRES_TUPLES_OK || status == PGRES_COMMAND_OK)
        << sql << ": " << PQresultErrorMessage(r);
    std::string value;
    if (status == PGRES_TUPLES_OK && PQntuples(r) > 0) {
      value = PQgetvalue(r, 0, 0);
    }
    PQclear(r);
    return value;
  }

 private:
  PGconn* conn_;
};

TEST(PostgresStoreTest, StoresEveryBitAsPostgresSeesIt) {
  const std::string db = FreshDatabase();
  std::unique_ptr<Store> store = OpenPostgresStore(db).value();
  PopulationRecord p = SamplePopulation();
  p.seed = 0xfedcba9876543210ULL;  // above INT64_MAX
  p.settings.gravity = -0.0;
  p.settings.restitution = std::nextafter(0.0, 1.0);  // the smallest denormal
  p.settings.muscle_strength = std::numeric_limits<double>::infinity();
  NewGenome g = SampleGenome(0, {7, 9});
  g.genes = {0.1, -0.0};
  const PopulationRecord created = store->CreatePopulation(p, {g}).value();
  RawPg raw(db);
  const std::string where = absl::StrCat(" WHERE id = ", created.id);
  // float8 keeps the sign of zero, the denormal and the infinity.
  EXPECT_EQ(raw.Text("SELECT gravity::text FROM populations" + where), "-0");
  EXPECT_EQ(raw.Text("SELECT restitution::text FROM populations" + where),
            "5e-324");
  EXPECT_EQ(raw.Text("SELECT muscle_strength::text FROM populations" + where),
            "Infinity");
  // The uint64 seed is the int64 with the same bits.
  EXPECT_EQ(raw.Text("SELECT seed::text FROM populations" + where),
            std::to_string(static_cast<int64_t>(0xfedcba9876543210ULL)));
  // Genes: 8 bytes each, little-endian (0.1 is 0x3fb999999999999a).
  const std::string genome_where =
      absl::StrCat(" WHERE population_id = ", created.id);
  EXPECT_EQ(raw.Text("SELECT encode(genes, 'hex') FROM genomes" + genome_where),
            "9a9999999999b93f0000000000000080");
  EXPECT_EQ(raw.Text("SELECT parents::text FROM genomes" + genome_where),
            "{7,9}");
  EXPECT_EQ(raw.Text("SELECT MAX(version)::text FROM schema_migrations"), "4");
}

TEST(PostgresStoreTest, OneExclusiveStorePerDatabase) {
  const std::string db = FreshDatabase();
  std::unique_ptr<Store> first = OpenPostgresStore(db).value();
  const absl::StatusOr<std::unique_ptr<Store>> second = OpenPostgresStore(db);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(second.status().message(),
              HasSubstr("another evod already serves this PostgreSQL"));
  // A tool (evod user) opens beside it, and writes what the server reads.
  std::unique_ptr<Store> tool =
      OpenPostgresStore(db, {.connections = 1, .exclusive = false}).value();
  ASSERT_TRUE(tool->AddUser("alice", std::string(64, 'a')).ok());
  EXPECT_EQ(first->FindUserByTokenHash(std::string(64, 'a'))->name, "alice");
  // The lock goes with the store.
  first.reset();
  EXPECT_TRUE(OpenPostgresStore(db).ok());
}

// The coordinator lock lives in one session. When that session ends (a
// PostgreSQL restart, pg_terminate_backend), the store takes the lock again
// if it is free, and otherwise writes nothing more: two evods never both
// serve one database.
TEST(PostgresStoreTest, AStoreThatLostItsLockWritesOnlyIfItRetakesIt) {
  const std::string db = FreshDatabase();
  std::unique_ptr<Store> first = OpenPostgresStore(db).value();
  const PopulationRecord p =
      first->CreatePopulation(SamplePopulation(), {}).value();
  RawPg raw(db);
  const std::string kill_lock_session =
      "SELECT COUNT(pg_terminate_backend(pid))::text FROM pg_locks "
      "WHERE locktype = 'advisory' AND granted AND database = (SELECT oid "
      "FROM pg_database WHERE datname = current_database()) AND "
      "((classid::bigint << 32) | objid::bigint) = 435778682882";  // 0x65766f0002
  // pg_terminate_backend only signals: waits (up to 5 s) until the session
  // has ended and its lock is free.
  const auto lock_freed = [&] {
    const std::string held =
        "SELECT COUNT(*)::text FROM pg_locks WHERE locktype = 'advisory' AND "
        "granted AND database = (SELECT oid FROM pg_database WHERE datname = "
        "current_database()) AND ((classid::bigint << 32) | objid::bigint) = "
        "435778682882";
    for (int i = 0; i < 500 && raw.Text(held) != "0"; ++i) {
      absl::SleepFor(absl::Milliseconds(10));
    }
    return raw.Text(held) == "0";
  };
  // Nobody else wants it: the first store takes it again and writes on.
  EXPECT_EQ(raw.Text(kill_lock_session), "1");
  EXPECT_TRUE(lock_freed());
  EXPECT_TRUE(first->AddTargetGenerations(p.id, 1).ok());
  EXPECT_EQ(OpenPostgresStore(db).status().code(),
            absl::StatusCode::kFailedPrecondition);
  // Killed again, and a second store takes the database first.
  EXPECT_EQ(raw.Text(kill_lock_session), "1");
  EXPECT_TRUE(lock_freed());
  std::unique_ptr<Store> second = OpenPostgresStore(db).value();
  const absl::Status refused = first->AddTargetGenerations(p.id, 1).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(refused.message(), HasSubstr("lost its hold"));
  EXPECT_TRUE(second->AddTargetGenerations(p.id, 1).ok());
  EXPECT_EQ(second->GetPopulation(p.id)->target_generation, 2);
  // Reads still work on the first (it only stops writing).
  EXPECT_TRUE(first->GetPopulation(p.id).ok());
}

TEST(PostgresStoreTest, RefusesANewerSchemaAndMigratesOnce) {
  const std::string db = FreshDatabase();
  // Eight openers at once migrate the new database once.
  std::vector<std::thread> openers;
  std::atomic<int> failures{0};
  for (int i = 0; i < 8; ++i) {
    openers.emplace_back([&] {
      if (!OpenPostgresStore(db, {.connections = 1, .exclusive = false}).ok()) {
        ++failures;
      }
    });
  }
  for (std::thread& t : openers) t.join();
  EXPECT_EQ(failures.load(), 0);
  RawPg raw(db);
  EXPECT_EQ(raw.Text("SELECT COUNT(*)::text FROM schema_migrations"), "4");
  raw.Text("INSERT INTO schema_migrations VALUES (99, 'future', 0)");
  const absl::StatusOr<std::unique_ptr<Store>> opened = OpenPostgresStore(db);
  EXPECT_EQ(opened.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(opened.status().message(), HasSubstr("schema version 99"));
}

TEST(PostgresStoreTest, UnreachableServerIsUnavailableWithoutThePassword) {
  const absl::StatusOr<std::unique_ptr<Store>> opened = OpenPostgresStore(
      "host=/nonexistent-evo port=5432 user=evo password=hunter2 dbname=x");
  EXPECT_EQ(opened.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(opened.status().message(), HasSubstr("cannot connect"));
  EXPECT_THAT(opened.status().message(), Not(HasSubstr("hunter2")));
  EXPECT_EQ(
      OpenPostgresStore(FreshDatabase(), {.connections = 0}).status().code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      OpenPostgresStore(FreshDatabase(), {.max_attempts = 0}).status().code(),
      absl::StatusCode::kInvalidArgument);
}

// Concurrent inserts draw ids in one order and commit them in that order, so
// a reader following "ids after the last one seen" (WatchPopulation, evo
// genomes --follow) never skips a genome that committed late.
TEST(PostgresStoreTest, AReaderFollowingIdsMissesNoConcurrentInsert) {
  const std::string db = FreshDatabase();
  std::unique_ptr<Store> store = OpenPostgresStore(db).value();
  const PopulationRecord p =
      store->CreatePopulation(SamplePopulation(), {}).value();
  constexpr int kWriters = 6, kAdds = 30;
  std::atomic<bool> done{false};
  std::set<int64_t> seen;
  std::thread reader([&] {
    GenomeQuery query;
    query.population_id = p.id;
    query.limit = 10000;
    while (true) {
      const bool last = done.load();
      const std::vector<GenomeRecord> page = store->ListGenomes(query).value();
      for (const GenomeRecord& g : page) seen.insert(g.id);
      if (!page.empty()) query.after_id = page.back().id;
      if (last) break;
    }
  });
  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&] {
      for (int i = 0; i < kAdds; ++i) {
        EXPECT_TRUE(
            store->AddGenomes(p.id, {SampleGenome(0), SampleGenome(1)}).ok());
      }
    });
  }
  for (std::thread& t : writers) t.join();
  done = true;
  reader.join();
  EXPECT_EQ(seen.size(), size_t{kWriters * kAdds * 2});
  EXPECT_EQ(store->NewestGenomeId().value(), *seen.rbegin());
}

// A connection the server drops (a restart, an administrator's
// pg_terminate_backend) is replaced; reads after it succeed.
TEST(PostgresStoreTest, ReconnectsAfterTheServerDropsItsConnections) {
  const std::string db = FreshDatabase();
  std::unique_ptr<Store> store =
      OpenPostgresStore(db, {.connections = 2, .exclusive = false}).value();
  const PopulationRecord p =
      store->CreatePopulation(SamplePopulation(), SampleGeneration(3)).value();
  RawPg raw(db);
  const std::string killed = raw.Text(
      "SELECT COUNT(pg_terminate_backend(pid))::text FROM pg_stat_activity "
      "WHERE datname = current_database() AND pid <> pg_backend_pid()");
  EXPECT_NE(killed, "0");
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(store->GetPopulation(p.id)->id, p.id);
  }
  EXPECT_EQ(store->AddGenomes(p.id, {SampleGenome(0)})->size(), 1u);
}

TEST(PostgresStoreTest, ListsUsersWithoutOpeningTheStore) {
  const std::string db = FreshDatabase();
  EXPECT_TRUE(ListPostgresUsers(db)->empty());  // no schema yet
  {
    std::unique_ptr<Store> store = OpenPostgresStore(db).value();
    ASSERT_TRUE(store->AddUser("bob", std::string(64, 'b')).ok());
    ASSERT_TRUE(store->AddUser("alice", std::string(64, 'a')).ok());
    ASSERT_TRUE(store->RevokeUser("bob").ok());
  }
  const std::vector<UserRecord> users = ListPostgresUsers(db).value();
  ASSERT_EQ(users.size(), 2u);
  EXPECT_EQ(users[0].name, "alice");
  EXPECT_TRUE(users[1].revoked_ms.has_value());
  EXPECT_TRUE(IsPostgresUri("postgresql://evo@%2Ftmp/evo"));
  EXPECT_TRUE(IsPostgresUri("postgres://h/db"));
  EXPECT_FALSE(IsPostgresUri("/var/lib/evo/evo.db"));
}

}  // namespace
}  // namespace evo::storage::testing

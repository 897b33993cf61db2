// Helpers shared by the storage tests: fresh databases, sample records, and
// raw SQLite access for checking what is on disk.
//
// The store suite (every store_*_test.cc) is built twice: against SQLite
// files, and with EVO_STORE_TEST_POSTGRES defined, against fresh databases of
// a real PostgreSQL 15 (postgres_server.h). kPostgres tells a test which; the
// few checks that read SQLite's file directly run only on SQLite.
#ifndef EVO_TESTS_STORAGE_TEST_UTIL_H_
#define EVO_TESTS_STORAGE_TEST_UTIL_H_

#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "server/storage/pg_store.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/store.h"
#include "tests/storage/postgres_server.h"

namespace evo::storage::testing {

// A database path no other test uses, with no file there yet.
inline std::string FreshDatabasePath() {
  static std::atomic<int> counter{0};
  const ::testing::TestInfo* test =
      ::testing::UnitTest::GetInstance()->current_test_info();
  std::string test_name = test != nullptr ? test->name() : "x";
  for (char& c : test_name) {
    if (c == '/') c = '_';
  }
  const std::string name =
      absl::StrCat(::testing::TempDir(), "evo_storage_", getpid(), "_",
                   counter++, "_", test_name, ".db");
  for (const char* suffix : {"", "-wal", "-shm", "-lock", "-journal"}) {
    std::remove((name + suffix).c_str());
  }
  return name;
}

#ifdef EVO_STORE_TEST_POSTGRES
inline constexpr bool kPostgres = true;
#else
inline constexpr bool kPostgres = false;
#endif

// The test's database: a fresh SQLite file name, or a fresh PostgreSQL
// database's connection string (a failed test when there is no server).
inline std::string FreshDatabase() {
  if (!kPostgres) return FreshDatabasePath();
  absl::StatusOr<std::string> db = evo::testing::NewPostgresDatabase();
  EXPECT_TRUE(db.ok()) << db.status();
  return db.ok() ? *db : std::string("host=/nonexistent");
}

// Opens the store of the test's backend on `db` (FreshDatabase); `options`
// apply to SQLite only.
inline absl::StatusOr<std::unique_ptr<Store>> OpenTestStore(
    const std::string& db, const SqliteStoreOptions& options = {}) {
  if (kPostgres) return OpenPostgresStore(db);
  return OpenSqliteStore(db, options);
}

inline bool SameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

inline PopulationRecord SamplePopulation(const std::string& name = "pop") {
  PopulationRecord p;
  p.display_name = name;
  p.species = "walker2d";
  p.size = 4;
  p.seed = 42;
  p.target_generation = 0;
  return p;
}

inline NewGenome SampleGenome(int index, std::vector<int64_t> parents = {}) {
  NewGenome g;
  g.index = index;
  g.genes = {0.25, 0.5, 0.75, 1.0 / (index + 3)};
  g.origin = parents.empty() ? evolution::Origin::kRandom
                             : evolution::Origin::kCrossover;
  g.parents = std::move(parents);
  g.seed = 1000 + static_cast<uint64_t>(index);
  return g;
}

inline std::vector<NewGenome> SampleGeneration(int size) {
  std::vector<NewGenome> genomes;
  for (int i = 0; i < size; ++i) genomes.push_back(SampleGenome(i));
  return genomes;
}

inline EvaluationOutcome DoneOutcome(int64_t id, double fitness) {
  EvaluationOutcome o;
  o.genome_id = id;
  o.ok = true;
  o.fitness = fitness;
  o.displacement = fitness;
  o.distance = fitness * 2;
  o.head_height = 0.5;
  o.trace_hash = static_cast<uint64_t>(id) * 0x9e3779b97f4a7c15ULL;
  return o;
}

inline EvaluationOutcome FailedOutcome(int64_t id, const std::string& error) {
  EvaluationOutcome o;
  o.genome_id = id;
  o.ok = false;
  o.error = error;
  return o;
}

inline std::vector<int64_t> Ids(const std::vector<GenomeRecord>& genomes) {
  std::vector<int64_t> ids;
  for (const GenomeRecord& g : genomes) ids.push_back(g.id);
  return ids;
}

// A raw SQLite connection (read-write, so tests can tamper with the file).
class RawDb {
 public:
  explicit RawDb(const std::string& path) {
    EXPECT_EQ(
        sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr),
        SQLITE_OK);
    sqlite3_busy_timeout(db_, 5000);
  }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;
  ~RawDb() { sqlite3_close_v2(db_); }

  void Exec(const std::string& sql) {
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error),
              SQLITE_OK)
        << sql << ": " << (error != nullptr ? error : "");
    sqlite3_free(error);
  }
  int64_t Int(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr),
              SQLITE_OK)
        << sql << ": " << sqlite3_errmsg(db_);
    int64_t value = -1;
    if (stmt != nullptr && sqlite3_step(stmt) == SQLITE_ROW) {
      value = sqlite3_column_int64(stmt, 0);
    }
    sqlite3_finalize(stmt);
    return value;
  }
  std::string Text(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr),
              SQLITE_OK)
        << sql << ": " << sqlite3_errmsg(db_);
    std::string value;
    if (stmt != nullptr && sqlite3_step(stmt) == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(stmt, 0);
      if (text != nullptr) value = reinterpret_cast<const char*>(text);
    }
    sqlite3_finalize(stmt);
    return value;
  }

 private:
  sqlite3* db_ = nullptr;
};

// A one-shot signal (std::promise; absl::Notification would hide the
// synchronisation from ThreadSanitizer, as Debian's Abseil is not built for
// it).
class Signal {
 public:
  void Notify() { promise_.set_value(); }
  void Wait() { future_.wait(); }

 private:
  std::promise<void> promise_;
  std::shared_future<void> future_ = promise_.get_future().share();
};

// A fixture with a store on a fresh database, and Reopen() to close and open
// it.
class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = FreshDatabase();
    Open();
  }
  void Open(const SqliteStoreOptions& options = {}) {
    absl::StatusOr<std::unique_ptr<Store>> store =
        OpenTestStore(path_, options);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }
  void Reopen() {
    store_.reset();
    Open();
  }
  // A population with `size` generation-0 genomes; their records in *genomes.
  PopulationRecord Create(int size,
                          std::vector<GenomeRecord>* genomes = nullptr,
                          int64_t target = 0) {
    PopulationRecord p = SamplePopulation();
    p.size = size;
    p.target_generation = target;
    absl::StatusOr<PopulationRecord> created =
        store_->CreatePopulation(p, SampleGeneration(size));
    EXPECT_TRUE(created.ok()) << created.status();
    if (genomes != nullptr) {
      GenomeQuery query;
      query.population_id = created->id;
      query.limit = 1000;
      *genomes = store_->ListGenomes(query).value();
    }
    return *created;
  }

  std::string path_;  // the database (FreshDatabase)
  std::unique_ptr<Store> store_;
};

// A store holding alice's population of 4 genomes (generation 0, target 1) and
// the users alice, bob and carol: the sessions and sharing tests start here.
class SessionStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = FreshDatabase();
    Open();
    PopulationRecord p = SamplePopulation();
    p.owner = "alice";
    p.target_generation = 1;
    population_ = store_->CreatePopulation(p, SampleGeneration(4)).value();
    GenomeQuery query;
    query.population_id = population_.id;
    genomes_ = Ids(store_->ListGenomes(query).value());
    for (const char* user : {"alice", "bob", "carol"}) {
      ASSERT_TRUE(store_->AddUser(user, std::string(64, user[0])).ok());
    }
  }

  // (Re)opens the store on the test's database.
  void Open() {
    store_.reset();
    absl::StatusOr<std::unique_ptr<Store>> store = OpenTestStore(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  std::string path_;  // the database (FreshDatabase)
  std::unique_ptr<Store> store_;
  PopulationRecord population_;
  std::vector<int64_t> genomes_;
};

}  // namespace evo::storage::testing

#endif  // EVO_TESTS_STORAGE_TEST_UTIL_H_

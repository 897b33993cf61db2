// The SQLite wrapper's transactions (server/storage/sqlite_db.h), on a real
// file: a Transaction commits only when told to, and rolls back otherwise.
#include "server/storage/sqlite_db.h"

#include <sqlite3.h>

#include <memory>
#include <string>

#include "gtest/gtest.h"
#include "tests/storage/test_util.h"

namespace evo::storage::internal {
namespace {

class TransactionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = testing::FreshDatabasePath();
    auto db = Connection::Open(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                               1000);
    ASSERT_TRUE(db.ok()) << db.status();
    db_ = *std::move(db);
    ASSERT_TRUE(db_->Exec("CREATE TABLE t (x INTEGER)").ok());
  }

  int64_t Rows() { return *db_->QueryInt("SELECT count(*) FROM t"); }

  std::string path_;
  std::unique_ptr<Connection> db_;
};

TEST_F(TransactionTest, CommitKeepsTheWrites) {
  absl::StatusOr<Transaction> t = Transaction::Begin(db_.get());
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_TRUE(db_->InTransaction());
  ASSERT_TRUE(db_->Exec("INSERT INTO t VALUES (1)").ok());
  EXPECT_TRUE(t->Commit().ok());
  EXPECT_FALSE(db_->InTransaction());
  EXPECT_EQ(Rows(), 1);
  EXPECT_FALSE(t->Commit().ok()) << "a second commit";
}

TEST_F(TransactionTest, AnUncommittedTransactionRollsBack) {
  {
    absl::StatusOr<Transaction> t = Transaction::Begin(db_.get());
    ASSERT_TRUE(t.ok()) << t.status();
    ASSERT_TRUE(db_->Exec("INSERT INTO t VALUES (1)").ok());
    const Transaction moved = *std::move(t);  // the move owns it now
  }
  EXPECT_FALSE(db_->InTransaction());
  EXPECT_EQ(Rows(), 0);
}

TEST_F(TransactionTest, BeginFailsInsideAnotherTransaction) {
  absl::StatusOr<Transaction> outer = Transaction::Begin(db_.get());
  ASSERT_TRUE(outer.ok());
  EXPECT_FALSE(Transaction::Begin(db_.get()).ok());
  EXPECT_TRUE(db_->InTransaction()) << "the outer one is untouched";
}

}  // namespace
}  // namespace evo::storage::internal

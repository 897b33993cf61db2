// The query plans of ListGenomes' SQL on the real schema: each listing walks
// an index in its own order, never a sort of every genome of the population
// (a page must cost the same on the first page and the hundredth, with 10 or
// 100,000 genomes).
#include "server/storage/sqlite_statements.h"

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/migrations.h"
#include "server/storage/sqlite_db.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using internal::Connection;
using ::testing::HasSubstr;
using ::testing::Not;

class GenomeQueryPlanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = Connection::Open(FreshDatabasePath(),
                           SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, 5000)
              .value();
    ASSERT_TRUE(
        internal::ApplyMigrations(*db_, internal::EmbeddedMigrations()).ok());
  }

  // EXPLAIN QUERY PLAN's detail lines for `sql`, joined by " | ".
  std::string Plan(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    const std::string explain = "EXPLAIN QUERY PLAN " + sql;
    EXPECT_EQ(sqlite3_prepare_v2(db_->db(), explain.c_str(), -1, &stmt,
                                 nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db_->db());
    std::string plan;
    while (stmt != nullptr && sqlite3_step(stmt) == SQLITE_ROW) {
      if (!plan.empty()) plan += " | ";
      plan += reinterpret_cast<const char*>(sqlite3_column_text(stmt, 3));
    }
    sqlite3_finalize(stmt);
    return plan;
  }

  std::unique_ptr<Connection> db_;
};

GenomeQuery ByFitness(bool after) {
  GenomeQuery q;
  q.population_id = 1;
  q.order = GenomeOrder::kByFitnessDesc;
  if (after) q.after_fitness = 0.5;
  return q;
}

TEST_F(GenomeQueryPlanTest, ByIdWalksThePopulationIndexBetweenItsBounds) {
  for (bool state : {false, true}) {
    GenomeQuery q;
    q.population_id = 1;
    if (state) q.state = GenomeState::kDone;
    const std::string plan = Plan(internal::ListGenomesSql(q));
    EXPECT_THAT(plan, Not(HasSubstr("TEMP B-TREE"))) << plan;
    EXPECT_THAT(plan, HasSubstr("rowid>? AND rowid<?")) << plan;
  }
}

TEST_F(GenomeQueryPlanTest, ByFitnessWalksTheFitnessIndexWithABound) {
  for (bool after : {false, true}) {
    const std::string plan = Plan(internal::ListGenomesSql(ByFitness(after)));
    EXPECT_THAT(plan, HasSubstr("INDEX genomes_by_fitness")) << plan;
    EXPECT_THAT(plan, Not(HasSubstr("TEMP B-TREE"))) << plan;
  }
}

TEST_F(GenomeQueryPlanTest, CountsUseAnIndexAlone) {
  GenomeQuery by_id;
  by_id.population_id = 1;
  for (const GenomeQuery& q : {by_id, ByFitness(false), ByFitness(true)}) {
    const std::string plan = Plan(internal::CountGenomesSql(q));
    EXPECT_THAT(plan, HasSubstr("INDEX")) << plan;
    EXPECT_THAT(plan, Not(HasSubstr("SCAN genomes"))) << plan;
  }
}

}  // namespace
}  // namespace evo::storage::testing

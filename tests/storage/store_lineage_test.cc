// The store: AdvanceGeneration, ListAncestors, and a reopen that keeps
// everything.
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// A breeder that records its calls and returns `size` children whose parents
// are the first done genome.
struct RecordingBreeder {
  int size = 3;
  int calls = 0;
  PopulationRecord population;
  std::vector<int64_t> done_ids;

  Store::Breeder AsBreeder() {
    return
        [this](const PopulationRecord& p, const std::vector<GenomeRecord>& done)
            -> absl::StatusOr<std::vector<NewGenome>> {
          ++calls;
          population = p;
          done_ids = Ids(done);
          std::vector<NewGenome> children;
          for (int i = 0; i < size; ++i) {
            NewGenome child = SampleGenome(i, {done.empty() ? 0 : done[0].id});
            child.origin = evolution::Origin::kMutation;
            children.push_back(child);
          }
          return children;
        };
  }
};

class AdvanceTest : public StoreTest {
 protected:
  void SetUp() override {
    StoreTest::SetUp();
    population_ = Create(4, &genomes_, /*target=*/2);
  }
  void FinishAll() {
    ASSERT_TRUE(store_
                    ->RecordOutcomes({DoneOutcome(genomes_[0].id, 1),
                                      FailedOutcome(genomes_[1].id, "x"),
                                      DoneOutcome(genomes_[2].id, 3),
                                      DoneOutcome(genomes_[3].id, 2)})
                    .ok());
  }
  int64_t GenomeCount() {
    GenomeQuery query;
    query.population_id = population_.id;
    query.limit = 1000;
    return static_cast<int64_t>(store_->ListGenomes(query)->size());
  }

  PopulationRecord population_;
  std::vector<GenomeRecord> genomes_;
  RecordingBreeder breeder_;
};

TEST_F(AdvanceTest, BreedsTheNextGenerationWhenComplete) {
  FinishAll();
  const std::vector<GenomeRecord> bred =
      store_->AdvanceGeneration(population_.id, 0, breeder_.AsBreeder())
          .value();
  EXPECT_EQ(breeder_.calls, 1);
  EXPECT_EQ(breeder_.population.generation, 0);
  EXPECT_EQ(breeder_.population.id, population_.id);
  // Done genomes only, by id.
  EXPECT_THAT(breeder_.done_ids,
              ElementsAre(genomes_[0].id, genomes_[2].id, genomes_[3].id));
  ASSERT_EQ(bred.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(bred[i].generation, 1);
    EXPECT_EQ(bred[i].index, i);
    EXPECT_EQ(bred[i].state, GenomeState::kPending);
    EXPECT_EQ(bred[i].origin, evolution::Origin::kMutation);
    EXPECT_THAT(bred[i].parents, ElementsAre(genomes_[0].id));
    EXPECT_EQ(store_->GetGenome(bred[i].id)->generation, 1);
  }
  const PopulationRecord p = store_->GetPopulation(population_.id).value();
  EXPECT_EQ(p.generation, 1);
  EXPECT_EQ(p.target_generation, 2);
  // Generation 0 is no longer the newest: nothing more happens for it.
  EXPECT_THAT(store_->AdvanceGeneration(population_.id, 0, breeder_.AsBreeder())
                  .value(),
              IsEmpty());
  EXPECT_EQ(breeder_.calls, 1);
}

TEST_F(AdvanceTest, WaitsForUnfinishedGenomes) {
  ASSERT_TRUE(store_->RecordOutcomes({DoneOutcome(genomes_[0].id, 1)}).ok());
  ASSERT_TRUE(store_->MarkRunning({genomes_[1].id}).ok());
  EXPECT_THAT(store_->AdvanceGeneration(population_.id, 0, breeder_.AsBreeder())
                  .value(),
              IsEmpty());
  EXPECT_EQ(breeder_.calls, 0);
  EXPECT_EQ(store_->GetPopulation(population_.id)->generation, 0);
}

TEST_F(AdvanceTest, StopsAtTheTarget) {
  FinishAll();
  ASSERT_TRUE(store_->CancelEvolution(population_.id).ok());
  EXPECT_THAT(store_->AdvanceGeneration(population_.id, 0, breeder_.AsBreeder())
                  .value(),
              IsEmpty());
  EXPECT_EQ(breeder_.calls, 0);
  EXPECT_EQ(GenomeCount(), 4);
}

TEST_F(AdvanceTest, IgnoresAnotherFromGeneration) {
  FinishAll();
  EXPECT_THAT(store_->AdvanceGeneration(population_.id, 1, breeder_.AsBreeder())
                  .value(),
              IsEmpty());
  EXPECT_EQ(breeder_.calls, 0);
}

TEST_F(AdvanceTest, BreederErrorChangesNothing) {
  FinishAll();
  const Store::Breeder failing = [](const PopulationRecord&,
                                    const std::vector<GenomeRecord>&)
      -> absl::StatusOr<std::vector<NewGenome>> {
    return absl::FailedPreconditionError("no picks");
  };
  const absl::Status status =
      store_->AdvanceGeneration(population_.id, 0, failing).status();
  EXPECT_EQ(status, absl::FailedPreconditionError("no picks"));
  EXPECT_EQ(store_->GetPopulation(population_.id)->generation, 0);
  EXPECT_EQ(GenomeCount(), 4);
}

TEST_F(AdvanceTest, DuplicateChildIndexesChangeNothing) {
  FinishAll();
  const Store::Breeder twins = [](const PopulationRecord&,
                                  const std::vector<GenomeRecord>&)
      -> absl::StatusOr<std::vector<NewGenome>> {
    return std::vector<NewGenome>{SampleGenome(0), SampleGenome(0)};
  };
  const absl::Status status =
      store_->AdvanceGeneration(population_.id, 0, twins).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->GetPopulation(population_.id)->generation, 0);
  EXPECT_EQ(GenomeCount(), 4);
}

TEST_F(AdvanceTest, BreederThatWritesGetsAnErrorInsteadOfADeadlock) {
  FinishAll();
  Store* store = store_.get();
  const Store::Breeder writing = [store](const PopulationRecord& p,
                                         const std::vector<GenomeRecord>&)
      -> absl::StatusOr<std::vector<NewGenome>> {
    const absl::Status status = store->CancelEvolution(p.id).status();
    if (!status.ok()) return status;
    return std::vector<NewGenome>();
  };
  const absl::Status status =
      store_->AdvanceGeneration(population_.id, 0, writing).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(status.message(), HasSubstr("Breeder"));
  EXPECT_EQ(store_->GetPopulation(population_.id)->generation, 0);
}

TEST_F(AdvanceTest, MissingPopulationIsNotFound) {
  const absl::Status status =
      store_->AdvanceGeneration(99, 0, breeder_.AsBreeder()).status();
  EXPECT_EQ(status, absl::NotFoundError("population 99 does not exist"));
}

// --- ListAncestors ---------------------------------------------------------

class AncestorsTest : public StoreTest {
 protected:
  // Generation 0: a b c. Then d(a, b), e(b, c); f(d, e), g(e, e); h(f, g).
  void SetUp() override {
    StoreTest::SetUp();
    std::vector<GenomeRecord> g0;
    population_ = Create(3, &g0);
    a_ = g0[0].id;
    b_ = g0[1].id;
    c_ = g0[2].id;
    d_ = Add({a_, b_});
    e_ = Add({b_, c_});
    f_ = Add({d_, e_});
    g_ = Add({e_, e_});
    h_ = Add({f_, g_});
  }
  int64_t Add(std::vector<int64_t> parents) {
    return store_->AddGenomes(population_.id, {SampleGenome(0, parents)})
        ->front()
        .id;
  }
  std::vector<int64_t> Ancestors(int64_t id, int depth) {
    return Ids(store_->ListAncestors(id, depth).value());
  }

  PopulationRecord population_;
  int64_t a_, b_, c_, d_, e_, f_, g_, h_;
};

TEST_F(AncestorsTest, BreadthFirstEachOnce) {
  EXPECT_THAT(Ancestors(h_, 0), IsEmpty());
  EXPECT_THAT(Ancestors(h_, 1), ElementsAre(f_, g_));
  EXPECT_THAT(Ancestors(h_, 2), ElementsAre(f_, g_, d_, e_));
  EXPECT_THAT(Ancestors(h_, 3), ElementsAre(f_, g_, d_, e_, a_, b_, c_));
  EXPECT_THAT(Ancestors(h_, 100), ElementsAre(f_, g_, d_, e_, a_, b_, c_));
  EXPECT_THAT(Ancestors(a_, 5), IsEmpty());
  const std::vector<GenomeRecord> records =
      store_->ListAncestors(g_, 1).value();
  ASSERT_EQ(records.size(), 1u);
  EXPECT_THAT(records[0].parents, ElementsAre(b_, c_));  // full records
}

TEST_F(AncestorsTest, SkipsDeletedParents) {
  std::vector<GenomeRecord> other;
  const PopulationRecord q = Create(1, &other);
  const int64_t child =
      store_->AddGenomes(population_.id, {SampleGenome(0, {other[0].id, d_})})
          ->front()
          .id;
  EXPECT_THAT(Ancestors(child, 1), ElementsAre(other[0].id, d_));
  ASSERT_TRUE(store_->DeletePopulation(q.id).ok());
  EXPECT_THAT(Ancestors(child, 2), ElementsAre(d_, a_, b_));
}

TEST_F(AncestorsTest, Errors) {
  EXPECT_EQ(store_->ListAncestors(12345, 1).status(),
            absl::NotFoundError("genome 12345 does not exist"));
  EXPECT_EQ(store_->ListAncestors(h_, -1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// --- Reopen ----------------------------------------------------------------

TEST_F(StoreTest, ReopenKeepsEverything) {
  std::vector<GenomeRecord> genomes;
  const PopulationRecord p = Create(3, &genomes, /*target=*/5);
  ASSERT_TRUE(store_
                  ->RecordOutcomes({DoneOutcome(genomes[0].id, 0.1),
                                    DoneOutcome(genomes[1].id, 1.0 / 3.0),
                                    FailedOutcome(genomes[2].id, "fell over")})
                  .ok());
  RecordingBreeder breeder;
  const std::vector<GenomeRecord> bred =
      store_->AdvanceGeneration(p.id, 0, breeder.AsBreeder()).value();
  ASSERT_TRUE(store_->MarkRunning({bred[0].id}).ok());
  const PopulationRecord before = store_->GetPopulation(p.id).value();
  GenomeQuery query;
  query.population_id = p.id;
  const std::vector<GenomeRecord> all = store_->ListGenomes(query).value();
  ASSERT_EQ(all.size(), 6u);

  Reopen();
  const PopulationRecord after = store_->GetPopulation(p.id).value();
  EXPECT_EQ(after.generation, 1);
  EXPECT_EQ(after.target_generation, 5);
  EXPECT_EQ(after.create_time_ms, before.create_time_ms);
  EXPECT_EQ(after.seed, before.seed);
  const std::vector<GenomeRecord> reread = store_->ListGenomes(query).value();
  ASSERT_EQ(reread.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(reread[i].id, all[i].id);
    EXPECT_EQ(reread[i].genes, all[i].genes);
    EXPECT_EQ(reread[i].parents, all[i].parents);
    EXPECT_EQ(reread[i].state, all[i].state);
    EXPECT_EQ(reread[i].fitness, all[i].fitness);
    EXPECT_EQ(reread[i].trace_hash, all[i].trace_hash);
    EXPECT_EQ(reread[i].error, all[i].error);
    EXPECT_EQ(reread[i].create_time_ms, all[i].create_time_ms);
  }
  EXPECT_EQ(reread[2].error, "fell over");
  EXPECT_THAT(reread[3].parents, ElementsAre(genomes[0].id));
  EXPECT_EQ(store_->CountUnfinished().value(), 3);
  EXPECT_THAT(Ids(store_->ListUnfinished().value()),
              ElementsAre(bred[0].id, bred[1].id, bred[2].id));
}

TEST_F(StoreTest, DatabaseSizeIsPositiveAndGrows) {
  const int64_t empty = store_->DatabaseSizeBytes().value();
  EXPECT_GT(empty, 0);
  Create(500);
  EXPECT_GT(store_->DatabaseSizeBytes().value(), empty);
}

}  // namespace
}  // namespace evo::storage::testing

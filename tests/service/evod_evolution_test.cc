// Evolution through a real evod: restarts, kill -9, concurrent clients,
// worker-count independence and whether evolution actually improves walkers.
#include <atomic>
#include <thread>

#include "gmock/gmock.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

TEST_F(EvodTest, ARestartFindsEverythingAsBefore) {
  StartServer(2);
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 10, 11);
  Evolve(client_.get(), p.name(), 2);
  v1::SubmitGenomesRequest submit;
  submit.set_population(p.name());
  v1::GenomeInput* input = submit.add_genomes();
  for (int i = 0; i < 17; ++i) input->add_genes(i == 3 ? 0.1 : 1.0 / 3.0);
  ASSERT_TRUE(client_->SubmitGenomes(submit).ok());
  WaitIdle(client_.get(), p.name());
  const std::vector<v1::Genome> before = AllGenomes(client_.get(), p.name());
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(population_before, client_->GetPopulation(get));

  EXPECT_EQ(server_->Stop(), 0) << "SIGTERM must shut down cleanly";
  StartServer(1);
  ASSERT_OK_AND_ASSIGN(population_after, client_->GetPopulation(get));
  EXPECT_EQ(population_after.SerializeAsString(),
            population_before.SerializeAsString());
  const std::vector<v1::Genome> after = AllGenomes(client_.get(), p.name());
  ASSERT_EQ(after.size(), before.size());
  for (size_t i = 0; i < before.size(); ++i) {
    EXPECT_EQ(after[i].SerializeAsString(), before[i].SerializeAsString()) << i;
  }
  EXPECT_EQ(after.back().genes(0), 1.0 / 3.0);  // bit-exact
}

// 16 clients at once, each submitting and mutating: no errors, exact counts.
TEST_F(EvodTest, SixteenConcurrentClientsLoseNothing) {
  StartServer(2);
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 8, 12);
  WaitIdle(client_.get(), p.name());
  const std::vector<v1::Genome> seeds = AllGenomes(client_.get(), p.name());
  constexpr int kClients = 16, kRounds = 5;
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      std::unique_ptr<client::EvoClient> mine = Connect(server_->address());
      for (int r = 0; r < kRounds; ++r) {
        v1::SubmitGenomesRequest submit;
        submit.set_population(p.name());
        v1::GenomeInput* input = submit.add_genomes();
        for (int i = 0; i < 17; ++i)
          input->add_genes((c * kRounds + r + i) % 10 / 10.0);
        if (!mine->SubmitGenomes(submit).ok()) ++errors;
        v1::MutateRequest mutate;
        mutate.set_parent(seeds[static_cast<size_t>((c + r) % 8)].name());
        mutate.set_count(2);
        absl::StatusOr<v1::MutateResponse> children = mine->Mutate(mutate);
        if (!children.ok() || children->children_size() != 2) ++errors;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(errors.load(), 0);
  WaitIdle(client_.get(), p.name());
  const std::vector<v1::Genome> all = AllGenomes(client_.get(), p.name());
  EXPECT_EQ(all.size(), 8u + kClients * kRounds * 3);
  std::set<int> indexes;
  for (const v1::Genome& g : all) {
    EXPECT_EQ(g.state(), v1::DONE) << g.name();
    indexes.insert(g.index());
  }
  EXPECT_EQ(indexes.size(), all.size())
      << "indexes within a generation are unique";
}

// The same seed and settings give the same lineage and fitnesses on 1 or 2
// workers.
TEST_F(EvodTest, WorkerCountDoesNotChangeTheLineage) {
  std::map<Position, Member> lineages[2];
  for (int workers : {1, 2}) {
    db_ = dir_ + "/workers" + std::to_string(workers) + ".db";
    StartServer(workers);
    // A second population evolving alongside interleaves genome ids
    // differently.
    const v1::Population other =
        CreatePopulation(client_.get(), "morph2d", 6, 99);
    const v1::Population p =
        CreatePopulation(client_.get(), "walker2d", 16, 2024);
    v1::EvolveRequest side;
    side.set_population(other.name());
    side.set_generations(workers * 2);
    side.set_detach(true);
    ASSERT_TRUE(client_->Evolve(side, [](const auto&) { return true; }).ok());
    Evolve(client_.get(), p.name(), 4);
    lineages[workers - 1] = Lineage(AllGenomes(client_.get(), p.name()));
    server_->Stop();
  }
  ASSERT_EQ(lineages[0].size(), 16u * 5);
  EXPECT_TRUE(lineages[0] == lineages[1]);
}

// kill -9 in the middle of a run: the server resumes by itself and ends with
// exactly the lineage of an uninterrupted run.
TEST_F(EvodTest, AKilledRunResumesToTheSameLineage) {
  db_ = dir_ + "/straight.db";
  StartServer(2);
  const v1::Population straight =
      CreatePopulation(client_.get(), "walker2d", 20, 77);
  Evolve(client_.get(), straight.name(), 6);
  const auto expected = Lineage(AllGenomes(client_.get(), straight.name()));
  server_->Stop();

  db_ = dir_ + "/killed.db";
  StartServer(2);
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 20, 77);
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(6);
  // Stop watching (and kill the server) once generation 3 exists.
  ASSERT_TRUE(client_
                  ->Evolve(evolve,
                           [](const v1::EvolutionProgress& progress) {
                             return progress.generation() < 3;
                           })
                  .ok());
  server_->Kill();
  StartServer(1);
  const v1::EvolutionProgress last = WaitIdle(client_.get(), p.name());
  EXPECT_EQ(last.generation(), 6);
  EXPECT_TRUE(Lineage(AllGenomes(client_.get(), p.name())) == expected);
}

// A run belongs to the server: the client that started it may go away, another
// client may watch it, and it ends at its target all the same.
TEST_F(EvodTest, ARunGoesOnWithoutItsClientAndOthersCanWatch) {
  StartServer(2);
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 20, 31);
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(8);
  {
    std::unique_ptr<client::EvoClient> starter = Connect(server_->address());
    ASSERT_TRUE(starter
                    ->Evolve(evolve,
                             [](const v1::EvolutionProgress& progress) {
                               return progress.generation() <
                                      1;  // then hang up
                             })
                    .ok());
  }  // the starter's channel is gone
  std::unique_ptr<client::EvoClient> watcher = Connect(server_->address());
  const v1::EvolutionProgress last = WaitIdle(watcher.get(), p.name());
  EXPECT_EQ(last.generation(), 8);
  EXPECT_EQ(last.evaluated(), 20);
}

// Populations take turns on the workers: a small population created behind a
// huge one is evaluated long before the huge one's first generation is.
TEST_F(EvodTest, AHugePopulationDoesNotStarveASmallOne) {
  StartServer(2);
  const v1::Population huge =
      CreatePopulation(client_.get(), "walker2d", 20000, 41);
  const v1::Population small =
      CreatePopulation(client_.get(), "walker2d", 16, 42);
  WaitIdle(client_.get(), small.name());
  v1::GetPopulationRequest get;
  get.set_name(huge.name());
  ASSERT_OK_AND_ASSIGN(still, client_->GetPopulation(get));
  RecordProperty("huge_evaluated_when_small_done",
                 std::to_string(still.latest().evaluated()));
  EXPECT_LT(still.latest().evaluated(), 20000 / 2)
      << "the small population waited for most of the huge one";
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  EXPECT_GT(status.queue_depth(), 0);
  v1::DeletePopulationRequest del;
  del.set_name(huge.name());
  EXPECT_TRUE(client_->DeletePopulation(del).ok());
  ASSERT_OK_AND_ASSIGN(after, client_->GetServerStatus());
  EXPECT_LT(after.queue_depth(), 200) << "deleting drops the queued work";
}

// 30 generations of 60 walkers from a fixed seed at least double the best
// displacement of generation 0. (Seed 2: 4.35 m -> 22.8 m. Measured over seeds
// 2-13 the ratio was 2.2 to 7.6; seed 1 is no good for this test, its
// generation 0 already holds a lucky 24.9 m hopper.)
TEST_F(EvodTest, ThirtyGenerationsDoubleTheBestWalker) {
  StartServer(2);
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 60, 2);
  WaitIdle(client_.get(), p.name());
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(start, client_->GetPopulation(get));
  const double first_best = start.latest().best_fitness();
  const v1::EvolutionProgress last = Evolve(client_.get(), p.name(), 30);
  EXPECT_EQ(last.generation(), 30);
  RecordProperty("generation0_best_m", std::to_string(first_best));
  RecordProperty("generation30_best_m", std::to_string(last.best_fitness()));
  std::printf("best displacement: generation 0 %.3f m, generation 30 %.3f m\n",
              first_best, last.best_fitness());
  EXPECT_GT(first_best, 0);
  EXPECT_GE(last.best_fitness(), 2 * first_best);
}

}  // namespace
}  // namespace evo::testing

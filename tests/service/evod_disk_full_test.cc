// A full disk, for real: evod's database on a small tmpfs the test mounts and
// then fills. Requests get RESOURCE_EXHAUSTED "disk full" (no SQL); a run
// under way stalls without losing an evaluation and resumes by itself once
// space returns, with the lineage a run on a roomy disk has.
//
// Mounting needs root (or CAP_SYS_ADMIN). Where the test cannot mount, it is
// reported as SKIPPED with the reason, never as passed.
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr int kSize = 300;
constexpr int kGenerations = 6;
constexpr uint64_t kSeed = 77;

class EvodDiskFullTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    small_ = dir_ + "/small";
    ASSERT_EQ(RunCommand({"/bin/mkdir", "-p", small_}).exit_code, 0);
    const CommandResult mounted =
        RunCommand({"/bin/mount", "-t", "tmpfs", "-o", "size=6m,mode=0700",
                    "evo-test", small_});
    if (mounted.exit_code != 0) {
      GTEST_SKIP() << "cannot mount a tmpfs for the disk-full test (needs root "
                      "or CAP_SYS_ADMIN): "
                   << mounted.err;
    }
    mounted_ = true;
  }

  void TearDown() override {
    client_.reset();
    server_.reset();  // stops evod before its disk goes
    if (mounted_) RunCommand({"/bin/umount", "-l", small_});
  }

  // Writes a file until the disk is full; returns its path.
  std::string FillDisk() {
    const std::string filler = small_ + "/filler";
    const int fd = open(filler.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    EXPECT_GE(fd, 0);
    const std::string chunk(64 << 10, 'x');
    for (int i = 0; i < 1000; ++i) {  // bounded: 64 MB > the tmpfs
      if (write(fd, chunk.data(), chunk.size()) <= 0) break;
    }
    for (int i = 0; i < 1000; ++i) {  // the last partial block
      if (write(fd, chunk.data(), 1) <= 0) break;
    }
    close(fd);
    return filler;
  }

  // A slow population (60 s of motion, six times the default), so that its
  // run is still under way when the disk fills.
  v1::Population CreateSlow(client::EvoClient* c) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(kSize);
    request.set_seed(kSeed);
    request.mutable_settings()->set_duration_s(60);
    absl::StatusOr<v1::Population> p = c->CreatePopulation(request);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : v1::Population();
  }

  void EvolveDetached(client::EvoClient* c, const std::string& population) {
    v1::EvolveRequest request;
    request.set_population(population);
    request.set_generations(kGenerations);
    request.set_detach(true);
    ASSERT_TRUE(
        c->Evolve(request, [](const v1::EvolutionProgress&) { return true; })
            .ok());
  }

  int64_t Generation(client::EvoClient* c, const std::string& population) {
    v1::GetPopulationRequest get;
    get.set_name(population);
    absl::StatusOr<v1::Population> p = c->GetPopulation(get);
    return p.ok() ? p->generation() : -1;
  }

  // Every generation's best fitness and best genome's genes.
  std::vector<std::string> Lineage(client::EvoClient* c,
                                   const std::string& population) {
    std::vector<std::string> lineage;
    v1::ListGenerationStatsRequest request;
    request.set_population(population);
    absl::StatusOr<v1::ListGenerationStatsResponse> stats =
        c->ListGenerationStats(request);
    EXPECT_TRUE(stats.ok()) << stats.status();
    if (!stats.ok()) return lineage;
    for (const v1::GenerationStats& g : stats->generations()) {
      v1::GetGenomeRequest get;
      get.set_name(g.best_genome());
      absl::StatusOr<v1::Genome> best = c->GetGenome(get);
      EXPECT_TRUE(best.ok()) << best.status();
      if (best.ok()) best->clear_create_time();
      lineage.push_back(absl::StrCat(g.generation(), " ", g.best_fitness(), " ",
                                     g.evaluated(), " ",
                                     best.ok() ? best->DebugString() : ""));
    }
    return lineage;
  }

  std::string small_;
  bool mounted_ = false;
};

TEST_F(EvodDiskFullTest, ARunStallsWithoutLossAndResumesWhenSpaceReturns) {
  db_ = small_ + "/evo.db";
  StartServer(2);
  const v1::Population p = CreateSlow(client_.get());
  EvolveDetached(client_.get(), p.name());
  const std::string filler = FillDisk();

  // A request that needs room: RESOURCE_EXHAUSTED, no SQL, nothing made.
  v1::CreatePopulationRequest big;
  big.set_species("walker2d");
  big.set_size(5000);
  const absl::Status refused = client_->CreatePopulation(big).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted) << refused;
  EXPECT_THAT(refused.message(), HasSubstr("disk full"));
  EXPECT_THAT(refused.message(), Not(HasSubstr("INSERT")));
  EXPECT_THAT(refused.message(), Not(HasSubstr("sqlite")));

  // The run cannot finish on a full disk (bounded look: 4 s, while the
  // whole run takes under 3 s with space).
  std::this_thread::sleep_for(std::chrono::seconds(4));
  EXPECT_LT(Generation(client_.get(), p.name()), kGenerations)
      << "the disk never filled up for the run";

  // Space returns: the run goes on by itself, with no restart.
  ASSERT_EQ(unlink(filler.c_str()), 0);
  const v1::EvolutionProgress done = WaitIdle(client_.get(), p.name());
  EXPECT_EQ(done.generation(), kGenerations);
  EXPECT_EQ(done.evaluated(), kSize);
  const std::vector<std::string> stalled = Lineage(client_.get(), p.name());
  ASSERT_EQ(stalled.size(), static_cast<size_t>(kGenerations + 1));
  v1::ListPopulationsRequest list;
  EXPECT_EQ(client_->ListPopulations(list)->populations_size(), 1);

  // The same seed on a roomy disk breeds the same lineage.
  client_.reset();
  server_.reset();
  db_ = dir_ + "/roomy.db";
  StartServer(2);
  const v1::Population q = CreateSlow(client_.get());
  EvolveDetached(client_.get(), q.name());
  WaitIdle(client_.get(), q.name());
  const std::vector<std::string> roomy = Lineage(client_.get(), q.name());
  ASSERT_EQ(roomy.size(), stalled.size());
  for (size_t g = 0; g < roomy.size(); ++g) {
    // Genome names differ in nothing: both databases number from 1.
    EXPECT_EQ(roomy[g], stalled[g]) << "generation " << g;
  }
}

}  // namespace
}  // namespace evo::testing

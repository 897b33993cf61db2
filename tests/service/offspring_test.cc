// The genomes requests make (offspring.h): what each child is made of, its
// origin, parents and seed, and that the same arguments make the same genomes.
#include "server/service/offspring.h"

#include <vector>

#include "gtest/gtest.h"

namespace evo::service {
namespace {

storage::GenomeRecord Genome(int64_t id, double gene, int count = 17) {
  storage::GenomeRecord g;
  g.id = id;
  g.genes.assign(static_cast<size_t>(count), gene);
  return g;
}

evolution::BreedingSettings Breeding() {
  evolution::BreedingSettings b;
  b.mutation_rate = 0.5;
  b.mutation_sigma = 0.1;
  return b;
}

void ExpectGenesInRange(const std::vector<storage::NewGenome>& genomes) {
  for (const storage::NewGenome& g : genomes) {
    for (double x : g.genes) {
      EXPECT_GE(x, 0.0);
      EXPECT_LE(x, 1.0);
    }
  }
}

TEST(OffspringTest, RandomMembersAreIndexedAndReproducible) {
  const auto a = RandomMembers(17, 5, 42);
  ASSERT_EQ(a.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(a[static_cast<size_t>(i)].index, i);
    EXPECT_EQ(a[static_cast<size_t>(i)].genes.size(), 17u);
    EXPECT_TRUE(a[static_cast<size_t>(i)].parents.empty());
  }
  EXPECT_NE(a[0].genes, a[1].genes);
  const auto b = RandomMembers(17, 5, 42);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].genes, b[i].genes);
  EXPECT_NE(RandomMembers(17, 5, 43)[0].genes, a[0].genes);
  ExpectGenesInRange(a);
}

TEST(OffspringTest, ABranchStartsWithItsSourceThenMutantsOfIt) {
  const storage::GenomeRecord source = Genome(7, 0.5);
  const auto members = BranchMembers(source, Breeding(), 4, 9, "bob");
  ASSERT_EQ(members.size(), 4u);
  EXPECT_EQ(members[0].genes, source.genes);
  EXPECT_EQ(members[0].origin, evolution::Origin::kElite);
  for (size_t i = 0; i < members.size(); ++i) {
    EXPECT_EQ(members[i].index, static_cast<int>(i));
    EXPECT_EQ(members[i].parents, std::vector<int64_t>{7});
    EXPECT_EQ(members[i].creator, "bob");
    EXPECT_EQ(members[i].seed, evolution::StreamSeed(9, 0, i));
  }
  EXPECT_EQ(members[1].origin, evolution::Origin::kMutation);
  EXPECT_NE(members[1].genes, source.genes);  // rate 0.5 over 17 genes
  ExpectGenesInRange(members);
}

TEST(OffspringTest, MutantsAndCrossoversRecordParentsAndSeeds) {
  const storage::GenomeRecord a = Genome(3, 0.2), b = Genome(4, 0.8);
  const auto mutants = MutantChildren(a, Breeding(), 3, 100, "alice");
  ASSERT_EQ(mutants.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(mutants[i].origin, evolution::Origin::kMutation);
    EXPECT_EQ(mutants[i].parents, std::vector<int64_t>{3});
    EXPECT_EQ(mutants[i].seed, 100 + i);
    EXPECT_EQ(mutants[i].creator, "alice");
  }
  EXPECT_NE(mutants[0].genes, mutants[1].genes);
  const auto crosses = CrossoverChildren(a, b, Breeding(), 2, 200, "alice");
  ASSERT_EQ(crosses.size(), 2u);
  EXPECT_EQ(crosses[0].origin, evolution::Origin::kCrossover);
  EXPECT_EQ(crosses[0].parents, (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(crosses[1].seed, 201u);
  // Every gene comes from one parent (then maybe mutated by at most a few
  // sigmas): some near 0.2 and some near 0.8.
  int near_a = 0, near_b = 0;
  for (double x : crosses[0].genes) {
    near_a += x < 0.5;
    near_b += x >= 0.5;
  }
  EXPECT_GT(near_a, 0);
  EXPECT_GT(near_b, 0);
  ExpectGenesInRange(mutants);
  ExpectGenesInRange(crosses);
  EXPECT_EQ(MutantChildren(a, Breeding(), 3, 100, "alice")[2].genes,
            mutants[2].genes);
}

}  // namespace
}  // namespace evo::service

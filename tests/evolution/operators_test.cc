// RandomGenes, Mutate, Crossover, RandomGeneration and origin names.
#include <algorithm>
#include <cstdint>
#include <set>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/evolution/breeding.h"

namespace evo::evolution {
namespace {

using ::testing::HasSubstr;

std::vector<double> Ramp(int n, double lo, double hi) {
  std::vector<double> genes;
  for (int i = 0; i < n; ++i) genes.push_back(lo + (hi - lo) * i / (n - 1));
  return genes;
}

TEST(RandomGenesTest, UniformDrawsInOrder) {
  RandomStream a(8), b(8);
  const std::vector<double> genes = RandomGenes(17, &a);
  ASSERT_EQ(genes.size(), 17u);
  for (double g : genes) EXPECT_EQ(g, b.Uniform());
  EXPECT_EQ(a.NextU64(), b.NextU64());
  EXPECT_TRUE(RandomGenes(0, &a).empty());
  EXPECT_TRUE(RandomGenes(-3, &a).empty());
}

TEST(MutateTest, RateZeroChangesNothing) {
  RandomStream r(1);
  std::vector<double> genes = Ramp(52, 0, 1);
  const std::vector<double> before = genes;
  for (int k = 0; k < 100; ++k) Mutate(0.0, 1.0, &r, &genes);
  EXPECT_EQ(genes, before);
}

TEST(MutateTest, RateOneChangesEveryGene) {
  for (uint64_t seed = 0; seed < 50; ++seed) {
    RandomStream r(seed);
    std::vector<double> genes = Ramp(52, 0.2, 0.8);
    const std::vector<double> before = genes;
    Mutate(1.0, 0.05, &r, &genes);
    for (size_t j = 0; j < genes.size(); ++j) {
      EXPECT_NE(genes[j], before[j]) << "seed " << seed << " gene " << j;
    }
  }
}

TEST(MutateTest, SigmaZeroChangesNothingButStillDraws) {
  RandomStream r(4), shadow(4);
  std::vector<double> genes = Ramp(10, 0, 1);
  const std::vector<double> before = genes;
  Mutate(1.0, 0.0, &r, &genes);
  EXPECT_EQ(genes, before);
  for (int j = 0; j < 10; ++j) {
    shadow.Uniform();
    shadow.Gaussian();
  }
  EXPECT_EQ(r.NextU64(), shadow.NextU64());
}

TEST(MutateTest, OutputStaysInTheUnitInterval) {
  RandomStream r(9);
  std::vector<double> genes = Ramp(52, 0, 1);
  int at_bounds = 0;
  for (int round = 0; round < 200; ++round) {
    Mutate(0.5, 1.0, &r, &genes);
    for (double g : genes) {
      ASSERT_GE(g, 0.0);
      ASSERT_LE(g, 1.0);
      if (g == 0.0 || g == 1.0) ++at_bounds;
    }
  }
  EXPECT_GT(at_bounds, 0);  // sigma 1 pushes genes past the bounds: clamped
}

// Per gene: Uniform() < rate is the coin; a Gaussian only on a hit.
TEST(MutateTest, FollowsTheDocumentedDrawOrder) {
  constexpr double kRate = 0.3, kSigma = 0.1;
  RandomStream r(21), shadow(21);
  std::vector<double> genes = Ramp(40, 0.1, 0.9);
  std::vector<double> expected = genes;
  Mutate(kRate, kSigma, &r, &genes);
  int hits = 0;
  for (double& g : expected) {
    if (shadow.Uniform() < kRate) {
      ++hits;
      g = std::clamp(g + kSigma * shadow.Gaussian(), 0.0, 1.0);
    }
  }
  EXPECT_EQ(genes, expected);
  EXPECT_GT(hits, 0);
  EXPECT_LT(hits, 40);
}

TEST(MutateTest, HitRateMatchesTheRate) {
  RandomStream r(13);
  constexpr int kGenes = 100000;
  std::vector<double> genes(kGenes, 0.5);
  Mutate(0.1, 0.1, &r, &genes);
  int changed = 0;
  for (double g : genes) changed += g != 0.5;
  // sd = sqrt(1e5 * 0.1 * 0.9) ~ 95.
  EXPECT_NEAR(changed, 10000, 400);
}

TEST(CrossoverTest, UniformTakesEachGeneFromOneParent) {
  const std::vector<double> a(64, 0.25), b(64, 0.75);
  int from_a = 0;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    RandomStream r(seed), shadow(seed);
    const std::vector<double> child =
        Crossover(a, b, CrossoverMode::kUniform, &r);
    ASSERT_EQ(child.size(), a.size());
    for (size_t j = 0; j < child.size(); ++j) {
      const bool expect_a = shadow.Uniform() < 0.5;
      EXPECT_EQ(child[j], expect_a ? a[j] : b[j]);
      from_a += child[j] == a[j];
    }
    EXPECT_EQ(r.NextU64(), shadow.NextU64());
  }
  EXPECT_NEAR(from_a, 3200, 200);  // sd 40
}

TEST(CrossoverTest, OnePointIsAPrefixOfAAndASuffixOfB) {
  const std::vector<double> a = Ramp(17, 0.0, 0.4), b = Ramp(17, 0.6, 1.0);
  std::set<size_t> cuts;
  for (uint64_t seed = 0; seed < 500; ++seed) {
    RandomStream r(seed), shadow(seed);
    const std::vector<double> child =
        Crossover(a, b, CrossoverMode::kOnePoint, &r);
    ASSERT_EQ(child.size(), a.size());
    size_t cut = 0;
    while (cut < child.size() && child[cut] == a[cut]) ++cut;
    for (size_t j = cut; j < child.size(); ++j) ASSERT_EQ(child[j], b[j]);
    EXPECT_EQ(cut, shadow.Below(a.size() + 1));
    cuts.insert(cut);
  }
  EXPECT_EQ(cuts.size(), 18u);  // every cut 0..17 occurs, both ends included
}

TEST(CrossoverTest, IdenticalParentsGiveTheParent) {
  const std::vector<double> a = Ramp(9, 0.1, 0.9);
  RandomStream r(2);
  EXPECT_EQ(Crossover(a, a, CrossoverMode::kUniform, &r), a);
  EXPECT_EQ(Crossover(a, a, CrossoverMode::kOnePoint, &r), a);
  EXPECT_TRUE(Crossover({}, {}, CrossoverMode::kOnePoint, &r).empty());
}

TEST(RandomGenerationTest, ReproducibleAndDistinctPerIndex) {
  const std::vector<Offspring> first = RandomGeneration(17, 30, 4242);
  const std::vector<Offspring> again = RandomGeneration(17, 30, 4242);
  ASSERT_EQ(first.size(), 30u);
  std::set<std::vector<double>> distinct;
  for (int i = 0; i < 30; ++i) {
    const Offspring& child = first[i];
    EXPECT_EQ(child.genes, again[i].genes);
    EXPECT_EQ(child.origin, Origin::kRandom);
    EXPECT_TRUE(child.parents.empty());
    EXPECT_EQ(child.seed, StreamSeed(4242, 0, i));
    RandomStream r(child.seed);
    EXPECT_EQ(child.genes, RandomGenes(17, &r));
    for (double g : child.genes) {
      EXPECT_GE(g, 0.0);
      EXPECT_LT(g, 1.0);
    }
    distinct.insert(child.genes);
  }
  EXPECT_EQ(distinct.size(), 30u);
  // A larger generation starts with the same children; another seed differs.
  const std::vector<Offspring> larger = RandomGeneration(17, 40, 4242);
  for (int i = 0; i < 30; ++i) EXPECT_EQ(larger[i].genes, first[i].genes);
  EXPECT_NE(RandomGeneration(17, 1, 4243)[0].genes, first[0].genes);
  EXPECT_TRUE(RandomGeneration(17, 0, 1).empty());
}

TEST(OriginTest, NamesRoundTrip) {
  const Origin all[] = {Origin::kRandom,   Origin::kSubmitted,
                        Origin::kMutation, Origin::kCrossover,
                        Origin::kElite,    Origin::kUser,
                        Origin::kTransplant};
  const char* names[] = {"random",    "submitted", "mutation", "crossover",
                         "elite",     "user",      "transplant"};
  for (int k = 0; k < 7; ++k) {
    EXPECT_EQ(OriginName(all[k]), names[k]);
    const absl::StatusOr<Origin> parsed = OriginFromName(names[k]);
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, all[k]);
  }
  EXPECT_EQ(OriginName(static_cast<Origin>(17)), "unknown");
  const absl::StatusOr<Origin> bad = OriginFromName("Elite");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("Elite"));
}

}  // namespace
}  // namespace evo::evolution

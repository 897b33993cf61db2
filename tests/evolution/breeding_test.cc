// ValidateBreedingSettings, SelectionScores and BreedGeneration.
#include "server/evolution/breeding.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::evolution {
namespace {

using ::testing::HasSubstr;

constexpr uint64_t kSeed = 0x5eed;

// n candidates with ids 100, 101, ...; candidate k has fitness k (so id order
// is fitness order) and `genes` genes, all equal to (k + 0.5) / n so that a
// child's genes tell which parent each came from.
std::vector<Candidate> Ladder(int n, int genes = 8) {
  std::vector<Candidate> candidates;
  for (int k = 0; k < n; ++k) {
    Candidate c;
    c.id = 100 + k;
    c.fitness = k;
    c.genes.assign(genes, (k + 0.5) / n);
    candidates.push_back(c);
  }
  return candidates;
}

std::vector<Offspring> Breed(const std::vector<Candidate>& candidates, int size,
                             const BreedingSettings& settings,
                             uint64_t seed = kSeed, int64_t generation = 1) {
  absl::StatusOr<std::vector<Offspring>> children =
      BreedGeneration(candidates, size, settings, seed, generation);
  EXPECT_TRUE(children.ok()) << children.status();
  return children.ok() ? *children : std::vector<Offspring>();
}

void ExpectSameOffspring(const Offspring& a, const Offspring& b) {
  ASSERT_EQ(a.genes.size(), b.genes.size());
  EXPECT_EQ(std::memcmp(a.genes.data(), b.genes.data(),
                        a.genes.size() * sizeof(double)),
            0);
  EXPECT_EQ(a.origin, b.origin);
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.seed, b.seed);
}

// FNV-1a 64 over the bytes of every child's genes, parents, origin and seed.
uint64_t Hash(const std::vector<Offspring>& children) {
  uint64_t h = 0xcbf29ce484222325ULL;
  auto add = [&h](const void* data, size_t size) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t k = 0; k < size; ++k) h = (h ^ p[k]) * 0x100000001b3ULL;
  };
  for (const Offspring& c : children) {
    add(c.genes.data(), c.genes.size() * sizeof(double));
    add(c.parents.data(), c.parents.size() * sizeof(int64_t));
    const int origin = static_cast<int>(c.origin);
    add(&origin, sizeof(origin));
    add(&c.seed, sizeof(c.seed));
  }
  return h;
}

void ExpectRejected(const absl::Status& status, const std::string& text) {
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << text;
  EXPECT_THAT(std::string(status.message()), HasSubstr(text));
}

TEST(SelectionScoresTest, FitnessPlusWeightedPointsTimesStddev) {
  std::vector<Candidate> c = Ladder(4);
  for (int k = 0; k < 4; ++k) c[k].fitness = k + 1;  // 1 2 3 4
  c[0].points = 2;
  c[3].points = -1;
  const double s = std::sqrt(1.25);  // population sd of 1, 2, 3, 4
  const std::vector<double> scores = SelectionScores(c, 0.5);
  ASSERT_EQ(scores.size(), 4u);
  EXPECT_EQ(scores[0], 1 + (0.5 * 2) * s);
  EXPECT_EQ(scores[1], 2.0);
  EXPECT_EQ(scores[2], 3.0);
  EXPECT_EQ(scores[3], 4 + (0.5 * -1) * s);
  EXPECT_EQ(SelectionScores(c, 0), (std::vector<double>{1, 2, 3, 4}));
  // One candidate: s = 0, points change nothing.
  std::vector<Candidate> one = Ladder(1);
  one[0].fitness = 7;
  one[0].points = 50;
  EXPECT_EQ(SelectionScores(one, 100), std::vector<double>{7.0});
  EXPECT_TRUE(SelectionScores({}, 1).empty());
}

TEST(BreedGenerationTest, DeterministicAndSeededPerIndex) {
  const std::vector<Candidate> c = Ladder(20, 17);
  for (ReproductionMode mode :
       {ReproductionMode::kSexual, ReproductionMode::kAsexual}) {
    BreedingSettings s;
    s.reproduction = mode;
    const std::vector<Offspring> a = Breed(c, 20, s);
    const std::vector<Offspring> b = Breed(c, 20, s);
    ASSERT_EQ(a.size(), 20u);
    for (size_t i = 0; i < a.size(); ++i) {
      ExpectSameOffspring(a[i], b[i]);
      EXPECT_EQ(a[i].seed, StreamSeed(kSeed, 1, i));
    }
    EXPECT_NE(Hash(Breed(c, 20, s, kSeed + 1)), Hash(a));
    EXPECT_NE(Hash(Breed(c, 20, s, kSeed, 2)), Hash(a));
  }
}

// Pins the whole lineage scheme (streams, selection, crossover, mutation): a
// change is a deliberate, lineage-breaking change.
TEST(BreedGenerationTest, GoldenHashes) {
  std::vector<Candidate> c = Ladder(12, 17);
  for (int k = 0; k < 12; ++k) c[k].points = (k % 3) - 1;
  BreedingSettings s;
  s.vote_weight = 1.5;
  EXPECT_EQ(Hash(Breed(c, 16, s)), 0xd258b4a78576f79dULL);
  s.reproduction = ReproductionMode::kAsexual;
  s.selection = SelectionMode::kFitnessProportional;
  s.mutation_rate = 0.4;
  EXPECT_EQ(Hash(Breed(c, 16, s)), 0x43d054fdb620df0dULL);
  s.reproduction = ReproductionMode::kSexual;
  s.crossover = CrossoverMode::kOnePoint;
  EXPECT_EQ(Hash(Breed(c, 16, s)), 0x3a30a550d7f120a6ULL);
  EXPECT_EQ(Hash(RandomGeneration(17, 16, kSeed)), 0x3cdac9062d7ea911ULL);
}

TEST(BreedGenerationTest, ElitesAreTheBestWithTiesToTheLowerId) {
  std::vector<Candidate> c = Ladder(10);
  c[3].fitness = 9;  // ties candidate 9 (id 109); id 103 is lower
  c[5].fitness = -4;
  BreedingSettings s;
  s.elitism = 3;
  const std::vector<Offspring> children = Breed(c, 10, s);
  const int64_t expected_ids[] = {103, 109, 108};
  const int expected_index[] = {3, 9, 8};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(children[i].origin, Origin::kElite);
    EXPECT_EQ(children[i].parents, std::vector<int64_t>{expected_ids[i]});
    EXPECT_EQ(children[i].genes, c[expected_index[i]].genes);
  }
  for (int i = 3; i < 10; ++i) EXPECT_NE(children[i].origin, Origin::kElite);
  // Elitism beyond the candidates: only as many elites as exist.
  s.elitism = 6;
  const std::vector<Offspring> few = Breed(Ladder(2), 6, s);
  ASSERT_EQ(few.size(), 6u);
  EXPECT_EQ(few[0].parents, std::vector<int64_t>{101});
  EXPECT_EQ(few[1].parents, std::vector<int64_t>{100});
  EXPECT_EQ(few[0].origin, Origin::kElite);
  EXPECT_EQ(few[1].origin, Origin::kElite);
  for (int i = 2; i < 6; ++i) EXPECT_EQ(few[i].origin, Origin::kCrossover);
}

TEST(BreedGenerationTest, OriginsAndParents) {
  const std::vector<Candidate> c = Ladder(8);
  std::map<int64_t, const Candidate*> by_id;
  for (const Candidate& x : c) by_id[x.id] = &x;
  BreedingSettings s;
  s.elitism = 1;
  s.mutation_rate =
      0;  // children are then pure recombinations of their parents
  for (const Offspring& child : Breed(c, 40, s)) {
    if (child.origin == Origin::kElite) continue;
    EXPECT_EQ(child.origin, Origin::kCrossover);
    ASSERT_EQ(child.parents.size(), 2u);
    const Candidate* a = by_id.at(child.parents[0]);
    const Candidate* b = by_id.at(child.parents[1]);
    for (size_t j = 0; j < child.genes.size(); ++j) {
      EXPECT_TRUE(child.genes[j] == a->genes[j] ||
                  child.genes[j] == b->genes[j]);
    }
  }
  s.reproduction = ReproductionMode::kAsexual;
  for (const Offspring& child : Breed(c, 40, s)) {
    if (child.origin == Origin::kElite) continue;
    EXPECT_EQ(child.origin, Origin::kMutation);
    ASSERT_EQ(child.parents.size(), 1u);
    EXPECT_EQ(child.genes, by_id.at(child.parents[0])->genes);
  }
  s.mutation_rate = 1;
  for (const Offspring& child : Breed(c, 40, s)) {
    if (child.origin == Origin::kElite) continue;
    EXPECT_NE(child.genes, by_id.at(child.parents[0])->genes);
    for (double g : child.genes) {
      EXPECT_GE(g, 0.0);
      EXPECT_LE(g, 1.0);
    }
  }
}

// An independent re-implementation of one tournament child, from its stream
// alone.
Offspring ReferenceChild(const std::vector<Candidate>& c,
                         const BreedingSettings& s, uint64_t seed) {
  RandomStream r(seed);
  auto select = [&]() {
    size_t best = r.Below(c.size());
    for (int t = 1; t < s.tournament_size; ++t) {
      const size_t k = r.Below(c.size());
      if (c[k].fitness > c[best].fitness ||
          (c[k].fitness == c[best].fitness && c[k].id < c[best].id)) {
        best = k;
      }
    }
    return best;
  };
  const size_t a = select();
  const size_t b = select();
  Offspring child;
  child.genes = Crossover(c[a].genes, c[b].genes, s.crossover, &r);
  Mutate(s.mutation_rate, s.mutation_sigma, &r, &child.genes);
  child.origin = Origin::kCrossover;
  child.parents = {c[a].id, c[b].id};
  child.seed = seed;
  return child;
}

TEST(BreedGenerationTest, EachChildComesFromItsOwnStreamAlone) {
  std::vector<Candidate> c = Ladder(15, 17);
  RandomStream fill(5);
  for (Candidate& x : c) x.genes = RandomGenes(17, &fill);
  BreedingSettings s;
  s.mutation_rate = 0.3;
  const std::vector<Offspring> children = Breed(c, 30, s, kSeed, 7);
  for (int i = 2; i < 30; ++i) {
    ExpectSameOffspring(children[i],
                        ReferenceChild(c, s, StreamSeed(kSeed, 7, i)));
  }
  // A larger generation keeps the first children bit-identical.
  const std::vector<Offspring> larger = Breed(c, 90, s, kSeed, 7);
  ASSERT_EQ(larger.size(), 90u);
  for (int i = 0; i < 30; ++i) ExpectSameOffspring(children[i], larger[i]);
}

// Mean parent rank over many children, as a fraction of the candidate count.
double MeanParentRank(const BreedingSettings& s, int n, int children) {
  double sum = 0;
  int parents = 0;
  for (const Offspring& child : Breed(Ladder(n), children, s)) {
    for (int64_t id : child.parents) {
      sum += static_cast<double>(id - 100) / (n - 1);
      ++parents;
    }
  }
  return sum / parents;
}

TEST(BreedGenerationTest, TournamentPrefersFitterParents) {
  BreedingSettings s;
  s.elitism = 0;
  s.reproduction = ReproductionMode::kAsexual;
  s.tournament_size = 1;  // no pressure: mean rank 1/2
  EXPECT_NEAR(MeanParentRank(s, 101, 20000), 0.5, 0.01);
  s.tournament_size = 3;  // the best of 3: mean rank ~3/4
  EXPECT_NEAR(MeanParentRank(s, 101, 20000), 0.75, 0.01);
  s.tournament_size = 8;  // ~8/9
  EXPECT_NEAR(MeanParentRank(s, 101, 20000), 8.0 / 9.0, 0.01);
}

TEST(BreedGenerationTest, FitnessProportionalSelection) {
  BreedingSettings s;
  s.elitism = 0;
  s.reproduction = ReproductionMode::kAsexual;
  s.selection = SelectionMode::kFitnessProportional;
  // Weights k - 0 for ranks k = 0..100: mean rank sum k^2 / sum k / 100 =
  // 201/300.
  EXPECT_NEAR(MeanParentRank(s, 101, 20000), 201.0 / 300.0, 0.01);
  // The least fit has weight 0 and is never chosen; the best about twice as
  // often as the middle one.
  std::map<int64_t, int> count;
  for (const Offspring& child : Breed(Ladder(3), 30000, s)) {
    ++count[child.parents[0]];
  }
  EXPECT_EQ(count[100], 0);
  EXPECT_NEAR(count[102] / 30000.0, 2.0 / 3.0, 0.015);
  // All equal: uniform.
  std::vector<Candidate> flat = Ladder(4);
  for (Candidate& x : flat) x.fitness = 3;
  count.clear();
  for (const Offspring& child : Breed(flat, 40000, s)) {
    ++count[child.parents[0]];
  }
  for (int64_t id = 100; id < 104; ++id) EXPECT_NEAR(count[id], 10000, 400);
}

TEST(BreedGenerationTest, PicksOnlyBreedsFromThePicks) {
  std::vector<Candidate> c = Ladder(10);
  c[2].picked = true;
  c[6].picked = true;
  BreedingSettings s;
  s.picks_only = true;
  s.elitism = 3;  // only two picks: two elites
  const std::vector<Offspring> children = Breed(c, 50, s);
  EXPECT_EQ(children[0].parents, std::vector<int64_t>{106});
  EXPECT_EQ(children[1].parents, std::vector<int64_t>{102});
  EXPECT_EQ(children[0].origin, Origin::kElite);
  EXPECT_EQ(children[1].origin, Origin::kElite);
  std::set<int64_t> parents;
  for (size_t i = 2; i < children.size(); ++i) {
    EXPECT_EQ(children[i].origin, Origin::kCrossover);
    parents.insert(children[i].parents.begin(), children[i].parents.end());
  }
  EXPECT_EQ(parents, (std::set<int64_t>{102, 106}));
  // Without picks_only the picks mean nothing.
  s.picks_only = false;
  const std::vector<Offspring> free = Breed(c, 50, s);
  EXPECT_EQ(free[0].parents, std::vector<int64_t>{109});
  parents.clear();
  for (const Offspring& child : free) {
    parents.insert(child.parents.begin(), child.parents.end());
  }
  EXPECT_GT(parents.size(), 2u);
  // picks_only and nothing picked.
  s.picks_only = true;
  const absl::StatusOr<std::vector<Offspring>> none =
      BreedGeneration(Ladder(10), 10, s, kSeed, 1);
  EXPECT_EQ(none.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(none.status().message()),
              HasSubstr("no genome is picked"));
}

TEST(BreedGenerationTest, VotePointsShiftSelection) {
  std::vector<Candidate> c = Ladder(10);
  c[1].points = 10;  // fitness 1; sd of 0..9 is ~2.87
  BreedingSettings s;
  s.elitism = 1;
  EXPECT_EQ(Breed(c, 10, s)[0].parents, std::vector<int64_t>{109});
  s.vote_weight = 1;
  EXPECT_EQ(Breed(c, 10, s)[0].parents, std::vector<int64_t>{101});
  // A penalty pushes the fittest below the others.
  c[1].points = 0;
  c[9].points = -1;
  EXPECT_EQ(Breed(c, 10, s)[0].parents, std::vector<int64_t>{108});
  // Selection follows: a rewarded candidate is chosen far more often.
  c = Ladder(10);
  c[0].points = 20;
  s.elitism = 0;
  s.reproduction = ReproductionMode::kAsexual;
  int rewarded = 0;
  for (const Offspring& child : Breed(c, 2000, s)) {
    rewarded += child.parents[0] == 100;
  }
  EXPECT_GT(rewarded,
            2000 * 0.22);  // in a tournament of 3 of 10: 1 - 0.9^3 = 0.271
  s.vote_weight = 0;
  rewarded = 0;
  for (const Offspring& child : Breed(c, 2000, s)) {
    rewarded += child.parents[0] == 100;
  }
  EXPECT_LT(rewarded, 2000 * 0.01);  // the least fit wins only alone: 0.001
}

TEST(BreedGenerationTest, RejectsBadInput) {
  BreedingSettings s;
  auto status = [&](const std::vector<Candidate>& c, int size = 10,
                    int64_t generation = 1) {
    return BreedGeneration(c, size, s, kSeed, generation).status();
  };
  ExpectRejected(status({}), "no candidates");
  ExpectRejected(status(Ladder(5), 10, 0), "generation is 0");
  ExpectRejected(status(Ladder(5), 0), "size is 0");
  std::vector<Candidate> c = Ladder(5);
  c[3].genes.pop_back();
  ExpectRejected(status(c), "candidate 3 (genome 103) has 7 genes");
  c = Ladder(5);
  c[2].fitness = std::numeric_limits<double>::quiet_NaN();
  ExpectRejected(status(c), "candidate 2 (genome 102)");
  c = Ladder(5);
  c[4].points = std::numeric_limits<double>::infinity();
  ExpectRejected(status(c), "candidate 4");
  s.mutation_rate = 2;
  ExpectRejected(status(Ladder(5)), "breeding.mutation_rate is 2");
  s = {};
  s.elitism = 11;
  ExpectRejected(status(Ladder(5)), "breeding.elitism is 11");
}

}  // namespace
}  // namespace evo::evolution

// The store, method by method, on real databases (SQLite files, or a real
// PostgreSQL: test_util.h).
#include "server/storage/store.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::ElementsAreArray;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void ExpectNotFound(const absl::Status& status, const std::string& message) {
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound) << status;
  EXPECT_EQ(status.message(), message);
}

// Every field different from its default, and doubles that are easy to lose.
PopulationRecord UnusualPopulation() {
  PopulationRecord p = SamplePopulation("Unusual \xce\xbb 'quoted'");
  p.species = "morph3d";
  p.size = 7;
  p.seed = 0xfedcba9876543210ULL;  // above INT64_MAX
  sim::Settings& s = p.settings;
  s.duration_s = 1.0 / 3.0;
  s.frame_rate = 0.1;
  s.steps_per_second = 997;
  s.gravity = -0.0;
  s.restitution = std::nextafter(0.0, 1.0);  // the smallest denormal
  s.restitution_threshold = 0.9999999999999999;
  s.friction = 10.0;
  s.linear_damping = 1e-300;
  s.angular_damping = 4503599627370497.0;  // 2^52 + 1
  s.impulse_iterations = 64;
  s.muscle_strength = std::numeric_limits<double>::infinity();
  s.physics_version = 2;
  s.muscle_power = 0.1 + 0.2;
  s.upright_fraction = -0.0;
  evolution::BreedingSettings& b = p.breeding;
  b.mutation_rate = 0.30000000000000004;
  b.mutation_sigma = -0.0;
  b.crossover = evolution::CrossoverMode::kOnePoint;
  b.reproduction = evolution::ReproductionMode::kAsexual;
  b.selection = evolution::SelectionMode::kFitnessProportional;
  b.tournament_size = 9;
  b.elitism = 5;
  b.vote_weight = 2.5;
  b.picks_only = true;
  p.fitness = FitnessMetric::kUprightDisplacement;
  p.generation = 0;
  p.target_generation = 12;
  return p;
}

void ExpectSamePopulation(const PopulationRecord& a,
                          const PopulationRecord& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.display_name, b.display_name);
  EXPECT_EQ(a.species, b.species);
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.seed, b.seed);
  const sim::Settings& s = a.settings;
  const sim::Settings& t = b.settings;
  EXPECT_TRUE(SameBits(s.duration_s, t.duration_s));
  EXPECT_TRUE(SameBits(s.frame_rate, t.frame_rate));
  EXPECT_EQ(s.steps_per_second, t.steps_per_second);
  EXPECT_TRUE(SameBits(s.gravity, t.gravity));
  EXPECT_TRUE(SameBits(s.restitution, t.restitution));
  EXPECT_TRUE(SameBits(s.restitution_threshold, t.restitution_threshold));
  EXPECT_TRUE(SameBits(s.friction, t.friction));
  EXPECT_TRUE(SameBits(s.linear_damping, t.linear_damping));
  EXPECT_TRUE(SameBits(s.angular_damping, t.angular_damping));
  EXPECT_EQ(s.impulse_iterations, t.impulse_iterations);
  EXPECT_TRUE(SameBits(s.muscle_strength, t.muscle_strength));
  EXPECT_EQ(s.physics_version, t.physics_version);
  EXPECT_TRUE(SameBits(s.muscle_power, t.muscle_power));
  EXPECT_TRUE(SameBits(s.upright_fraction, t.upright_fraction));
  const evolution::BreedingSettings& x = a.breeding;
  const evolution::BreedingSettings& y = b.breeding;
  EXPECT_TRUE(SameBits(x.mutation_rate, y.mutation_rate));
  EXPECT_TRUE(SameBits(x.mutation_sigma, y.mutation_sigma));
  EXPECT_EQ(x.crossover, y.crossover);
  EXPECT_EQ(x.reproduction, y.reproduction);
  EXPECT_EQ(x.selection, y.selection);
  EXPECT_EQ(x.tournament_size, y.tournament_size);
  EXPECT_EQ(x.elitism, y.elitism);
  EXPECT_TRUE(SameBits(x.vote_weight, y.vote_weight));
  EXPECT_EQ(x.picks_only, y.picks_only);
  EXPECT_EQ(a.fitness, b.fitness);
  ASSERT_EQ(a.fitness_path.points.size(), b.fitness_path.points.size());
  for (size_t i = 0; i < a.fitness_path.points.size(); ++i) {
    EXPECT_TRUE(SameBits(a.fitness_path.points[i], b.fitness_path.points[i]))
        << "points[" << i << "]";
  }
  ASSERT_EQ(a.fitness_path.times.size(), b.fitness_path.times.size());
  for (size_t i = 0; i < a.fitness_path.times.size(); ++i) {
    EXPECT_TRUE(SameBits(a.fitness_path.times[i], b.fitness_path.times[i]))
        << "times[" << i << "]";
  }
  ASSERT_EQ(a.map_elites.has_value(), b.map_elites.has_value());
  if (a.map_elites.has_value()) {
    for (const auto& [u, v] :
         {std::make_pair(a.map_elites->x, b.map_elites->x),
          std::make_pair(a.map_elites->y, b.map_elites->y)}) {
      EXPECT_EQ(u.measure, v.measure);
      EXPECT_TRUE(SameBits(u.min, v.min));
      EXPECT_TRUE(SameBits(u.max, v.max));
      EXPECT_EQ(u.bins, v.bins);
    }
  }
  EXPECT_EQ(a.generation, b.generation);
  EXPECT_EQ(a.target_generation, b.target_generation);
  EXPECT_EQ(a.create_time_ms, b.create_time_ms);
}

void ExpectSameGenome(const GenomeRecord& a, const GenomeRecord& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.population_id, b.population_id);
  EXPECT_EQ(a.generation, b.generation);
  EXPECT_EQ(a.index, b.index);
  ASSERT_EQ(a.genes.size(), b.genes.size());
  for (size_t i = 0; i < a.genes.size(); ++i) {
    EXPECT_TRUE(SameBits(a.genes[i], b.genes[i])) << "gene " << i;
  }
  EXPECT_EQ(a.origin, b.origin);
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.creator, b.creator);
  EXPECT_EQ(a.state, b.state);
  EXPECT_TRUE(SameBits(a.fitness, b.fitness));
  EXPECT_TRUE(SameBits(a.displacement, b.displacement));
  EXPECT_TRUE(SameBits(a.distance, b.distance));
  EXPECT_TRUE(SameBits(a.head_height, b.head_height));
  EXPECT_TRUE(SameBits(a.path_error, b.path_error));
  EXPECT_EQ(a.trace_hash, b.trace_hash);
  EXPECT_EQ(a.error, b.error);
  EXPECT_EQ(a.create_time_ms, b.create_time_ms);
}

GenomeQuery AllOf(int64_t population_id) {
  GenomeQuery query;
  query.population_id = population_id;
  query.limit = 1000;
  return query;
}

// --- Populations -----------------------------------------------------------

using PopulationTest = StoreTest;

TEST_F(PopulationTest, CreateStoresEveryFieldBitExactAndGenerationZero) {
  const int64_t before = NowMs();
  const PopulationRecord p = UnusualPopulation();
  std::vector<NewGenome> generation0 = {SampleGenome(0), SampleGenome(1)};
  generation0[1].creator = "alice";
  generation0[1].origin = evolution::Origin::kSubmitted;
  const absl::StatusOr<PopulationRecord> created =
      store_->CreatePopulation(p, generation0);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_GE(created->id, 1);
  EXPECT_GE(created->create_time_ms, before);
  EXPECT_LE(created->create_time_ms, NowMs());
  PopulationRecord expected = p;
  expected.id = created->id;
  expected.create_time_ms = created->create_time_ms;
  ExpectSamePopulation(*created, expected);
  ExpectSamePopulation(store_->GetPopulation(created->id).value(), expected);

  const std::vector<GenomeRecord> genomes =
      store_->ListGenomes(AllOf(created->id)).value();
  ASSERT_EQ(genomes.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(genomes[i].population_id, created->id);
    EXPECT_EQ(genomes[i].generation, 0);
    EXPECT_EQ(genomes[i].index, i);
    EXPECT_EQ(genomes[i].genes, generation0[i].genes);
    EXPECT_EQ(genomes[i].seed, generation0[i].seed);
    EXPECT_EQ(genomes[i].state, GenomeState::kPending);
    EXPECT_EQ(genomes[i].create_time_ms, created->create_time_ms);
  }
  EXPECT_EQ(genomes[1].creator, "alice");
  EXPECT_EQ(genomes[1].origin, evolution::Origin::kSubmitted);
}

TEST_F(PopulationTest, CreateRejectsNaNAndDuplicateIndexes) {
  PopulationRecord p = SamplePopulation();
  p.settings.friction = std::nan("");
  absl::Status status = store_->CreatePopulation(p, {}).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("settings.friction"));

  status = store_
               ->CreatePopulation(SamplePopulation(),
                                  {SampleGenome(0), SampleGenome(0)})
               .status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("index 0"));
  EXPECT_THAT(store_->ListPopulations(0, 10).value(), IsEmpty());
}

// A FOLLOW_PATH population keeps its path bit-exact (as genes are kept),
// and a MAP-Elites one its grid, across a reopen; a path on any other
// fitness, or none on FOLLOW_PATH, is refused.
TEST_F(PopulationTest, APopulationKeepsItsPathAndItsGridBitExact) {
  PopulationRecord p = SamplePopulation();
  p.fitness = FitnessMetric::kFollowPath;
  p.map_elites =
      MapElitesGrid{{GaitMeasure::kUprightDisplacement, -0.0, 0.1 + 0.2, 100},
                    {GaitMeasure::kMotorClock, 1e-300, 1.0, 1}};
  p.fitness_path.points = {
      -0.0, 1.0, 0.1 + 0.2, std::nextafter(0.0, 1.0), 1e300, -1.0 / 3.0};
  p.fitness_path.times = {0.0, 16.666666666666668, 1e9};
  const absl::StatusOr<PopulationRecord> created =
      store_->CreatePopulation(p, {SampleGenome(0)});
  ASSERT_TRUE(created.ok()) << created.status();
  PopulationRecord expected = p;
  expected.id = created->id;
  expected.create_time_ms = created->create_time_ms;
  ExpectSamePopulation(store_->GetPopulation(created->id).value(), expected);
  Reopen();
  ExpectSamePopulation(store_->GetPopulation(created->id).value(), expected);
  ExpectSamePopulation(store_->ListPopulations(0, 10).value().at(0), expected);

  PopulationRecord without = SamplePopulation();
  without.fitness = FitnessMetric::kFollowPath;
  EXPECT_THAT(store_->CreatePopulation(without, {}).status().message(),
              HasSubstr("fitness_path"));
  PopulationRecord stray = SamplePopulation();
  stray.fitness_path.points = {0, 1, 1, 1};
  EXPECT_THAT(store_->CreatePopulation(stray, {}).status().message(),
              HasSubstr("fitness_path"));
  EXPECT_EQ(store_->ListPopulations(0, 10).value().size(), 1u);
}

TEST_F(PopulationTest, NewestGenomeIdIsZeroBeforeTheFirstGenome) {
  EXPECT_EQ(store_->NewestGenomeId().value(), 0);
}

TEST_F(PopulationTest, GetMissingIsNotFound) {
  ExpectNotFound(store_->GetPopulation(7).status(),
                 "population 7 does not exist");
}

TEST_F(PopulationTest, ListPagesById) {
  std::vector<int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(Create(1).id);
  std::vector<int64_t> listed;
  int64_t after = 0;
  while (true) {
    const std::vector<PopulationRecord> page =
        store_->ListPopulations(after, 2).value();
    if (page.empty()) break;
    EXPECT_LE(page.size(), 2u);
    for (const PopulationRecord& p : page) listed.push_back(p.id);
    after = page.back().id;
  }
  EXPECT_EQ(listed, ids);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
  EXPECT_EQ(store_->ListPopulations(0, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListPopulations(0, 10001).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListPopulations(0, 1001)->size(), 5u);  // page_size + 1
}

TEST_F(PopulationTest, DeleteCascadesAndIdsAreNeverReused) {
  std::vector<GenomeRecord> genomes;
  const PopulationRecord keep = Create(2);
  const PopulationRecord doomed = Create(3, &genomes);
  // A child in `keep` whose parents are in `doomed`.
  const std::vector<GenomeRecord> child =
      store_
          ->AddGenomes(keep.id,
                       {SampleGenome(0, {genomes[0].id, genomes[1].id})})
          .value();
  // A genome of `doomed` with parents, so genome_parents has rows to cascade.
  store_->AddGenomes(doomed.id, {SampleGenome(0, {genomes[0].id})}).value();

  ASSERT_TRUE(store_->DeletePopulation(doomed.id).ok());
  ExpectNotFound(store_->GetPopulation(doomed.id).status(),
                 absl::StrCat("population ", doomed.id, " does not exist"));
  for (const GenomeRecord& g : genomes) {
    ExpectNotFound(store_->GetGenome(g.id).status(),
                   absl::StrCat("genome ", g.id, " does not exist"));
  }
  // The child keeps its (now dangling) parent ids.
  EXPECT_EQ(store_->GetGenome(child[0].id)->parents,
            (std::vector<int64_t>{genomes[0].id, genomes[1].id}));
  ExpectNotFound(store_->DeletePopulation(doomed.id),
                 absl::StrCat("population ", doomed.id, " does not exist"));
  if (!kPostgres) {
    RawDb raw(path_);
    EXPECT_EQ(raw.Int(absl::StrCat("SELECT COUNT(*) FROM genomes WHERE "
                                   "population_id = ",
                                   doomed.id)),
              0);
    // Only the child's two parent rows are left.
    EXPECT_EQ(raw.Int("SELECT COUNT(*) FROM genome_parents"), 2);
  }
  // The newest ids were deleted; they are not handed out again.
  const PopulationRecord next = Create(1, &genomes);
  EXPECT_GT(next.id, doomed.id);
  EXPECT_GT(genomes[0].id, child[0].id + 1);
}

TEST_F(PopulationTest, AddTargetGenerations) {
  const PopulationRecord p = Create(1);
  PopulationRecord r = store_->AddTargetGenerations(p.id, 3).value();
  EXPECT_EQ(r.target_generation, 3);
  r = store_->AddTargetGenerations(p.id, 2).value();
  EXPECT_EQ(r.target_generation, 5);
  EXPECT_EQ(store_->GetPopulation(p.id)->target_generation, 5);
  r = store_->AddTargetGenerations(p.id, 0).value();
  EXPECT_EQ(r.target_generation, 5);
  EXPECT_EQ(store_->AddTargetGenerations(p.id, -1).status().code(),
            absl::StatusCode::kInvalidArgument);
  ExpectNotFound(store_->AddTargetGenerations(99, 1).status(),
                 "population 99 does not exist");
}

TEST_F(PopulationTest, AddTargetCountsFromTheGenerationWhenBehindIt) {
  PopulationRecord p = SamplePopulation();
  p.generation = 4;  // stored as given
  p.target_generation = 2;
  const PopulationRecord created = store_->CreatePopulation(p, {}).value();
  EXPECT_EQ(store_->AddTargetGenerations(created.id, 1)->target_generation, 5);
}

TEST_F(PopulationTest, CancelEvolution) {
  const PopulationRecord p = Create(1, nullptr, /*target=*/10);
  const PopulationRecord r = store_->CancelEvolution(p.id).value();
  EXPECT_EQ(r.target_generation, 0);
  EXPECT_EQ(store_->GetPopulation(p.id)->target_generation, 0);
  ExpectNotFound(store_->CancelEvolution(99).status(),
                 "population 99 does not exist");
}

// --- Genomes ---------------------------------------------------------------

using GenomeTest = StoreTest;

// Ids follow the order genomes are given in, whatever their indexes: a
// generation inserted whole (PostgreSQL: one statement) keeps it too.
TEST_F(GenomeTest, IdsFollowTheOrderGivenAndRecordsMatchTheRows) {
  PopulationRecord p = SamplePopulation();
  std::vector<NewGenome> generation0;
  for (const int index : {4, 0, 3, 1, 2}) {
    generation0.push_back(SampleGenome(index, {100 + index}));
  }
  const PopulationRecord created =
      store_->CreatePopulation(p, generation0).value();
  const std::vector<GenomeRecord> stored =
      store_->ListGenomes(AllOf(created.id)).value();
  ASSERT_EQ(stored.size(), 5u);
  for (size_t i = 0; i < stored.size(); ++i) {
    EXPECT_EQ(stored[i].index, generation0[i].index);
    EXPECT_EQ(stored[i].parents, generation0[i].parents);
    EXPECT_EQ(stored[i].genes, generation0[i].genes);
  }
  const std::vector<GenomeRecord> added =
      store_->AddGenomes(created.id, {SampleGenome(9), SampleGenome(8)})
          .value();
  ASSERT_EQ(added.size(), 2u);
  EXPECT_GT(added[0].id, stored.back().id);
  EXPECT_EQ(added[1].id, added[0].id + 1);
  for (const GenomeRecord& g : added) {
    ExpectSameGenome(store_->GetGenome(g.id).value(), g);
  }
  EXPECT_EQ(added[0].index, 5);  // after the generation's members
  EXPECT_EQ(added[1].index, 6);
}

TEST_F(GenomeTest, AddGenomesAppendsToTheCurrentGeneration) {
  const PopulationRecord p = Create(3);
  NewGenome a = SampleGenome(77, {1, 2});
  a.generation = 55;  // ignored
  a.creator = "bob";
  const std::vector<GenomeRecord> added =
      store_->AddGenomes(p.id, {a, SampleGenome(77)}).value();
  ASSERT_EQ(added.size(), 2u);
  EXPECT_EQ(added[0].index, 3);
  EXPECT_EQ(added[1].index, 4);
  EXPECT_LT(added[0].id, added[1].id);
  EXPECT_EQ(added[0].generation, 0);
  EXPECT_EQ(added[0].parents, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(added[0].state, GenomeState::kPending);
  ExpectSameGenome(store_->GetGenome(added[0].id).value(), added[0]);
  ExpectSameGenome(store_->GetGenome(added[1].id).value(), added[1]);

  EXPECT_THAT(store_->AddGenomes(p.id, {}).value(), IsEmpty());
  ExpectNotFound(store_->AddGenomes(99, {SampleGenome(0)}).status(),
                 "population 99 does not exist");
}

TEST_F(GenomeTest, AddGenomesGoesToTheNewestGenerationAfterAdvancing) {
  std::vector<GenomeRecord> genomes;
  const PopulationRecord p = Create(2, &genomes, /*target=*/1);
  ASSERT_TRUE(store_
                  ->RecordOutcomes({DoneOutcome(genomes[0].id, 1),
                                    DoneOutcome(genomes[1].id, 2)})
                  .ok());
  const auto breed = [](const PopulationRecord&,
                        const std::vector<GenomeRecord>&) {
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(2));
  };
  ASSERT_EQ(store_->AdvanceGeneration(p.id, 0, breed)->size(), 2u);
  const std::vector<GenomeRecord> added =
      store_->AddGenomes(p.id, {SampleGenome(0)}).value();
  EXPECT_EQ(added[0].generation, 1);
  EXPECT_EQ(added[0].index, 2);
}

TEST_F(GenomeTest, GenesRoundTripBitExact) {
  const std::vector<double> genes = {
      0.1,
      1.0 / 3.0,
      std::nextafter(0.0, 1.0),
      -0.0,
      0.0,
      1.0,
      0.9999999999999999,
      std::numeric_limits<double>::min(),
      -std::numeric_limits<double>::max(),
      std::numeric_limits<double>::infinity(),
      std::bit_cast<double>(uint64_t{0x7ff8dead00000001ULL}),  // a NaN payload
  };
  const PopulationRecord p = Create(0);
  NewGenome g = SampleGenome(0);
  g.genes = genes;
  NewGenome empty = SampleGenome(1);
  empty.genes.clear();
  const std::vector<GenomeRecord> added =
      store_->AddGenomes(p.id, {g, empty}).value();
  const auto check = [&] {
    const std::vector<double> read = store_->GetGenome(added[0].id)->genes;
    ASSERT_EQ(read.size(), genes.size());
    for (size_t i = 0; i < genes.size(); ++i) {
      EXPECT_EQ(std::bit_cast<uint64_t>(read[i]),
                std::bit_cast<uint64_t>(genes[i]))
          << "gene " << i;
    }
    EXPECT_THAT(store_->GetGenome(added[1].id)->genes, IsEmpty());
  };
  check();
  Reopen();
  check();
  if (kPostgres) return;  // PostgreSQL's side: tests/storage/pg_db_test.cc
  // On disk: 8 bytes a gene, little-endian. 0.1 is 0x3fb999999999999a.
  RawDb raw(path_);
  EXPECT_EQ(
      raw.Text(absl::StrCat("SELECT hex(substr(genes, 1, 8)) FROM genomes "
                            "WHERE id = ",
                            added[0].id)),
      "9A9999999999B93F");
  EXPECT_EQ(raw.Int(absl::StrCat(
                "SELECT length(genes) FROM genomes WHERE id = ", added[0].id)),
            static_cast<int64_t>(8 * genes.size()));
}

TEST_F(GenomeTest, GetMissingIsNotFound) {
  ExpectNotFound(store_->GetGenome(12).status(), "genome 12 does not exist");
}

TEST_F(GenomeTest, RecordOutcomesStoresDoneAndFailed) {
  std::vector<GenomeRecord> genomes;
  Create(3, &genomes);
  EvaluationOutcome done = DoneOutcome(genomes[0].id, 1.0 / 3.0);
  done.displacement = -0.0;
  done.distance = std::nextafter(0.0, 1.0);
  done.head_height = -std::numeric_limits<double>::infinity();
  done.trace_hash = 0xffffffffffffffffULL;
  done.path_error = 0.1 + 0.2;
  ASSERT_TRUE(store_
                  ->RecordOutcomes({done, FailedOutcome(genomes[1].id, "boom"),
                                    DoneOutcome(424242, 1)})  // gone: ignored
                  .ok());
  const auto check = [&] {
    const GenomeRecord a = store_->GetGenome(genomes[0].id).value();
    EXPECT_EQ(a.state, GenomeState::kDone);
    EXPECT_TRUE(SameBits(a.fitness, 1.0 / 3.0));
    EXPECT_TRUE(SameBits(a.displacement, -0.0));
    EXPECT_TRUE(SameBits(a.distance, std::nextafter(0.0, 1.0)));
    EXPECT_TRUE(SameBits(a.head_height, done.head_height));
    EXPECT_EQ(a.trace_hash, 0xffffffffffffffffULL);
    EXPECT_TRUE(SameBits(a.path_error, 0.1 + 0.2));
    EXPECT_EQ(a.error, "");
    const GenomeRecord b = store_->GetGenome(genomes[1].id).value();
    EXPECT_EQ(b.state, GenomeState::kFailed);
    EXPECT_EQ(b.error, "boom");
    EXPECT_EQ(b.fitness, 0);
    EXPECT_EQ(b.trace_hash, 0u);
    EXPECT_EQ(store_->GetGenome(genomes[2].id)->state, GenomeState::kPending);
  };
  check();
  Reopen();
  check();
}

TEST_F(GenomeTest, RecordOutcomesWithNaNStoresAFailure) {
  std::vector<GenomeRecord> genomes;
  Create(2, &genomes);
  EvaluationOutcome nan_distance = DoneOutcome(genomes[1].id, 1);
  nan_distance.distance = std::nan("");
  ASSERT_TRUE(
      store_->RecordOutcomes({DoneOutcome(genomes[0].id, 1), nan_distance})
          .ok());
  EXPECT_EQ(store_->GetGenome(genomes[0].id)->state, GenomeState::kDone);
  const GenomeRecord failed = store_->GetGenome(genomes[1].id).value();
  EXPECT_EQ(failed.state, GenomeState::kFailed);
  EXPECT_EQ(failed.error, "the evaluation's distance is NaN");
  EXPECT_EQ(store_->CountUnfinished().value(), 0);
}

TEST_F(GenomeTest, MarkRunningAndListUnfinishedSurviveReopen) {
  std::vector<GenomeRecord> a;
  std::vector<GenomeRecord> b;
  Create(3, &a);
  Create(2, &b);
  ASSERT_TRUE(store_->MarkRunning({a[1].id, b[0].id, 999999}).ok());
  ASSERT_TRUE(store_
                  ->RecordOutcomes(
                      {DoneOutcome(a[0].id, 1), FailedOutcome(b[1].id, "x")})
                  .ok());
  ASSERT_TRUE(store_->MarkRunning({a[0].id}).ok());  // done stays done
  ASSERT_TRUE(store_->MarkRunning({}).ok());
  const auto check = [&] {
    const std::vector<GenomeRecord> unfinished =
        store_->ListUnfinished().value();
    EXPECT_THAT(Ids(unfinished), ElementsAre(a[1].id, a[2].id, b[0].id));
    EXPECT_EQ(unfinished[0].state, GenomeState::kRunning);
    EXPECT_EQ(unfinished[1].state, GenomeState::kPending);
    EXPECT_EQ(unfinished[2].state, GenomeState::kRunning);
    EXPECT_EQ(store_->CountUnfinished().value(), 3);
    EXPECT_EQ(store_->GetGenome(a[0].id)->state, GenomeState::kDone);
  };
  check();
  Reopen();
  check();
}

TEST_F(GenomeTest, CountUnfinishedByOwnerCountsThatOwnersPopulations) {
  PopulationRecord alices = SamplePopulation();
  alices.owner = "alice";
  PopulationRecord bobs = alices;
  bobs.owner = "bob";
  const PopulationRecord a1 =
      store_->CreatePopulation(alices, SampleGeneration(3)).value();
  ASSERT_TRUE(store_->CreatePopulation(alices, SampleGeneration(2)).ok());
  ASSERT_TRUE(store_->CreatePopulation(bobs, SampleGeneration(4)).ok());
  Create(5);  // owner ""
  EXPECT_EQ(store_->CountUnfinishedByOwner("alice").value(), 5);
  EXPECT_EQ(store_->CountUnfinishedByOwner("bob").value(), 4);
  EXPECT_EQ(store_->CountUnfinishedByOwner("").value(), 5);
  EXPECT_EQ(store_->CountUnfinishedByOwner("carol").value(), 0);
  GenomeQuery query;
  query.population_id = a1.id;
  const std::vector<GenomeRecord> genomes = store_->ListGenomes(query).value();
  ASSERT_TRUE(store_->MarkRunning({genomes[0].id, genomes[1].id}).ok());
  EXPECT_EQ(store_->CountUnfinishedByOwner("alice").value(), 5);  // running
  ASSERT_TRUE(store_
                  ->RecordOutcomes({DoneOutcome(genomes[0].id, 1),
                                    FailedOutcome(genomes[2].id, "x")})
                  .ok());
  EXPECT_EQ(store_->CountUnfinishedByOwner("alice").value(), 3);
  ASSERT_TRUE(store_->DeletePopulation(a1.id).ok());
  EXPECT_EQ(store_->CountUnfinishedByOwner("alice").value(), 2);
}

TEST_F(GenomeTest, CountAndListUnfinishedWhenEmpty) {
  EXPECT_THAT(store_->ListUnfinished().value(), IsEmpty());
  EXPECT_EQ(store_->CountUnfinished().value(), 0);
}

// --- ListGenomes -----------------------------------------------------------

class ListGenomesTest : public StoreTest {
 protected:
  // 30 genomes over two generations, with many equal fitness values (and -0.0
  // next to 0.0); every third one is left pending and every seventh failed.
  void SetUp() override {
    StoreTest::SetUp();
    population_ = Create(20, &genomes_, /*target=*/1);
    std::vector<EvaluationOutcome> outcomes;
    const double values[] = {2.0, 1.0, 2.0, -0.0, 0.0, 3.5, 1.0};
    const auto evaluate = [&](const std::vector<GenomeRecord>& genomes,
                              bool leave_pending) {
      for (size_t i = 0; i < genomes.size(); ++i) {
        if (leave_pending && i % 3 == 2) continue;
        outcomes.push_back(i % 7 == 6
                               ? FailedOutcome(genomes[i].id, "bad")
                               : DoneOutcome(genomes[i].id, values[i % 7]));
      }
    };
    evaluate(genomes_, false);
    ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
    const auto breed = [](const PopulationRecord&,
                          const std::vector<GenomeRecord>&) {
      return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(10));
    };
    std::vector<GenomeRecord> next =
        store_->AdvanceGeneration(population_.id, 0, breed).value();
    ASSERT_EQ(next.size(), 10u);
    outcomes.clear();
    evaluate(next, true);
    ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
    for (GenomeRecord& g : next) genomes_.push_back(g);
    for (GenomeRecord& g : genomes_) g = store_->GetGenome(g.id).value();
  }

  // Pages through `query` `page` rows at a time.
  std::vector<int64_t> PageThrough(GenomeQuery query, int page) {
    query.limit = page;
    std::vector<int64_t> ids;
    for (int pages = 0; pages < 100; ++pages) {
      const std::vector<GenomeRecord> rows = store_->ListGenomes(query).value();
      EXPECT_LE(rows.size(), static_cast<size_t>(page));
      if (rows.empty()) break;
      for (const GenomeRecord& g : rows) ids.push_back(g.id);
      query.after_id = rows.back().id;
      query.after_fitness = rows.back().fitness;
    }
    return ids;
  }

  std::vector<int64_t> Expected(std::optional<int64_t> generation,
                                std::optional<GenomeState> state,
                                GenomeOrder order) {
    std::vector<GenomeRecord> rows;
    for (const GenomeRecord& g : genomes_) {
      if (generation.has_value() && g.generation != *generation) continue;
      if (state.has_value() && g.state != *state) continue;
      if (order == GenomeOrder::kByFitnessDesc &&
          g.state != GenomeState::kDone) {
        continue;
      }
      rows.push_back(g);
    }
    std::stable_sort(
        rows.begin(), rows.end(),
        [&](const GenomeRecord& a, const GenomeRecord& b) {
          if (order == GenomeOrder::kByFitnessDesc && a.fitness != b.fitness) {
            return a.fitness > b.fitness;
          }
          return a.id < b.id;
        });
    return Ids(rows);
  }

  PopulationRecord population_;
  std::vector<GenomeRecord> genomes_;
};

TEST_F(ListGenomesTest, ByIdPagesWithoutGapsOrRepeats) {
  GenomeQuery query;
  query.population_id = population_.id;
  for (int page : {1, 4, 7, 1000}) {
    EXPECT_EQ(PageThrough(query, page),
              Expected(std::nullopt, std::nullopt, GenomeOrder::kById))
        << "page " << page;
  }
  EXPECT_EQ(PageThrough(query, 4).size(), 30u);
}

TEST_F(ListGenomesTest, ByFitnessDescPagesThroughTies) {
  GenomeQuery query;
  query.population_id = population_.id;
  query.order = GenomeOrder::kByFitnessDesc;
  const std::vector<int64_t> expected =
      Expected(std::nullopt, std::nullopt, GenomeOrder::kByFitnessDesc);
  ASSERT_GT(expected.size(), 15u);
  for (int page : {1, 2, 3, 5, 1000}) {
    EXPECT_EQ(PageThrough(query, page), expected) << "page " << page;
  }
  // The first page is the best: the three 3.5s of generation 0 (ids
  // ascending), then the 2.0s.
  const std::vector<GenomeRecord> top = [&] {
    GenomeQuery q = query;
    q.limit = 4;
    return store_->ListGenomes(q).value();
  }();
  ASSERT_EQ(top.size(), 4u);
  EXPECT_EQ(top[0].fitness, 3.5);
  EXPECT_EQ(top[2].fitness, 3.5);
  EXPECT_LT(top[0].id, top[1].id);
  EXPECT_LT(top[1].id, top[2].id);
  EXPECT_EQ(top[3].fitness, 2.0);
}

TEST_F(ListGenomesTest, FiltersByGenerationAndState) {
  for (std::optional<int64_t> generation :
       {std::optional<int64_t>(), std::optional<int64_t>(0),
        std::optional<int64_t>(1), std::optional<int64_t>(2)}) {
    for (std::optional<GenomeState> state :
         {std::optional<GenomeState>(), std::optional(GenomeState::kPending),
          std::optional(GenomeState::kDone),
          std::optional(GenomeState::kFailed)}) {
      for (GenomeOrder order :
           {GenomeOrder::kById, GenomeOrder::kByFitnessDesc}) {
        GenomeQuery query;
        query.population_id = population_.id;
        query.generation = generation;
        query.state = state;
        query.order = order;
        std::vector<int64_t> expected = Expected(generation, state, order);
        if (order == GenomeOrder::kByFitnessDesc && state.has_value() &&
            *state != GenomeState::kDone) {
          expected.clear();
        }
        EXPECT_EQ(PageThrough(query, 3), expected)
            << "generation " << generation.value_or(-1) << " state "
            << static_cast<int>(state.value_or(GenomeState{-1})) << " order "
            << static_cast<int>(order);
        EXPECT_EQ(store_->CountGenomes(query).value(),
                  static_cast<int64_t>(expected.size()));
      }
    }
  }
  GenomeQuery pending;
  pending.population_id = population_.id;
  pending.generation = 1;
  pending.state = GenomeState::kPending;
  EXPECT_EQ(store_->ListGenomes(pending)->size(), 3u);
}

TEST_F(ListGenomesTest, ThroughIdBoundsBothOrders) {
  const int64_t newest = store_->NewestGenomeId().value();
  int64_t largest = 0;
  for (const GenomeRecord& g : genomes_) largest = std::max(largest, g.id);
  EXPECT_EQ(newest, largest);
  // A bound in the middle: exactly the genomes up to it, in each order.
  const int64_t middle = genomes_[genomes_.size() / 2].id;
  for (GenomeOrder order : {GenomeOrder::kById, GenomeOrder::kByFitnessDesc}) {
    GenomeQuery query;
    query.population_id = population_.id;
    query.order = order;
    query.through_id = middle;
    std::vector<int64_t> expected;
    for (int64_t id : Expected(std::nullopt, std::nullopt, order)) {
      if (id <= middle) expected.push_back(id);
    }
    ASSERT_FALSE(expected.empty());
    EXPECT_EQ(PageThrough(query, 3), expected) << static_cast<int>(order);
    EXPECT_EQ(store_->CountGenomes(query).value(),
              static_cast<int64_t>(expected.size()));
    // From a position on: what the pages after it hold.
    query.limit = 2;
    const std::vector<GenomeRecord> first = store_->ListGenomes(query).value();
    ASSERT_EQ(first.size(), 2u);
    query.after_id = first.back().id;
    if (order == GenomeOrder::kByFitnessDesc) {
      query.after_fitness = first.back().fitness;
    }
    EXPECT_EQ(store_->CountGenomes(query).value(),
              static_cast<int64_t>(expected.size()) - 2);
  }
  // Genomes added later lie beyond the bound taken before them.
  const std::vector<GenomeRecord> later =
      store_->AddGenomes(population_.id, SampleGeneration(2)).value();
  ASSERT_EQ(later.size(), 2u);
  EXPECT_GT(later[0].id, newest);
  EXPECT_EQ(store_->NewestGenomeId().value(), later[1].id);
  GenomeQuery bounded;
  bounded.population_id = population_.id;
  bounded.through_id = newest;
  bounded.limit = 1000;
  EXPECT_EQ(store_->ListGenomes(bounded)->size(), genomes_.size());
  // Deleting the newest genomes does not lower the counter: ids are not
  // reused.
  ASSERT_TRUE(store_->DeletePopulation(population_.id).ok());
  EXPECT_EQ(store_->NewestGenomeId().value(), later[1].id);
}

TEST_F(ListGenomesTest, RejectsBadQueries) {
  GenomeQuery query;
  query.population_id = 999;
  ExpectNotFound(store_->ListGenomes(query).status(),
                 "population 999 does not exist");
  query.population_id = population_.id;
  query.limit = 0;
  EXPECT_EQ(store_->ListGenomes(query).status().code(),
            absl::StatusCode::kInvalidArgument);
  query.limit = 10001;
  EXPECT_EQ(store_->ListGenomes(query).status().code(),
            absl::StatusCode::kInvalidArgument);
  query.limit = 1001;  // a page of 1000 and one more, to see if there are more
  EXPECT_EQ(store_->ListGenomes(query)->size(), 30u);
  query.limit = 10;
  query.order = GenomeOrder::kByFitnessDesc;
  query.after_fitness = std::nan("");
  EXPECT_EQ(store_->ListGenomes(query).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->CountGenomes(query).status().code(),
            absl::StatusCode::kInvalidArgument);
  query.population_id = 999;
  query.after_fitness.reset();
  ExpectNotFound(store_->CountGenomes(query).status(),
                 "population 999 does not exist");
}

TEST_F(ListGenomesTest, SummarizeGeneration) {
  const GenerationSummary s0 =
      store_->SummarizeGeneration(population_.id, 0).value();
  EXPECT_EQ(s0.generation, 0);
  EXPECT_EQ(s0.members, 20);
  EXPECT_EQ(s0.failed, 2);  // i = 6, 13
  EXPECT_EQ(s0.done, 18);
  EXPECT_EQ(s0.unfinished, 0);
  EXPECT_EQ(s0.best_fitness, 3.5);
  EXPECT_EQ(s0.best_genome_id, genomes_[5].id);  // the lower of two 3.5s
  double sum = 0;
  for (int i = 0; i < 20; ++i) {
    if (genomes_[i].state == GenomeState::kDone) sum += genomes_[i].fitness;
  }
  EXPECT_EQ(s0.mean_fitness, sum / 18);

  const GenerationSummary s1 =
      store_->SummarizeGeneration(population_.id, 1).value();
  EXPECT_EQ(s1.members, 10);
  EXPECT_EQ(s1.unfinished, 3);
  EXPECT_EQ(s1.done + s1.failed + s1.unfinished, 10);

  ExpectNotFound(store_->SummarizeGeneration(population_.id, 2).status(),
                 absl::StrCat("generation 2 of population ", population_.id,
                              " does not exist"));
  ExpectNotFound(store_->SummarizeGeneration(999, 0).status(),
                 "population 999 does not exist");
}

TEST_F(GenomeTest, SummaryWithNothingDoneIsZero) {
  const PopulationRecord p = Create(3);
  const GenerationSummary s = store_->SummarizeGeneration(p.id, 0).value();
  EXPECT_EQ(s.members, 3);
  EXPECT_EQ(s.unfinished, 3);
  EXPECT_EQ(s.done, 0);
  EXPECT_EQ(s.best_fitness, 0);
  EXPECT_EQ(s.mean_fitness, 0);
  EXPECT_EQ(s.best_genome_id, 0);
}

}  // namespace
}  // namespace evo::storage::testing

#include "server/service/convert.h"
#include "server/service/engine.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

TEST(ConvertTest, UnsetSettingsAreTheModelDefaults) {
  const absl::StatusOr<sim::Settings> s =
      SettingsFromProto(v1::SimulationSettings());
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->duration_s, 10.0);
  EXPECT_EQ(s->friction, 0.9);
  v1::SimulationSettings p;
  SettingsToProto(*s, &p);
  EXPECT_TRUE(p.has_muscle_strength());
  EXPECT_EQ(p.steps_per_second(), 120);
  // Round trip of explicit values, bit-exact.
  p.set_friction(0.1 + 0.2);
  p.set_duration_s(7.25);
  const absl::StatusOr<sim::Settings> back = SettingsFromProto(p);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->friction, 0.1 + 0.2);
  EXPECT_EQ(back->duration_s, 7.25);
}

TEST(ConvertTest, BadSettingsNameTheField) {
  v1::SimulationSettings p;
  p.set_impulse_iterations(0);
  EXPECT_THAT(SettingsFromProto(p).status().message(),
              HasSubstr("settings.impulse_iterations"));
}

TEST(ConvertTest, BreedingTakesUnsetFieldsFromTheBase) {
  evolution::BreedingSettings base;
  base.mutation_rate = 0.3;
  base.selection = evolution::SelectionMode::kFitnessProportional;
  v1::BreedingSettings p;
  p.set_elitism(5);
  p.set_crossover(v1::ONE_POINT);
  const absl::StatusOr<evolution::BreedingSettings> b =
      BreedingFromProto(p, base);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->mutation_rate, 0.3);
  EXPECT_EQ(b->elitism, 5);
  EXPECT_EQ(b->crossover, evolution::CrossoverMode::kOnePoint);
  EXPECT_EQ(b->selection, evolution::SelectionMode::kFitnessProportional);
  v1::BreedingSettings out;
  BreedingToProto(*b, &out);
  EXPECT_EQ(out.selection(), v1::FITNESS_PROPORTIONAL);
  EXPECT_EQ(out.mutation_rate(), 0.3);
  p.set_selection(static_cast<v1::SelectionMode>(42));
  EXPECT_THAT(BreedingFromProto(p, base).status().message(),
              HasSubstr("breeding.selection"));
}

TEST(ConvertTest, FitnessPicksTheMetric) {
  sim::Evaluation e;
  e.displacement = -1;
  e.distance = 1;
  e.head_height = 0.25;
  EXPECT_EQ(FitnessOf(e, *FitnessFromProto(v1::FITNESS_METRIC_UNSPECIFIED)),
            -1);
  EXPECT_EQ(FitnessOf(e, *FitnessFromProto(v1::DISTANCE)), 1);
  EXPECT_EQ(FitnessOf(e, *FitnessFromProto(v1::HEAD_HEIGHT)), 0.25);
  EXPECT_FALSE(FitnessFromProto(static_cast<v1::FitnessMetric>(9)).ok());
}

TEST(ConvertTest, VisibilityDefaultsToPrivate) {
  EXPECT_EQ(*VisibilityFromProto(v1::VISIBILITY_UNSPECIFIED),
            storage::Visibility::kPrivate);
  EXPECT_EQ(*VisibilityFromProto(v1::PRIVATE), storage::Visibility::kPrivate);
  EXPECT_EQ(*VisibilityFromProto(v1::PUBLIC), storage::Visibility::kPublic);
  EXPECT_EQ(*VisibilityFromProto(v1::MEMBERS), storage::Visibility::kMembers);
  EXPECT_EQ(VisibilityFromProto(static_cast<v1::Visibility>(4)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(VisibilityToProto(storage::Visibility::kPublic), v1::PUBLIC);
  EXPECT_EQ(VisibilityToProto(storage::Visibility::kMembers), v1::MEMBERS);
  EXPECT_EQ(VisibilityToProto(storage::Visibility::kPrivate), v1::PRIVATE);
}

TEST(ConvertTest, SessionEventsCarryEveryField) {
  storage::SessionEvent e;
  e.id = 9;
  e.session_id = 3;
  e.kind = storage::SessionEventKind::kVote;
  e.actor = "bob";
  e.genome_id = 12;
  e.value = -1;
  e.generation = 4;
  e.time_ms = 1700000000123;
  v1::SessionEvent p;
  SessionEventToProto(e, &p);
  EXPECT_EQ(p.id(), 9);
  EXPECT_EQ(p.kind(), v1::VOTE);
  EXPECT_EQ(p.actor(), "bob");
  EXPECT_EQ(p.genome(), "genomes/12");
  EXPECT_EQ(p.value(), -1);
  EXPECT_EQ(p.generation(), 4);
  EXPECT_EQ(p.time().seconds(), 1700000000);
  EXPECT_EQ(p.time().nanos(), 123000000);
  const std::pair<storage::SessionEventKind, v1::SessionEventKind> kinds[] = {
      {storage::SessionEventKind::kCreated, v1::CREATED},
      {storage::SessionEventKind::kJoined, v1::JOINED},
      {storage::SessionEventKind::kRoleChanged, v1::ROLE_CHANGED},
      {storage::SessionEventKind::kLeft, v1::LEFT},
      {storage::SessionEventKind::kPick, v1::PICK},
      {storage::SessionEventKind::kAdvanced, v1::ADVANCED}};
  for (const auto& [kind, proto] : kinds) {
    e.kind = kind;
    e.genome_id = 0;
    e.subject = "carol";
    e.role = storage::SessionRole::kWatcher;
    p.Clear();
    SessionEventToProto(e, &p);
    EXPECT_EQ(p.kind(), proto);
    EXPECT_EQ(p.genome(), "");
    EXPECT_EQ(p.subject(), "carol");
    EXPECT_EQ(p.role(), v1::WATCHER);
  }
}

TEST(ConvertTest, GenomesCarryEverythingStored) {
  storage::GenomeRecord g;
  g.id = 5;
  g.population_id = 2;
  g.generation = 3;
  g.index = 4;
  g.genes = {0.25, 1.0 / 3.0};
  g.origin = evolution::Origin::kCrossover;
  g.parents = {1, 2};
  g.seed = 0xffffffffffffffffULL;
  g.state = storage::GenomeState::kDone;
  g.fitness = 1.5;
  g.displacement = 1.5;
  g.trace_hash = 0x8000000000000001ULL;
  storage::PopulationRecord population;
  population.species = "walker2d";
  population.settings.duration_s = 2;
  v1::Genome p;
  GenomeToProto(g, population, &p);
  EXPECT_EQ(p.name(), "genomes/5");
  EXPECT_EQ(p.population(), "populations/2");
  EXPECT_THAT(p.parents(), ::testing::ElementsAre("genomes/1", "genomes/2"));
  EXPECT_EQ(p.genes(1), 1.0 / 3.0);
  EXPECT_EQ(p.origin(), v1::CROSSOVER);
  EXPECT_EQ(p.seed(), g.seed);
  EXPECT_EQ(p.metrics().trace_hash(), g.trace_hash);
  EXPECT_EQ(p.metrics().steps(), 240);
  EXPECT_EQ(p.species(), "walker2d");
  EXPECT_EQ(p.state(), v1::DONE);
  EXPECT_TRUE(p.error().empty());
}

}  // namespace
}  // namespace evo::service

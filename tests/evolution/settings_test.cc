// ValidateBreedingSettings: defaults, edges, and a message naming each field.
#include <limits>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/evolution/breeding.h"

namespace evo::evolution {
namespace {

using ::testing::HasSubstr;

absl::Status Validate(BreedingSettings s, int size = 20) {
  return ValidateBreedingSettings(s, size);
}

void ExpectRejected(const absl::Status& status, const std::string& text) {
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << text;
  EXPECT_THAT(std::string(status.message()), HasSubstr(text));
}

TEST(ValidateBreedingSettingsTest, DefaultsAreModelMdAndValid) {
  const BreedingSettings s;
  EXPECT_EQ(s.mutation_rate, 0.1);
  EXPECT_EQ(s.mutation_sigma, 0.1);
  EXPECT_EQ(s.crossover, CrossoverMode::kUniform);
  EXPECT_EQ(s.reproduction, ReproductionMode::kSexual);
  EXPECT_EQ(s.selection, SelectionMode::kTournament);
  EXPECT_EQ(s.tournament_size, 3);
  EXPECT_EQ(s.elitism, 2);
  EXPECT_EQ(s.vote_weight, 0.0);
  EXPECT_FALSE(s.picks_only);
  EXPECT_TRUE(Validate(s).ok());
  EXPECT_TRUE(Validate(s, 2).ok());
  BreedingSettings edges;
  edges.mutation_rate = 1;
  edges.mutation_sigma = 0;
  edges.tournament_size = 64;
  edges.elitism = 0;
  edges.vote_weight = 100;
  EXPECT_TRUE(Validate(edges, 1).ok());
  edges.elitism = 100000;
  EXPECT_TRUE(Validate(edges, 100000).ok());
}

TEST(ValidateBreedingSettingsTest, RejectsEachFieldByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  BreedingSettings s;
  s.mutation_rate = 1.5;
  ExpectRejected(Validate(s),
                 "breeding.mutation_rate is 1.5; it must be in [0, 1]");
  s.mutation_rate = nan;
  ExpectRejected(Validate(s), "breeding.mutation_rate is nan");
  s = {};
  s.mutation_sigma = -0.1;
  ExpectRejected(Validate(s), "breeding.mutation_sigma is -0.1");
  s.mutation_sigma = nan;
  ExpectRejected(Validate(s), "breeding.mutation_sigma");
  s = {};
  s.crossover = static_cast<CrossoverMode>(2);
  ExpectRejected(Validate(s), "breeding.crossover is 2");
  s = {};
  s.reproduction = static_cast<ReproductionMode>(-1);
  ExpectRejected(Validate(s), "breeding.reproduction is -1");
  s = {};
  s.selection = static_cast<SelectionMode>(9);
  ExpectRejected(Validate(s), "breeding.selection is 9");
  s = {};
  s.tournament_size = 0;
  ExpectRejected(Validate(s), "breeding.tournament_size is 0");
  s.tournament_size = 65;
  ExpectRejected(Validate(s), "[1, 64]");
  s = {};
  s.elitism = -1;
  ExpectRejected(Validate(s), "breeding.elitism is -1");
  s.elitism = 21;
  ExpectRejected(Validate(s, 20),
                 "breeding.elitism is 21; it must be an "
                 "integer in [0, 20]");
  s = {};
  s.vote_weight = 100.5;
  ExpectRejected(Validate(s), "breeding.vote_weight is 100.5");
  s.vote_weight = inf;
  ExpectRejected(Validate(s), "breeding.vote_weight is inf");
  s.vote_weight = nan;
  ExpectRejected(Validate(s), "breeding.vote_weight");
  s = {};
  ExpectRejected(Validate(s, 0), "size is 0; it must be in [1, 100000]");
  ExpectRejected(Validate(s, 100001), "size is 100001");
}

}  // namespace
}  // namespace evo::evolution

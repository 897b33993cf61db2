#include "server/sim/settings.h"

#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::sim {
namespace {

using ::testing::HasSubstr;

TEST(SettingsTest, DefaultsAreModelMd) {
  const Settings s;
  EXPECT_EQ(s.duration_s, 10.0);
  EXPECT_EQ(s.frame_rate, 30.0);
  EXPECT_EQ(s.steps_per_second, 120);
  EXPECT_EQ(s.dt(), 1.0 / 120.0);
  EXPECT_EQ(s.gravity, 9.81);
  EXPECT_EQ(s.restitution, 0.2);
  EXPECT_EQ(s.restitution_threshold, 0.5);
  EXPECT_EQ(s.friction, 0.9);
  EXPECT_EQ(s.linear_damping, 0.1);
  EXPECT_EQ(s.angular_damping, 0.5);
  EXPECT_EQ(s.impulse_iterations, 4);
  EXPECT_EQ(s.muscle_strength, 3.0);
  EXPECT_EQ(s.step_count(), 1200);
  EXPECT_TRUE(ValidateSettings(s).ok());
}

TEST(SettingsTest, DurationRoundsToWholeSteps) {
  Settings s;
  s.duration_s = 120;
  EXPECT_EQ(s.step_count(), 14400);
  EXPECT_TRUE(ValidateSettings(s).ok());
  s.duration_s = 0.0125;  // 1.5 steps
  EXPECT_EQ(s.step_count(), 2);
  s.duration_s = 0.001;  // rounds to no step at all
  EXPECT_THAT(ValidateSettings(s).message(), HasSubstr("at least one step"));
}

struct BadSetting {
  const char* name;
  void (*spoil)(Settings*);
  const char* expected;
};

class BadSettingTest : public ::testing::TestWithParam<BadSetting> {};

TEST_P(BadSettingTest, IsRejectedNamingTheField) {
  Settings s;
  GetParam().spoil(&s);
  const absl::Status status = ValidateSettings(s);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr(GetParam().expected));
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

INSTANTIATE_TEST_SUITE_P(
    AllFields, BadSettingTest,
    ::testing::Values(
        BadSetting{"DurationZero", [](Settings* s) { s->duration_s = 0; },
                   "settings.duration_s is 0"},
        BadSetting{"DurationMillion", [](Settings* s) { s->duration_s = 1e6; },
                   "settings.duration_s is 1e+06; it must be a finite number "
                   "in (0, 120]"},
        BadSetting{"DurationNaN", [](Settings* s) { s->duration_s = kNaN; },
                   "settings.duration_s is nan"},
        BadSetting{"FrameRateAboveStepRate",
                   [](Settings* s) { s->frame_rate = 121; },
                   "settings.frame_rate is 121; it must be a finite number in "
                   "(0, 120]"},
        BadSetting{"FrameRateMillion", [](Settings* s) { s->frame_rate = 1e6; },
                   "settings.frame_rate"},
        BadSetting{"StepsTooFew", [](Settings* s) { s->steps_per_second = 10; },
                   "settings.steps_per_second is 10"},
        BadSetting{"GravityInf", [](Settings* s) { s->gravity = kInf; },
                   "settings.gravity is inf"},
        BadSetting{"GravityNegative", [](Settings* s) { s->gravity = -1; },
                   "settings.gravity is -1"},
        BadSetting{"Restitution", [](Settings* s) { s->restitution = 1.5; },
                   "settings.restitution is 1.5"},
        BadSetting{"Threshold",
                   [](Settings* s) { s->restitution_threshold = -0.1; },
                   "settings.restitution_threshold"},
        BadSetting{"Friction", [](Settings* s) { s->friction = -0.5; },
                   "settings.friction is -0.5"},
        BadSetting{
            "LinearDamping", [](Settings* s) { s->linear_damping = 120; },
            "settings.linear_damping is 120; it must be a finite number in [0, "
            "120)"},
        BadSetting{"AngularDamping",
                   [](Settings* s) { s->angular_damping = -1; },
                   "settings.angular_damping"},
        BadSetting{"Iterations", [](Settings* s) { s->impulse_iterations = 0; },
                   "settings.impulse_iterations is 0"},
        BadSetting{"IterationsHuge",
                   [](Settings* s) { s->impulse_iterations = 1000000; },
                   "settings.impulse_iterations is 1000000"},
        BadSetting{"StrengthZero", [](Settings* s) { s->muscle_strength = 0; },
                   "settings.muscle_strength is 0"}),
    [](const ::testing::TestParamInfo<BadSetting>& info) {
      return std::string(info.param.name);
    });

}  // namespace
}  // namespace evo::sim

// Rounding to a resolution (GetTraceRequest.position_resolution): the
// nearest multiple, printed short.
#include "server/service/rounding.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

// The shortest text that reads back as the same double (as protobuf's JSON
// and JavaScript print doubles).
std::string Shortest(double x) {
  char text[64];
  const std::to_chars_result end = std::to_chars(text, text + sizeof(text), x);
  return std::string(text, end.ptr);
}

double Round(double resolution, double x) {
  return Rounding::Make(resolution, "position_resolution").value()(x);
}

TEST(RoundingTest, PowersOfTenPrintAsDecimals) {
  // std::round(x / r) * r gives 0.036000000000000004 here.
  EXPECT_EQ(Shortest(std::round(0.0361 / 0.001) * 0.001),
            "0.036000000000000004");
  EXPECT_EQ(Shortest(Round(0.001, 0.0361)), "0.036");
  EXPECT_EQ(Shortest(Round(0.001, 0.1234)), "0.123");
  EXPECT_EQ(Shortest(Round(0.001, 0.12300000000000001)), "0.123");
  EXPECT_EQ(Shortest(Round(0.001, -1.23456789)), "-1.235");
  EXPECT_EQ(Shortest(Round(0.001, 1234.5678)), "1234.568");
  EXPECT_EQ(Shortest(Round(0.01, 0.0349)), "0.03");
  EXPECT_EQ(Shortest(Round(0.1, 0.29)), "0.3");
  EXPECT_EQ(Shortest(Round(1, 2.5)), "3");  // half away from zero
  EXPECT_EQ(Shortest(Round(1e-6, 3.14159265358979)), "3.141593");
}

TEST(RoundingTest, EveryThousandthUpToAThousandPrintsShort) {
  for (int k = -1000000; k <= 1000000; k += 7) {
    const double x = k * 0.001 + 0.0004;  // noise below the resolution
    const std::string text = Shortest(Round(0.001, x));
    const std::string::size_type point = text.find('.');
    if (point != std::string::npos) {
      ASSERT_LE(text.size() - point - 1, 3u) << text << " from " << x;
    }
  }
}

TEST(RoundingTest, DecimalResolutionsGiveShortMultiples) {
  EXPECT_EQ(Shortest(Round(0.005, 0.1234)), "0.125");
  EXPECT_EQ(Shortest(Round(0.25, 1.3)), "1.25");
  EXPECT_EQ(Shortest(Round(0.3, 1.0)), "0.9");
  // Not a decimal: the nearest multiple all the same.
  const double third = 1.0 / 3;
  EXPECT_NEAR(Round(third, 1.1), 1.0, 1e-15);
}

TEST(RoundingTest, ResultsAreWithinHalfAResolution) {
  for (double r : {1.0, 0.1, 0.01, 0.001, 0.005, 1e-9}) {
    for (double x : {0.0, 1e-12, -0.37, 2.71828, -123.456789, 9.99951}) {
      const double rounded = Round(r, x);
      EXPECT_LE(std::abs(rounded - x), r / 2 * (1 + 1e-9)) << r << " " << x;
      EXPECT_EQ(Round(r, rounded), rounded) << r << " " << x;  // a multiple
    }
  }
}

TEST(RoundingTest, NegativeZeroAndHugeOrNonFiniteValues) {
  EXPECT_EQ(Shortest(Round(0.001, -0.0001)), "0");  // not "-0"
  EXPECT_EQ(Round(0.001, 1e300), 1e300);  // already coarser than 0.001
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Round(0.001, inf), inf);
  EXPECT_TRUE(std::isnan(Round(0.001, std::nan(""))));
}

TEST(RoundingTest, OnlyResolutionsInZeroToOne) {
  for (double r : {0.0, -0.001, 1.5, 1e9, std::nan(""),
                   std::numeric_limits<double>::infinity()}) {
    const absl::StatusOr<Rounding> made =
        Rounding::Make(r, "position_resolution");
    ASSERT_FALSE(made.ok()) << r;
    EXPECT_EQ(made.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(made.status().message(), HasSubstr("position_resolution is "));
    EXPECT_THAT(made.status().message(), HasSubstr("it must be in (0, 1]"));
  }
  EXPECT_TRUE(Rounding::Make(1, "r").ok());
  EXPECT_TRUE(Rounding::Make(std::numeric_limits<double>::min(), "r").ok());
}

}  // namespace
}  // namespace evo::service

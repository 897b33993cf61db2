#include "server/service/names.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

TEST(NamesTest, FormatsAndParsesBothForms) {
  EXPECT_EQ(PopulationName(7), "populations/7");
  EXPECT_EQ(GenomeName(12), "genomes/12");
  EXPECT_EQ(*ParsePopulationName("populations/7", "name"), 7);
  EXPECT_EQ(*ParsePopulationName("7", "name"), 7);
  EXPECT_EQ(*ParseGenomeName("genomes/123456789012", "genome"), 123456789012);
}

TEST(NamesTest, RejectsMalformedNamesNamingTheField) {
  for (const char* bad :
       {"", "populations/", "populations/0", "populations/-3",
        "populations/7/x", "genomes/7", "populations/1e3", "populations/ 7",
        "populations/9999999999999999999999",
        "'; DROP TABLE populations; --"}) {
    const absl::StatusOr<int64_t> id = ParsePopulationName(bad, "population");
    EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(id.status().message(), HasSubstr("population")) << bad;
  }
  const std::string nul("populations/\0x", 14);
  EXPECT_THAT(ParsePopulationName(nul, "name").status().message(),
              HasSubstr("\\x00"));
  EXPECT_THAT(
      ParseGenomeName(std::string(5000, 'x'), "parent").status().message(),
      HasSubstr("..."));
}

}  // namespace
}  // namespace evo::service

#include "server/service/page_token.h"

#include <bit>
#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

TEST(PageTokenTest, RoundTripsThePositionExactly) {
  for (double fitness : {0.0, -0.0, 1.0 / 3.0, -12.5, 1e-300,
                         std::numeric_limits<double>::denorm_min()}) {
    const std::string token = EncodePageToken("query", {42, fitness});
    const absl::StatusOr<PagePosition> p = DecodePageToken(token, "query");
    ASSERT_TRUE(p.ok()) << p.status();
    EXPECT_EQ(p->last_id, 42);
    EXPECT_EQ(std::bit_cast<uint64_t>(p->last_fitness),
              std::bit_cast<uint64_t>(fitness));
  }
}

TEST(PageTokenTest, RejectsForeignAndMalformedTokens) {
  const std::string token = EncodePageToken("query a", {42, 0.5});
  EXPECT_THAT(DecodePageToken(token, "query b").status().message(),
              HasSubstr("another query"));
  for (const std::string& bad :
       {std::string("x"), std::string("!!!"), std::string("MTo"), token + "A",
        std::string(10000, 'A'), std::string("\0\0", 2)}) {
    const absl::StatusOr<PagePosition> p = DecodePageToken(bad, "query a");
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
}

TEST(PageTokenTest, PageStartIdIsZeroForTheFirstPage) {
  EXPECT_EQ(*PageStartId("", "sessions"), 0);
  EXPECT_EQ(*PageStartId(EncodePageToken("sessions", {.last_id = 41}),
                         "sessions"),
            41);
  const absl::Status foreign =
      PageStartId(EncodePageToken("populations", {.last_id = 41}), "sessions")
          .status();
  EXPECT_EQ(foreign.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(PageStartId("!!", "sessions").status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace evo::service

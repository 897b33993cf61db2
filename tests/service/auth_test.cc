// The token helpers of server/service/auth.h.
#include "server/service/auth.h"

#include <string>

#include "gtest/gtest.h"

namespace evo::service {
namespace {

TEST(TokenSha256Test, IsTheStandardDigestInLowercaseHex) {
  EXPECT_EQ(TokenSha256("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(TokenSha256(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(NewTokenTest, IsPrefixedBase64UrlOf32RandomBytes) {
  absl::StatusOr<std::string> a = NewToken();
  absl::StatusOr<std::string> b = NewToken();
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_NE(*a, *b);
  ASSERT_EQ(a->size(), 4u + 43u);  // "evo_" + ceil(32 * 4 / 3) unpadded
  EXPECT_EQ(a->substr(0, 4), "evo_");
  for (const char c : a->substr(4)) {
    EXPECT_TRUE((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                (c >= '0' && c <= '9') || c == '-' || c == '_')
        << c;
  }
}

TEST(NewJoinCodeTest, Is128RandomBitsAs32HexDigits) {
  absl::StatusOr<std::string> a = NewJoinCode();
  absl::StatusOr<std::string> b = NewJoinCode();
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_NE(*a, *b);
  ASSERT_EQ(a->size(), 32u);
  for (const char c : *a) {
    EXPECT_TRUE((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')) << c;
  }
}

// RandomBytes covers every byte value over a few kilobytes (a stuck or
// truncated generator would not).
TEST(RandomBytesTest, GivesEveryByteValue) {
  absl::StatusOr<std::string> bytes = RandomBytes(8192);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  ASSERT_EQ(bytes->size(), 8192u);
  bool seen[256] = {};
  for (const char c : *bytes) seen[static_cast<unsigned char>(c)] = true;
  int values = 0;
  for (bool s : seen) values += s;
  EXPECT_EQ(values, 256);  // missing one has probability 256 * e^-32
  EXPECT_TRUE(RandomBytes(0)->empty());
}

}  // namespace
}  // namespace evo::service

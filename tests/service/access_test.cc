// The access rules of server/service/access.h, without a server.
#include "server/service/access.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::service {
namespace {

using ::testing::HasSubstr;

storage::PopulationRecord Population(const std::string& owner,
                                     storage::Visibility visibility) {
  storage::PopulationRecord p;
  p.id = 7;
  p.owner = owner;
  p.visibility = visibility;
  return p;
}

TEST(AccessTest, TheOwnerMayDoEverything) {
  for (storage::Visibility v :
       {storage::Visibility::kPrivate, storage::Visibility::kPublic}) {
    const storage::PopulationRecord p = Population("alice", v);
    EXPECT_TRUE(CanRead(Caller{"alice"}, p).ok());
    EXPECT_TRUE(CanWrite(Caller{"alice"}, p, "evolve").ok());
  }
}

TEST(AccessTest, APrivatePopulationIsNotFoundForOthers) {
  const storage::PopulationRecord p =
      Population("alice", storage::Visibility::kPrivate);
  for (const absl::Status& s :
       {CanRead(Caller{"bob"}, p), CanWrite(Caller{"bob"}, p, "evolve")}) {
    EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
    EXPECT_EQ(s.message(), "population 7 does not exist");
  }
}

TEST(AccessTest, APublicPopulationIsReadOnlyForOthers) {
  const storage::PopulationRecord p =
      Population("alice", storage::Visibility::kPublic);
  EXPECT_TRUE(CanRead(Caller{"bob"}, p).ok());
  const absl::Status s = CanWrite(Caller{"bob"}, p, "evolve");
  EXPECT_EQ(s.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(s.message(), "only its owner (alice) can evolve populations/7");
}

// Owner "" (made in single-user mode) and the anonymous caller (that mode):
// everything is allowed.
TEST(AccessTest, SingleUserModeAllowsEverything) {
  const storage::PopulationRecord unowned =
      Population("", storage::Visibility::kPrivate);
  EXPECT_TRUE(CanWrite(Caller{"bob"}, unowned, "evolve").ok());
  const storage::PopulationRecord alices =
      Population("alice", storage::Visibility::kPrivate);
  EXPECT_TRUE(CanWrite(Caller{""}, alices, "evolve").ok());
}

}  // namespace
}  // namespace evo::service

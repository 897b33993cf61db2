// Users (API token hashes) in the store, and (SQLite) the admin entry
// points that write them with or without a store holding the database.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;

// A distinct valid hash per seed character.
std::string Hash(char c) { return std::string(64, c); }

class UsersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = FreshDatabase();
    absl::StatusOr<std::unique_ptr<Store>> store = OpenTestStore(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  std::string path_;
  std::unique_ptr<Store> store_;
};

TEST_F(UsersTest, AddedUserIsFoundByItsTokenHash) {
  absl::StatusOr<UserRecord> added = store_->AddUser("alice", Hash('a'));
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_EQ(added->name, "alice");
  EXPECT_GT(added->created_ms, 0);
  EXPECT_FALSE(added->revoked_ms.has_value());
  absl::StatusOr<UserRecord> found = store_->FindUserByTokenHash(Hash('a'));
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(found->name, "alice");
  EXPECT_EQ(found->token_sha256, Hash('a'));
  EXPECT_EQ(found->created_ms, added->created_ms);
  EXPECT_EQ(store_->FindUserByTokenHash(Hash('b')).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(UsersTest, AddingAnExistingUserIsAlreadyExists) {
  ASSERT_TRUE(store_->AddUser("alice", Hash('a')).ok());
  EXPECT_EQ(store_->AddUser("alice", Hash('b')).status().code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_TRUE(store_->FindUserByTokenHash(Hash('a')).ok());
  EXPECT_FALSE(store_->FindUserByTokenHash(Hash('b')).ok());
}

TEST_F(UsersTest, RevokedTokenIsNotFoundAndReAddingGivesANewToken) {
  ASSERT_TRUE(store_->AddUser("alice", Hash('a')).ok());
  ASSERT_TRUE(store_->RevokeUser("alice").ok());
  EXPECT_EQ(store_->FindUserByTokenHash(Hash('a')).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_TRUE(store_->RevokeUser("alice").ok());  // already revoked: no change
  ASSERT_TRUE(store_->AddUser("alice", Hash('c')).ok());
  EXPECT_FALSE(store_->FindUserByTokenHash(Hash('a')).ok());
  absl::StatusOr<UserRecord> found = store_->FindUserByTokenHash(Hash('c'));
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_FALSE(found->revoked_ms.has_value());
}

TEST_F(UsersTest, RevokingAMissingUserIsNotFound) {
  const absl::Status status = store_->RevokeUser("nobody");
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(status.message(), "user nobody does not exist");
}

TEST_F(UsersTest, BadNamesAndHashesAreInvalid) {
  for (const std::string& name :
       {std::string(), std::string(65, 'x'), std::string("a b"),
        std::string("al/ice"), std::string("\xce\xbb")}) {
    EXPECT_EQ(store_->AddUser(name, Hash('a')).status().code(),
              absl::StatusCode::kInvalidArgument)
        << name;
  }
  EXPECT_TRUE(store_->AddUser(std::string(64, 'x'), Hash('a')).ok());
  EXPECT_TRUE(store_->AddUser("A-z_0.9", Hash('b')).ok());
  for (const std::string& hash :
       {std::string(63, 'a'), std::string(64, 'A'), std::string(64, 'g')}) {
    EXPECT_EQ(store_->AddUser("bob", hash).status().code(),
              absl::StatusCode::kInvalidArgument)
        << hash;
  }
  // Another user's hash.
  EXPECT_EQ(store_->AddUser("bob", Hash('a')).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(UsersTest, PopulationOwnerIsStored) {
  PopulationRecord p = SamplePopulation();
  p.owner = "alice";
  absl::StatusOr<PopulationRecord> created = store_->CreatePopulation(p, {});
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(store_->GetPopulation(created->id)->owner, "alice");
  absl::StatusOr<PopulationRecord> anonymous =
      store_->CreatePopulation(SamplePopulation(), {});
  ASSERT_TRUE(anonymous.ok());
  EXPECT_EQ(store_->GetPopulation(anonymous->id)->owner, "");
}

TEST_F(UsersTest, PopulationVisibilityIsStoredAndDefaultsToPrivate) {
  PopulationRecord p = SamplePopulation();
  EXPECT_EQ(p.visibility, Visibility::kPrivate);
  p.visibility = Visibility::kPublic;
  absl::StatusOr<PopulationRecord> created = store_->CreatePopulation(p, {});
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(store_->GetPopulation(created->id)->visibility,
            Visibility::kPublic);
  p.visibility = Visibility::kMembers;
  created = store_->CreatePopulation(p, {});
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(store_->GetPopulation(created->id)->visibility,
            Visibility::kMembers);
  p.visibility = static_cast<Visibility>(7);
  const absl::Status bad = store_->CreatePopulation(p, {}).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument) << bad;
  EXPECT_THAT(bad.message(), HasSubstr("visibility 7"));
}

// A viewer sees its own populations, public ones and those without an owner,
// page by page; viewer "" sees every one.
TEST_F(UsersTest, ListPopulationsShowsAViewerWhatItMaySee) {
  struct Made {
    std::string owner;
    Visibility visibility;
    bool bob_sees;
  };
  const Made made[] = {{"alice", Visibility::kPrivate, false},
                       {"bob", Visibility::kPrivate, true},
                       {"alice", Visibility::kPublic, true},
                       {"", Visibility::kPrivate, true},
                       {"alice", Visibility::kPrivate, false},
                       {"carol", Visibility::kPublic, true}};
  std::vector<int64_t> all;
  std::vector<int64_t> bobs;
  for (const Made& m : made) {
    PopulationRecord p = SamplePopulation();
    p.owner = m.owner;
    p.visibility = m.visibility;
    absl::StatusOr<PopulationRecord> created = store_->CreatePopulation(p, {});
    ASSERT_TRUE(created.ok()) << created.status();
    all.push_back(created->id);
    if (m.bob_sees) bobs.push_back(created->id);
  }
  auto listed = [&](const std::string& viewer) {
    std::vector<int64_t> ids;
    for (int64_t after = 0;;) {
      const std::vector<PopulationRecord> page =
          store_->ListPopulations(after, 2, viewer).value();
      if (page.empty()) return ids;
      for (const PopulationRecord& p : page) ids.push_back(p.id);
      after = page.back().id;
    }
  };
  EXPECT_EQ(listed("bob"), bobs);
  EXPECT_EQ(listed(""), all);
  EXPECT_EQ(store_->ListPopulations(0, 100).value().size(), all.size());
  EXPECT_EQ(listed("alice").size(), 5u);
}

// The store holds the lock file: the admin functions write beside it, and the
// store sees the change at once.
// The SQLite admin entry points (server/storage/sqlite_store.h).
#ifndef EVO_STORE_TEST_POSTGRES
TEST_F(UsersTest, AdminWritesBesideAnOpenStore) {
  absl::StatusOr<UserRecord> added = AdminAddUser(path_, "alice", Hash('a'));
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_EQ(store_->FindUserByTokenHash(Hash('a'))->name, "alice");
  EXPECT_EQ(AdminAddUser(path_, "alice", Hash('b')).status().code(),
            absl::StatusCode::kAlreadyExists);
  ASSERT_TRUE(AdminRevokeUser(path_, "alice").ok());
  EXPECT_EQ(store_->FindUserByTokenHash(Hash('a')).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(AdminRevokeUser(path_, "bob").code(), absl::StatusCode::kNotFound);
  // The store's own writes still work after the admin's.
  EXPECT_TRUE(store_->AddUser("bob", Hash('b')).ok());
}

// No store holds the database: the admin functions open the full store
// (creating and migrating a new file).
TEST(UsersAdminTest, AdminOpensTheStoreWhenNoneHoldsIt) {
  const std::string path = FreshDatabasePath();
  ASSERT_TRUE(AdminAddUser(path, "alice", Hash('a')).ok());
  ASSERT_TRUE(AdminAddUser(path, "bob", Hash('b')).ok());
  ASSERT_TRUE(AdminRevokeUser(path, "bob").ok());
  absl::StatusOr<std::unique_ptr<Store>> store = OpenSqliteStore(path);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->FindUserByTokenHash(Hash('a'))->name, "alice");
  EXPECT_FALSE((*store)->FindUserByTokenHash(Hash('b')).ok());
}

// A server that has not migrated its database to users yet holds the lock: the
// admin functions refuse rather than migrate under it.
TEST(UsersAdminTest, AdminRefusesAnOldSchemaHeldByAServer) {
  const std::string path = FreshDatabasePath();
  ASSERT_TRUE(OpenSqliteStore(path).ok());  // created, then closed
  {
    RawDb raw(path);
    raw.Exec("DELETE FROM schema_migrations WHERE version >= 2");
  }
  const int fd = open(path.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);  // as a running server would
  const absl::Status added = AdminAddUser(path, "alice", Hash('a')).status();
  EXPECT_EQ(added.code(), absl::StatusCode::kFailedPrecondition) << added;
  EXPECT_THAT(std::string(added.message()), HasSubstr("schema version 1"));
  EXPECT_EQ(AdminRevokeUser(path, "alice").code(),
            absl::StatusCode::kFailedPrecondition);
  close(fd);
}

#endif  // EVO_STORE_TEST_POSTGRES

}  // namespace
}  // namespace evo::storage::testing

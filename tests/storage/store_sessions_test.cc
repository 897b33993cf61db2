// Breeding sessions, votes and picks in the store.
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;

// The i-th voter of ConcurrentVotesAreEachCountedOnce. StrCat rather than
// "u" + std::to_string(i): GCC 12 at -O3 inlines that operator+ into a
// basic_string::insert and reports a bogus -Wrestrict on its memcpy.
std::string Voter(int i) { return absl::StrCat("u", i); }

class SessionsTest : public SessionStoreTest {
 protected:
  SessionRecord NewSession(const std::string& code = "code1") {
    SessionRecord s;
    s.population_id = population_.id;
    s.owner = "alice";
    s.join_code = code;
    s.vote_weight = 3;
    s.picks_only = false;
    s.brood_size = 4;
    const SessionRecord created = store_->CreateSession(s).value();
    for (const char* user : {"bob", "carol"}) {
      EXPECT_TRUE(
          store_->SetSessionMember(created.id, {user, SessionRole::kBreeder})
              .ok());
    }
    return store_->GetSession(created.id).value();
  }
};

TEST_F(SessionsTest, CreateSessionMakesTheOwnerABreederAndSetsBreeding) {
  const SessionRecord s = NewSession();
  EXPECT_GE(s.id, 1);
  ASSERT_EQ(s.members.size(), 3u);
  EXPECT_EQ(s.members[0].user, "alice");
  EXPECT_EQ(s.members[0].role, SessionRole::kBreeder);
  const PopulationRecord p = store_->GetPopulation(population_.id).value();
  EXPECT_EQ(p.breeding.vote_weight, 3);
  EXPECT_FALSE(p.breeding.picks_only);
  EXPECT_EQ(store_->FindSessionByJoinCode("code1")->id, s.id);
  EXPECT_EQ(store_->FindSessionByJoinCode("nope").status().code(),
            absl::StatusCode::kNotFound);
  SessionRecord again = s;
  EXPECT_EQ(store_->CreateSession(again).status().code(),
            absl::StatusCode::kAlreadyExists);
  again.join_code = "other";
  again.population_id = 99;
  EXPECT_EQ(store_->CreateSession(again).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_THAT(store_->GetSession(77).status().message(),
              HasSubstr("session 77 does not exist"));
}

TEST_F(SessionsTest, MembersNeedAnExistingUserAndTheOwnerStaysABreeder) {
  const SessionRecord s = NewSession();
  const SessionRecord with =
      store_->SetSessionMember(s.id, {"bob", SessionRole::kWatcher}).value();
  ASSERT_EQ(with.members.size(), 3u);
  EXPECT_EQ(with.members[1].user, "bob");
  EXPECT_EQ(with.members[1].role, SessionRole::kWatcher);
  EXPECT_EQ(store_->SetSessionMember(s.id, {"bob", SessionRole::kBreeder})
                ->members[1]
                .role,
            SessionRole::kBreeder);
  EXPECT_THAT(store_->SetSessionMember(s.id, {"zed", SessionRole::kBreeder})
                  .status()
                  .message(),
              HasSubstr("user zed does not exist"));
  EXPECT_EQ(store_->SetSessionMember(s.id, {"alice", SessionRole::kWatcher})
                .status()
                .code(),
            absl::StatusCode::kFailedPrecondition);
}

// The join code admits newcomers as breeders, returns a leaver's own role,
// and never readmits a member the owner removed; an invitation does.
TEST_F(SessionsTest, JoiningByCodeRemembersRolesAndRemovals) {
  const SessionRecord s = NewSession();
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"carol", SessionRole::kWatcher}).ok());
  ASSERT_TRUE(store_->RemoveSessionMember(s.id, "carol", "carol").ok());
  const SessionRecord back =
      store_->JoinSessionByCode("code1", "carol").value();
  EXPECT_EQ(back.members.size(), 3u);
  for (const SessionMember& m : back.members) {
    if (m.user == "carol") {
      EXPECT_EQ(m.role, SessionRole::kWatcher);
    }
  }
  // A member joining again changes nothing.
  EXPECT_EQ(store_->JoinSessionByCode("code1", "carol")->members.size(), 3u);

  ASSERT_TRUE(store_->RemoveSessionMember(s.id, "bob", "alice").ok());
  const absl::Status refused =
      store_->JoinSessionByCode("code1", "bob").status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(refused.message(),
            absl::StrCat("the owner removed bob from session ", s.id,
                         "; only an invitation brings bob back"));
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kBreeder}).ok());
  ASSERT_TRUE(store_->RemoveSessionMember(s.id, "bob", "bob").ok());
  EXPECT_TRUE(store_->JoinSessionByCode("code1", "bob").ok());

  EXPECT_EQ(store_->JoinSessionByCode("nope", "bob").status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->JoinSessionByCode("code1", "zed").status().code(),
            absl::StatusCode::kNotFound);
  // Deleting the session takes its departures with it.
  ASSERT_TRUE(store_->DeleteSession(s.id).ok());
}

TEST_F(SessionsTest, ARotatedJoinCodeReplacesTheOldOne) {
  const SessionRecord s = NewSession("code1");
  const SessionRecord other = NewSession("code2");
  EXPECT_EQ(store_->SetSessionJoinCode(s.id, "code2").status().code(),
            absl::StatusCode::kAlreadyExists);
  const SessionRecord rotated =
      store_->SetSessionJoinCode(s.id, "code3").value();
  EXPECT_EQ(rotated.join_code, "code3");
  EXPECT_EQ(rotated.members.size(), 3u);
  EXPECT_EQ(store_->FindSessionByJoinCode("code1").status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->FindSessionByJoinCode("code3")->id, s.id);
  EXPECT_EQ(store_->FindSessionByJoinCode("code2")->id, other.id);
  EXPECT_EQ(store_->SetSessionJoinCode(999, "code9").status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(SessionsTest, VotesReplaceWithdrawAndSurviveARestart) {
  const SessionRecord s = NewSession();
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[0], "bob", 1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[0], "bob", -1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[0], "carol", -1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[1], "carol", 1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[1], "carol", 0).ok());
  ASSERT_TRUE(store_->SetPick(s.id, genomes_[2], "bob", true).ok());
  ASSERT_TRUE(store_->SetPick(s.id, genomes_[3], "bob", true).ok());
  ASSERT_TRUE(store_->SetPick(s.id, genomes_[3], "bob", false).ok());
  EXPECT_EQ(store_->SetVote(s.id, genomes_[0], "bob", 2).code(),
            absl::StatusCode::kInvalidArgument);
  Open();
  const std::vector<Ballot> ballots =
      store_->ListBallots(population_.id, 0).value();
  ASSERT_EQ(ballots.size(), 3u);
  EXPECT_EQ(ballots[0].genome_id, genomes_[0]);
  EXPECT_EQ(ballots[0].user, "bob");
  EXPECT_EQ(ballots[0].value, -1);
  EXPECT_EQ(ballots[1].user, "carol");
  EXPECT_EQ(ballots[1].value, -1);
  EXPECT_EQ(ballots[2].genome_id, genomes_[2]);
  EXPECT_TRUE(ballots[2].picked);
  EXPECT_EQ(ballots[2].value, 0);
  EXPECT_EQ(store_->GetSession(s.id)->join_code, "code1");
}

TEST_F(SessionsTest, BreedingSeesPointsAndPicksAndOldGenerationsAreClosed) {
  const SessionRecord s = NewSession();
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[1], "alice", 1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[1], "bob", 1).ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[2], "carol", -1).ok());
  ASSERT_TRUE(store_->SetPick(s.id, genomes_[3], "carol", true).ok());
  std::vector<EvaluationOutcome> outcomes;
  for (int64_t id : genomes_) outcomes.push_back(DoneOutcome(id, 1));
  ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
  std::vector<GenomeRecord> seen;
  const auto breed = [&](const PopulationRecord&,
                         const std::vector<GenomeRecord>& done) {
    seen = done;
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  ASSERT_EQ(store_->AdvanceGeneration(population_.id, 0, breed)->size(), 4u);
  ASSERT_EQ(seen.size(), 4u);
  EXPECT_EQ(seen[0].points, 0);
  EXPECT_EQ(seen[1].points, 2);
  EXPECT_EQ(seen[2].points, -1);
  EXPECT_FALSE(seen[2].picked);
  EXPECT_TRUE(seen[3].picked);
  const absl::Status late = store_->SetVote(s.id, genomes_[0], "bob", 1);
  EXPECT_EQ(late.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(late.message(), HasSubstr("not in the current generation 1"));
}

TEST_F(SessionsTest, ConcurrentVotesAreEachCountedOnce) {
  const SessionRecord s = NewSession();
  constexpr int kUsers = 40;
  for (int i = 0; i < kUsers; ++i) {
    const std::string user = Voter(i);
    std::string hash(64, 'e');
    hash.replace(0, std::to_string(i).size(), std::to_string(i));
    ASSERT_TRUE(store_->AddUser(user, hash).ok());
    ASSERT_TRUE(
        store_->SetSessionMember(s.id, {user, SessionRole::kBreeder}).ok());
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < kUsers; ++i) {
    threads.emplace_back([&, i] {
      const std::string user = Voter(i);
      for (int64_t id : genomes_) {
        ASSERT_TRUE(store_->SetVote(s.id, id, user, -1).ok());
        ASSERT_TRUE(store_->SetVote(s.id, id, user, i % 2 ? 1 : -1).ok());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  const std::vector<Ballot> ballots =
      store_->ListBallots(population_.id, 0).value();
  ASSERT_EQ(ballots.size(), genomes_.size() * kUsers);
  int sum = 0;
  for (const Ballot& b : ballots) sum += b.value;
  EXPECT_EQ(sum, 0);
}

TEST_F(SessionsTest, AdvanceNowNeedsTheExpectedCompleteGeneration) {
  const auto breed = [](const PopulationRecord&,
                        const std::vector<GenomeRecord>&) {
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  const absl::Status busy =
      store_->AdvanceNow(population_.id, 0, breed).status();
  EXPECT_EQ(busy.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(busy.message(),
              HasSubstr("generation 0 is still being evaluated"));
  std::vector<EvaluationOutcome> outcomes;
  for (int64_t id : genomes_) outcomes.push_back(DoneOutcome(id, 1));
  ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
  constexpr int kCallers = 8;
  std::vector<absl::Status> results(kCallers);
  std::vector<std::thread> threads;
  for (int i = 0; i < kCallers; ++i) {
    threads.emplace_back([&, i] {
      results[i] = store_->AdvanceNow(population_.id, 0, breed).status();
    });
  }
  for (std::thread& t : threads) t.join();
  int won = 0;
  for (const absl::Status& r : results) {
    if (r.ok()) {
      ++won;
      continue;
    }
    EXPECT_EQ(r.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(r.message(), HasSubstr("the current generation is 1"));
  }
  EXPECT_EQ(won, 1);
  const PopulationRecord p = store_->GetPopulation(population_.id).value();
  EXPECT_EQ(p.generation, 1);
  EXPECT_EQ(p.target_generation, 1);
}

}  // namespace
}  // namespace evo::storage::testing

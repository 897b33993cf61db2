// Session events, leaving and deleting sessions, the MEMBERS visibility and
// the gallery in the store.
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;

class SharingTest : public SessionStoreTest {
 protected:
  SessionRecord NewSession(const std::string& code = "code1") {
    SessionRecord s;
    s.population_id = population_.id;
    s.owner = "alice";
    s.join_code = code;
    return store_->CreateSession(s).value();
  }

  std::vector<SessionEvent> Events(int64_t session, int64_t after = 0) {
    return store_->ListSessionEvents(session, after, 1000).value();
  }
};

TEST_F(SharingTest, EveryChangeRecordsItsEventInOrderAndTheySurviveARestart) {
  const SessionRecord s = NewSession();
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kWatcher}, "alice")
          .ok());
  // The same role again changes nothing and records nothing.
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kWatcher}, "alice")
          .ok());
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kBreeder}, "alice")
          .ok());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[1], "bob", -1).ok());
  ASSERT_TRUE(store_->SetPick(s.id, genomes_[2], "alice", true).ok());
  ASSERT_TRUE(store_->RemoveSessionMember(s.id, "bob", "bob").ok());
  std::vector<EvaluationOutcome> outcomes;
  for (int64_t id : genomes_) outcomes.push_back(DoneOutcome(id, 1));
  ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
  const auto breed = [](const PopulationRecord&,
                        const std::vector<GenomeRecord>&) {
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  ASSERT_TRUE(store_->AdvanceNow(population_.id, 0, breed, "alice").ok());
  Open();
  const std::vector<SessionEvent> events = Events(s.id);
  ASSERT_EQ(events.size(), 7u);
  const SessionEventKind kinds[] = {
      SessionEventKind::kCreated,     SessionEventKind::kJoined,
      SessionEventKind::kRoleChanged, SessionEventKind::kVote,
      SessionEventKind::kPick,        SessionEventKind::kLeft,
      SessionEventKind::kAdvanced};
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].kind, kinds[i]) << i;
    EXPECT_EQ(events[i].session_id, s.id);
    if (i > 0) {
      EXPECT_GT(events[i].id, events[i - 1].id);
    }
  }
  EXPECT_EQ(events[1].subject, "bob");
  EXPECT_EQ(events[1].actor, "alice");
  EXPECT_EQ(events[1].role, SessionRole::kWatcher);
  EXPECT_EQ(events[3].actor, "bob");
  EXPECT_EQ(events[3].genome_id, genomes_[1]);
  EXPECT_EQ(events[3].value, -1);
  EXPECT_EQ(events[4].value, 1);
  EXPECT_EQ(events[5].subject, "bob");
  EXPECT_EQ(events[6].actor, "alice");
  EXPECT_EQ(events[6].generation, 1);
  EXPECT_EQ(events[5].generation, 0);
  EXPECT_EQ(Events(s.id, events[4].id).size(), 2u);
  EXPECT_EQ(store_->LastSessionEventId(s.id).value(), events.back().id);
  // Bob's vote stays, attributed, after he left.
  EXPECT_EQ(store_->ListBallots(population_.id, 0)->size(), 2u);
}

TEST_F(SharingTest, EvolveBreedingIsAnAdvancedEventOfEverySession) {
  const SessionRecord a = NewSession("a");
  const SessionRecord b = NewSession("b");
  std::vector<EvaluationOutcome> outcomes;
  for (int64_t id : genomes_) outcomes.push_back(DoneOutcome(id, 1));
  ASSERT_TRUE(store_->RecordOutcomes(outcomes).ok());
  const auto breed = [](const PopulationRecord&,
                        const std::vector<GenomeRecord>&) {
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  ASSERT_EQ(store_->AdvanceGeneration(population_.id, 0, breed)->size(), 4u);
  for (const SessionRecord& s : {a, b}) {
    const std::vector<SessionEvent> events = Events(s.id);
    ASSERT_EQ(events.size(), 2u);
    EXPECT_EQ(events[1].kind, SessionEventKind::kAdvanced);
    EXPECT_EQ(events[1].actor, "");
    EXPECT_EQ(events[1].generation, 1);
  }
}

TEST_F(SharingTest, OnlyBreedersVoteAndTheRoleIsCheckedInTheWrite) {
  const SessionRecord s = NewSession();
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kWatcher}).ok());
  const absl::Status watcher = store_->SetVote(s.id, genomes_[0], "bob", 1);
  EXPECT_EQ(watcher.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_THAT(watcher.message(), HasSubstr("bob is not a breeder"));
  EXPECT_EQ(store_->SetPick(s.id, genomes_[0], "carol", true).code(),
            absl::StatusCode::kPermissionDenied);
  EXPECT_TRUE(store_->ListBallots(population_.id, 0)->empty());
  EXPECT_EQ(Events(s.id).size(), 2u);  // created, joined: no vote event
}

TEST_F(SharingTest, LeavingRemovingListingAndDeleting) {
  const SessionRecord s = NewSession("a");
  const SessionRecord other = NewSession("b");
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kBreeder}).ok());
  EXPECT_EQ(store_->ListSessions("bob", 0, 10)->size(), 1u);
  EXPECT_EQ(store_->ListSessions("alice", 0, 10)->size(), 2u);
  EXPECT_EQ(store_->ListSessions("", s.id, 10)->size(), 1u);
  EXPECT_TRUE(store_->ListSessions("carol", 0, 10)->empty());
  EXPECT_TRUE(store_->IsSessionMember(population_.id, "bob").value());
  EXPECT_FALSE(store_->IsSessionMember(population_.id, "carol").value());
  const absl::Status owner =
      store_->RemoveSessionMember(s.id, "alice", "alice").status();
  EXPECT_EQ(owner.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(owner.message(), HasSubstr("delete the session"));
  EXPECT_EQ(store_->RemoveSessionMember(s.id, "bob", "alice")->members.size(),
            1u);
  EXPECT_THAT(
      store_->RemoveSessionMember(s.id, "bob", "alice").status().message(),
      HasSubstr("bob is not a member of session"));
  EXPECT_FALSE(store_->IsSessionMember(population_.id, "bob").value());
  ASSERT_TRUE(store_->SetVote(s.id, genomes_[0], "alice", 1).ok());
  ASSERT_TRUE(store_->DeleteSession(s.id).ok());
  EXPECT_EQ(store_->GetSession(s.id).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->ListSessionEvents(s.id, 0, 10).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->DeleteSession(s.id).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->ListBallots(population_.id, 0)->size(), 1u);
  EXPECT_TRUE(store_->GetSession(other.id).ok());
}

TEST_F(SharingTest, ASessionSharesAPrivatePopulationWithItsMembers) {
  EXPECT_EQ(population_.visibility, Visibility::kPrivate);
  const SessionRecord s = NewSession();
  EXPECT_EQ(store_->GetPopulation(population_.id)->visibility,
            Visibility::kMembers);
  EXPECT_TRUE(store_->ListPopulations(0, 10, "bob")->empty());
  ASSERT_TRUE(
      store_->SetSessionMember(s.id, {"bob", SessionRole::kWatcher}).ok());
  EXPECT_EQ(store_->ListPopulations(0, 10, "bob")->size(), 1u);
  const absl::Status to_private =
      store_->SetVisibility(population_.id, Visibility::kPrivate).status();
  EXPECT_EQ(to_private.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(to_private.message(), HasSubstr("1 breeding session"));
  EXPECT_EQ(
      store_->SetVisibility(population_.id, Visibility::kPublic)->visibility,
      Visibility::kPublic);
  ASSERT_TRUE(store_->DeleteSession(s.id).ok());
  EXPECT_EQ(
      store_->SetVisibility(population_.id, Visibility::kPrivate)->visibility,
      Visibility::kPrivate);
  Open();
  EXPECT_EQ(store_->GetPopulation(population_.id)->visibility,
            Visibility::kPrivate);
  EXPECT_EQ(store_->SetVisibility(99, Visibility::kPublic).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(SharingTest, PublishListFindAndUnpublish) {
  const absl::Status pending =
      store_->Publish(genomes_[0], "too soon", "bob").status();
  EXPECT_EQ(pending.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(pending.message(), HasSubstr("not evaluated yet"));
  ASSERT_TRUE(store_
                  ->RecordOutcomes({DoneOutcome(genomes_[0], 2.5),
                                    DoneOutcome(genomes_[1], 1.5),
                                    FailedOutcome(genomes_[2], "boom")})
                  .ok());
  EXPECT_THAT(store_->Publish(genomes_[2], "t", "bob").status().message(),
              HasSubstr("failed its evaluation"));
  const GalleryEntry first =
      store_->Publish(genomes_[0], "The \"hopper\"; DROP", "bob").value();
  EXPECT_EQ(first.title, "The \"hopper\"; DROP");
  EXPECT_EQ(first.publisher, "bob");
  EXPECT_EQ(first.genome.id, genomes_[0]);
  EXPECT_EQ(first.genome.fitness, 2.5);
  EXPECT_EQ(first.species, population_.species);
  EXPECT_GT(first.publish_time_ms, 0);
  const absl::Status twice =
      store_->Publish(genomes_[0], "x", "carol").status();
  EXPECT_EQ(twice.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_THAT(twice.message(), HasSubstr("already in the gallery as entry " +
                                         std::to_string(first.id)));
  const GalleryEntry second = store_->Publish(genomes_[1], "b", "").value();
  Open();
  const std::vector<GalleryEntry> all = store_->ListGallery(0, 10, "").value();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, second.id);  // newest first
  EXPECT_EQ(store_->ListGallery(second.id, 10, "")->size(), 1u);
  EXPECT_TRUE(store_->ListGallery(0, 10, "morph3d")->empty());
  EXPECT_EQ(store_->GetGalleryEntry(first.id)->title, first.title);
  EXPECT_EQ(store_->GetGalleryEntry(0).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->FindGalleryEntry(genomes_[1]).value(), second.id);
  EXPECT_FALSE(store_->FindGalleryEntry(genomes_[3])->has_value());
  ASSERT_TRUE(store_->Unpublish(second.id).ok());
  EXPECT_EQ(store_->Unpublish(second.id).code(), absl::StatusCode::kNotFound);
  // Deleting the population withdraws its published genomes.
  ASSERT_TRUE(store_->DeletePopulation(population_.id).ok());
  EXPECT_TRUE(store_->ListGallery(0, 10, "")->empty());
}

}  // namespace
}  // namespace evo::storage::testing

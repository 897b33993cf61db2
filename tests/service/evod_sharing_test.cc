// Sharing against a real evod with authentication on: the WatchSession event
// stream (live, resumable, and a slow watcher slowing nobody), leaving,
// removing and deleting sessions, the MEMBERS visibility, and the gallery:
// publish, branch, and lineage across populations and users. The CLI test
// runs three users as separate `evo` processes through five generations.
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/notification.h"
#include "gmock/gmock.h"
#include "tests/service/sessions_fixture.h"

namespace evo::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class EvodSharingTest : public EvodSessionsTest {
 protected:
  // Invites `user` (who must exist) to the session with `role`.
  void Invite(client::EvoClient* owner, const v1::Session& s,
              const std::string& user, v1::SessionRole role) {
    v1::InviteToSessionRequest invite;
    invite.set_session(s.name());
    invite.set_user(user);
    invite.set_role(role);
    ASSERT_TRUE(owner->InviteToSession(invite).ok());
  }

  // Watches until `until` returns true for an event (or the stream ends);
  // returns every event but PROGRESS, and the stream's status.
  std::pair<std::vector<v1::SessionEvent>, absl::Status> Watch(
      client::EvoClient* c, const std::string& session, int64_t after,
      const std::function<bool(const v1::SessionEvent&)>& until) {
    v1::WatchSessionRequest request;
    request.set_session(session);
    request.set_after_event(after);
    std::vector<v1::SessionEvent> events;
    client::CallOptions options;
    options.timeout = absl::Seconds(60);
    absl::Status status = c->WatchSession(
        request,
        [&](const v1::SessionEvent& e) {
          if (e.kind() != v1::PROGRESS) events.push_back(e);
          return !until(e);
        },
        options);
    return {events, status};
  }

  static std::vector<v1::SessionEventKind> Kinds(
      const std::vector<v1::SessionEvent>& events) {
    std::vector<v1::SessionEventKind> kinds;
    for (const v1::SessionEvent& e : events) kinds.push_back(e.kind());
    return kinds;
  }

  v1::GalleryEntry Publish(client::EvoClient* c, const std::string& genome,
                           const std::string& title) {
    v1::PublishRequest request;
    request.set_genome(genome);
    request.set_title(title);
    absl::StatusOr<v1::GalleryEntry> entry = c->Publish(request);
    EXPECT_TRUE(entry.ok()) << entry.status();
    return entry.ok() ? *entry : v1::GalleryEntry();
  }

  absl::StatusOr<v1::Genome> GetGenome(client::EvoClient* c,
                                       const std::string& name) {
    v1::GetGenomeRequest request;
    request.set_name(name);
    return c->GetGenome(request);
  }
};

TEST_F(EvodSharingTest, WatchStreamsEveryEventLiveInOrder) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto walt = AddUser("walt");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 3);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  std::vector<v1::SessionEvent> seen;
  absl::Status watched;
  std::atomic<bool> progress_seen{false};
  absl::Notification snapshot;
  std::thread watcher([&] {
    auto events = Watch(alice.get(), s.name(), 0, [&](const auto& e) {
      if (e.kind() == v1::SNAPSHOT) snapshot.Notify();
      if (e.kind() == v1::PROGRESS) progress_seen = true;
      return e.kind() == v1::ADVANCED;
    });
    seen = events.first;
    watched = events.second;
  });
  ASSERT_TRUE(snapshot.WaitForNotificationWithTimeout(absl::Seconds(30)));
  v1::JoinSessionRequest join;
  join.set_join_code(s.join_code());
  ASSERT_TRUE(bob->JoinSession(join).ok());
  Invite(alice.get(), s, "walt", v1::WATCHER);
  WaitIdle(alice.get(), p.name());
  const v1::ListBroodResponse brood = Brood(bob.get(), s);
  const std::string genome = brood.brood(2).genome().name();
  ASSERT_TRUE(Vote(bob.get(), s, genome, 1).ok());
  EXPECT_EQ(Vote(walt.get(), s, genome, 1).code(),
            absl::StatusCode::kPermissionDenied);
  v1::PickRequest pick;
  pick.set_session(s.name());
  pick.set_genome(genome);
  pick.set_picked(true);
  ASSERT_TRUE(bob->Pick(pick).ok());
  v1::LeaveSessionRequest leave;
  leave.set_session(s.name());
  ASSERT_TRUE(walt->LeaveSession(leave).ok());
  ASSERT_TRUE(Advance(bob.get(), s, 0).ok());
  watcher.join();
  ASSERT_TRUE(watched.ok()) << watched;
  EXPECT_THAT(Kinds(seen),
              ElementsAre(v1::SNAPSHOT, v1::JOINED, v1::JOINED, v1::VOTE,
                          v1::PICK, v1::LEFT, v1::ADVANCED));
  EXPECT_EQ(seen[0].session().members_size(), 1);
  EXPECT_EQ(seen[1].subject(), "bob");
  EXPECT_EQ(seen[2].subject(), "walt");
  EXPECT_EQ(seen[2].actor(), "alice");
  EXPECT_EQ(seen[2].role(), v1::WATCHER);
  EXPECT_EQ(seen[3].actor(), "bob");
  EXPECT_EQ(seen[3].genome(), genome);
  EXPECT_EQ(seen[3].value(), 1);
  EXPECT_EQ(seen[5].subject(), "walt");
  EXPECT_EQ(seen[6].actor(), "bob");
  EXPECT_EQ(seen[6].generation(), 1);
  for (size_t i = 2; i < seen.size(); ++i) {
    EXPECT_GT(seen[i].id(), seen[i - 1].id());
  }
  EXPECT_TRUE(progress_seen.load());
  // Replaying from the first event gives the same events again, and the
  // snapshot of a fresh watch names the last one.
  auto replay = Watch(bob.get(), s.name(), seen[1].id() - 1,
                      [&](const auto& e) { return e.kind() == v1::ADVANCED; });
  ASSERT_TRUE(replay.second.ok()) << replay.second;
  ASSERT_EQ(replay.first.size(), seen.size());
  for (size_t i = 1; i < seen.size(); ++i) {
    EXPECT_EQ(replay.first[i].id(), seen[i].id());
  }
  EXPECT_EQ(replay.first[0].id(), seen.back().id());
  // Walt left: the session no longer exists for him.
  v1::WatchSessionRequest request;
  request.set_session(s.name());
  EXPECT_EQ(
      walt->WatchSession(request, [](const auto&) { return true; }).code(),
      absl::StatusCode::kNotFound);
}

TEST_F(EvodSharingTest, ASlowWatcherSlowsNobodyAndLaterGetsEverything) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 9);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  Invite(alice.get(), s, "bob", v1::BREEDER);
  WaitIdle(alice.get(), p.name());
  const v1::ListBroodResponse brood = Brood(bob.get(), s);
  // The slow watcher stops reading after the snapshot (its callback blocks),
  // so its stream backs up to the server; the fast one reads everything.
  constexpr int kVotes = 2000;
  absl::Notification release, slow_ready, fast_ready;
  std::vector<v1::SessionEvent> slow_events, fast_events;
  std::thread slow([&] {
    slow_events = Watch(alice.get(), s.name(), 0, [&](const auto& e) {
                    if (e.kind() == v1::SNAPSHOT) {
                      slow_ready.Notify();
                      release.WaitForNotification();
                    }
                    return e.kind() == v1::VOTE && e.value() == 0 &&
                           e.genome() == brood.brood(3).genome().name();
                  }).first;
  });
  std::thread fast([&] {
    fast_events = Watch(bob.get(), s.name(), 0, [&](const auto& e) {
                    if (e.kind() == v1::SNAPSHOT) fast_ready.Notify();
                    return e.kind() == v1::VOTE && e.value() == 0 &&
                           e.genome() == brood.brood(3).genome().name();
                  }).first;
  });
  ASSERT_TRUE(slow_ready.WaitForNotificationWithTimeout(absl::Seconds(30)));
  ASSERT_TRUE(fast_ready.WaitForNotificationWithTimeout(absl::Seconds(30)));
  for (int i = 0; i < kVotes - 1; ++i) {
    ASSERT_TRUE(
        Vote(bob.get(), s, brood.brood(i % 3).genome().name(), i % 2 ? 1 : -1)
            .ok())
        << i;
  }
  ASSERT_TRUE(Vote(bob.get(), s, brood.brood(3).genome().name(), 0).ok());
  // The fast watcher has every vote while the slow one is still stuck.
  fast.join();
  ASSERT_EQ(fast_events.size(), kVotes + 1u);
  EXPECT_TRUE(slow_events.empty());
  release.Notify();
  slow.join();
  ASSERT_EQ(slow_events.size(), kVotes + 1u);
  for (size_t i = 0; i < slow_events.size(); ++i) {
    EXPECT_EQ(slow_events[i].id(), fast_events[i].id()) << i;
  }
}

TEST_F(EvodSharingTest, LeavingRemovingListingAndDeletingSessions) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto carol = AddUser("carol");
  auto eve = AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 3);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  Invite(alice.get(), s, "bob", v1::BREEDER);
  Invite(alice.get(), s, "carol", v1::WATCHER);
  v1::InviteToSessionRequest odd;
  odd.set_session(s.name());
  odd.set_user("eve");
  odd.set_role(static_cast<v1::SessionRole>(9));
  const absl::Status role = alice->InviteToSession(odd).status();
  EXPECT_EQ(role.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(role.message(), HasSubstr("role 9"));
  EXPECT_EQ(bob->ListSessions({})->sessions_size(), 1);
  EXPECT_EQ(eve->ListSessions({})->sessions_size(), 0);
  v1::LeaveSessionRequest leave;
  leave.set_session(s.name());
  const absl::Status owner = alice->LeaveSession(leave).status();
  EXPECT_EQ(owner.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(owner.message(), HasSubstr("delete the session instead"));
  leave.set_user("carol");
  EXPECT_EQ(bob->LeaveSession(leave).status().code(),
            absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(eve->LeaveSession(leave).status().code(),
            absl::StatusCode::kNotFound);
  ASSERT_OK_AND_ASSIGN(removed, alice->LeaveSession(leave));
  EXPECT_EQ(removed.members_size(), 2);
  EXPECT_EQ(carol->ListSessions({})->sessions_size(), 0);
  leave.set_user("");
  ASSERT_TRUE(bob->LeaveSession(leave).ok());
  EXPECT_EQ(bob->ListSessions({})->sessions_size(), 0);
  v1::GetSessionRequest get;
  get.set_session(s.name());
  EXPECT_EQ(bob->GetSession(get).status().code(), absl::StatusCode::kNotFound);
  // A watcher of a deleted session is told so.
  absl::Notification watching;
  absl::Status watch_end;
  std::thread watcher([&] {
    watch_end = Watch(alice.get(), s.name(), 0, [&](const auto& e) {
                  if (e.kind() == v1::SNAPSHOT) watching.Notify();
                  return false;
                }).second;
  });
  ASSERT_TRUE(watching.WaitForNotificationWithTimeout(absl::Seconds(30)));
  v1::DeleteSessionRequest del;
  del.set_session(s.name());
  EXPECT_EQ(eve->DeleteSession(del).status().code(),
            absl::StatusCode::kNotFound);
  ASSERT_TRUE(alice->DeleteSession(del).ok());
  watcher.join();
  EXPECT_EQ(watch_end.code(), absl::StatusCode::kAborted) << watch_end;
  EXPECT_THAT(watch_end.message(), HasSubstr("was deleted"));
  EXPECT_EQ(alice->ListSessions({})->sessions_size(), 0);
  EXPECT_EQ(alice->GetSession(get).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(EvodSharingTest, MembersSeeAMembersPopulationAndStrangersDoNot) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto eve = AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 3);
  EXPECT_EQ(p.visibility(), v1::PRIVATE);
  WaitIdle(alice.get(), p.name());
  const std::string genome = AllGenomes(alice.get(), p.name())[0].name();
  EXPECT_EQ(GetGenome(bob.get(), genome).status().code(),
            absl::StatusCode::kNotFound);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  Invite(alice.get(), s, "bob", v1::WATCHER);
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  ASSERT_OK_AND_ASSIGN(shared, bob->GetPopulation(get));
  EXPECT_EQ(shared.visibility(), v1::MEMBERS);
  EXPECT_TRUE(GetGenome(bob.get(), genome).ok());
  v1::GetTraceRequest trace;
  trace.set_genome(genome);
  trace.set_frame_rate(5);
  EXPECT_TRUE(bob->FetchTrace(trace).ok());
  EXPECT_EQ(bob->ListPopulations({})->populations_size(), 1);
  EXPECT_EQ(eve->ListPopulations({})->populations_size(), 0);
  EXPECT_EQ(eve->GetPopulation(get).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(GetGenome(eve.get(), genome).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(eve->FetchTrace(trace).status().code(),
            absl::StatusCode::kNotFound);
  v1::MutateRequest mutate;
  mutate.set_parent(genome);
  EXPECT_EQ(bob->Mutate(mutate).status().code(),
            absl::StatusCode::kPermissionDenied);
  v1::UpdatePopulationRequest update;
  update.set_population(p.name());
  update.set_visibility(v1::PRIVATE);
  EXPECT_EQ(bob->UpdatePopulation(update).status().code(),
            absl::StatusCode::kPermissionDenied);
  const absl::Status blocked = alice->UpdatePopulation(update).status();
  EXPECT_EQ(blocked.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(blocked.message(), HasSubstr("breeding session"));
  v1::DeleteSessionRequest del;
  del.set_session(s.name());
  ASSERT_TRUE(alice->DeleteSession(del).ok());
  ASSERT_OK_AND_ASSIGN(closed, alice->UpdatePopulation(update));
  EXPECT_EQ(closed.visibility(), v1::PRIVATE);
  EXPECT_EQ(GetGenome(bob.get(), genome).status().code(),
            absl::StatusCode::kNotFound);
  update.set_visibility(v1::PUBLIC);
  ASSERT_TRUE(alice->UpdatePopulation(update).ok());
  EXPECT_TRUE(GetGenome(eve.get(), genome).ok());
}

// A WATCHER reads a MEMBERS population but cannot make its genomes public;
// the owner and a BREEDER can.
TEST_F(EvodSharingTest, OnlyOwnersAndBreedersPublishAMembersGenome) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto walt = AddUser("walt");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 6);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  Invite(alice.get(), s, "bob", v1::BREEDER);
  Invite(alice.get(), s, "walt", v1::WATCHER);
  WaitIdle(alice.get(), p.name());
  const std::vector<v1::Genome> genomes = AllGenomes(alice.get(), p.name());
  ASSERT_EQ(genomes.size(), 4u);
  ASSERT_TRUE(GetGenome(walt.get(), genomes[0].name()).ok());  // walt reads
  v1::PublishRequest publish;
  publish.set_genome(genomes[0].name());
  publish.set_title("by the watcher");
  const absl::Status watcher = walt->Publish(publish).status();
  EXPECT_EQ(watcher.code(), absl::StatusCode::kPermissionDenied) << watcher;
  EXPECT_EQ(watcher.message(),
            absl::StrCat("only the owner of ", p.name(),
                         " or a breeder in one of its sessions can publish ",
                         genomes[0].name()));
  v1::ListGalleryRequest gallery;
  EXPECT_EQ(alice->ListGallery(gallery)->entries_size(), 0);
  Publish(bob.get(), genomes[0].name(), "by the breeder");
  Publish(alice.get(), genomes[1].name(), "by the owner");
  EXPECT_EQ(alice->ListGallery(gallery)->entries_size(), 2);
}

// Voting on (or picking) a genome the caller cannot read answers exactly as
// for a genome that does not exist: no existence oracle.
TEST_F(EvodSharingTest, VotesOnUnreadableGenomesAreNotFound) {
  StartSecure();
  auto alice = AddUser("alice");
  auto eve = AddUser("eve");
  const v1::Population secret = CreatePopulation(alice.get(), "walker2d", 4, 7);
  const std::string hidden = AllGenomes(alice.get(), secret.name())[0].name();
  const v1::Population own = CreatePopulation(eve.get(), "walker2d", 4, 8);
  const v1::Session s = NewSession(eve.get(), own.name(), 1);
  const std::string missing = "genomes/999999";
  for (const std::string& genome : {hidden, missing}) {
    v1::VoteRequest vote;
    vote.set_session(s.name());
    vote.set_genome(genome);
    vote.set_value(1);
    const absl::Status voted = eve->Vote(vote).status();
    EXPECT_EQ(voted.code(), absl::StatusCode::kNotFound) << voted;
    EXPECT_EQ(voted.message(),
              absl::StrCat("genome ", genome.substr(8), " does not exist"));
    v1::PickRequest pick;
    pick.set_session(s.name());
    pick.set_genome(genome);
    pick.set_picked(true);
    const absl::Status picked = eve->Pick(pick).status();
    EXPECT_EQ(picked.code(), absl::StatusCode::kNotFound) << picked;
    EXPECT_EQ(picked.message(), voted.message());
  }
}

TEST_F(EvodSharingTest, PublishAndBranchKeepLineageAcrossUsers) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto eve = AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 6, 4);
  Evolve(alice.get(), p.name(), 1);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  Invite(alice.get(), s, "bob", v1::BREEDER);
  // Bob, a member, publishes the best of generation 1 (which has parents in
  // generation 0, all private to the session).
  v1::ListGenomesRequest best;
  best.set_population(p.name());
  best.set_generation(1);
  best.set_order(v1::BY_FITNESS);
  best.set_page_size(1);
  ASSERT_OK_AND_ASSIGN(top, bob->ListGenomes(best));
  const v1::Genome star = top.genomes(0);
  ASSERT_FALSE(star.parents().empty());
  v1::PublishRequest publish;
  publish.set_genome(star.name());
  EXPECT_EQ(bob->Publish(publish).status().code(),
            absl::StatusCode::kInvalidArgument);  // no title
  publish.set_title("Bob's \"hopper\"; DROP TABLE genomes; --");
  EXPECT_EQ(eve->Publish(publish).status().code(), absl::StatusCode::kNotFound);
  const v1::GalleryEntry entry =
      Publish(bob.get(), star.name(), publish.title());
  EXPECT_EQ(entry.title(), publish.title());
  EXPECT_EQ(entry.publisher(), "bob");
  EXPECT_EQ(entry.species(), "walker2d");
  EXPECT_EQ(entry.genome().fitness(), star.fitness());
  EXPECT_EQ(bob->Publish(publish).status().code(),
            absl::StatusCode::kAlreadyExists);
  // Eve, a stranger, sees the entry and the published genome, and nothing
  // else of the population.
  ASSERT_OK_AND_ASSIGN(gallery, eve->ListGallery({}));
  ASSERT_EQ(gallery.entries_size(), 1);
  EXPECT_EQ(gallery.entries(0).name(), entry.name());
  EXPECT_TRUE(GetGenome(eve.get(), star.name()).ok());
  EXPECT_EQ(GetGenome(eve.get(), star.parents(0)).status().code(),
            absl::StatusCode::kNotFound);
  v1::GetTraceRequest trace;
  trace.set_genome(star.name());
  trace.set_frame_rate(5);
  EXPECT_TRUE(eve->FetchTrace(trace).ok());
  v1::GetPopulationRequest get;
  get.set_name(p.name());
  EXPECT_EQ(eve->GetPopulation(get).status().code(),
            absl::StatusCode::kNotFound);
  // Eve branches it, twice with one seed: the same generation 0.
  v1::BranchRequest branch;
  branch.set_source(entry.name());
  branch.set_size(5);
  branch.set_seed(77);
  branch.set_visibility(v1::PUBLIC);
  ASSERT_OK_AND_ASSIGN(mine, eve->Branch(branch));
  ASSERT_OK_AND_ASSIGN(twin, eve->Branch(branch));
  EXPECT_EQ(mine.owner(), "eve");
  EXPECT_EQ(mine.species(), "walker2d");
  EXPECT_EQ(mine.size(), 5);
  EXPECT_EQ(mine.display_name(), "branch of " + star.name());
  WaitIdle(eve.get(), mine.name());
  const std::vector<v1::Genome> members = AllGenomes(eve.get(), mine.name());
  const std::vector<v1::Genome> twins = AllGenomes(eve.get(), twin.name());
  ASSERT_EQ(members.size(), 5u);
  EXPECT_EQ(members[0].origin(), v1::ELITE);
  EXPECT_THAT(members[0].genes(), ::testing::ElementsAreArray(star.genes()));
  EXPECT_EQ(members[0].fitness(), star.fitness());  // it replays exactly
  for (size_t i = 0; i < members.size(); ++i) {
    EXPECT_THAT(members[i].parents(), ElementsAre(star.name()));
    EXPECT_EQ(members[i].creator(), "eve");
    EXPECT_THAT(members[i].genes(),
                ::testing::ElementsAreArray(twins[i].genes()));
    if (i > 0) {
      EXPECT_EQ(members[i].origin(), v1::MUTATION);
    }
  }
  // Lineage crosses into Alice's population: Eve sees the published genome
  // only; Alice, who owns both ends, sees its parents too.
  v1::GetLineageRequest lineage;
  lineage.set_genome(members[3].name());
  lineage.set_depth(3);
  ASSERT_OK_AND_ASSIGN(eves, eve->GetLineage(lineage));
  ASSERT_EQ(eves.ancestors_size(), 1);
  EXPECT_EQ(eves.ancestors(0).name(), star.name());
  ASSERT_OK_AND_ASSIGN(alices, alice->GetLineage(lineage));
  ASSERT_GT(alices.ancestors_size(), 1);
  EXPECT_EQ(alices.ancestors(0).name(), star.name());
  EXPECT_EQ(alices.ancestors(1).name(), star.parents(0));
  // Branching a genome the caller cannot read is NOT_FOUND; unpublishing is
  // for the publisher or the owner.
  branch.set_source(star.parents(0));
  EXPECT_EQ(eve->Branch(branch).status().code(), absl::StatusCode::kNotFound);
  v1::UnpublishRequest unpublish;
  unpublish.set_entry(entry.name());
  EXPECT_EQ(eve->Unpublish(unpublish).status().code(),
            absl::StatusCode::kPermissionDenied);
  ASSERT_TRUE(alice->Unpublish(unpublish).ok());
  EXPECT_EQ(GetGenome(eve.get(), star.name()).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(eve->ListGallery({})->entries_size(), 0);
}

TEST_F(EvodSharingTest, EventsAndTheGallerySurviveARestart) {
  StartSecure();
  auto alice = AddUser("alice");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 3);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  WaitIdle(alice.get(), p.name());
  const v1::ListBroodResponse brood = Brood(alice.get(), s);
  ASSERT_TRUE(Vote(alice.get(), s, brood.brood(1).genome().name(), 1).ok());
  Publish(alice.get(), brood.brood(1).genome().name(), "first");
  auto before =
      Watch(alice.get(), s.name(), 0, [](const auto&) { return true; });
  ASSERT_EQ(before.first.size(), 1u);
  server_->Kill();
  server_.reset();
  StartSecure();
  alice = ConnectAs("alice");
  auto after =
      Watch(alice.get(), s.name(), 0, [](const auto&) { return true; });
  ASSERT_EQ(after.first.size(), 1u);
  EXPECT_EQ(after.first[0].id(), before.first[0].id());
  auto replay = Watch(alice.get(), s.name(), 1,
                      [](const auto& e) { return e.kind() == v1::VOTE; });
  EXPECT_THAT(Kinds(replay.first), ElementsAre(v1::SNAPSHOT, v1::VOTE));
  EXPECT_EQ(alice->ListGallery({})->entries(0).title(), "first");
}

// Three users, each command a separate `evo` process: a session, five
// generations of votes and advances, the replayed event log, then publish,
// gallery and branch.
TEST_F(EvodSharingTest, ThreeCliUsersBreedFiveGenerationsPublishAndBranch) {
  StartSecure();
  auto alice = AddUser("alice");
  AddUser("bob");
  AddUser("carol");
  AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 6);
  CommandResult created = Evo("alice", {"session", "create", p.name()});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const std::string code =
      created.out.substr(created.out.find("join code ") + 10, 32);
  for (const char* user : {"bob", "carol"}) {
    ASSERT_EQ(Evo(user, {"session", "join", code}).exit_code, 0);
  }
  const std::vector<std::string> users = {"alice", "bob", "carol"};
  for (int generation = 0; generation < 5; ++generation) {
    ASSERT_EQ(Evo("alice", {"watch", p.name()}).exit_code, 0);
    CommandResult shown =
        Evo("bob", {"--json", "session", "show", "sessions/1"});
    ASSERT_EQ(shown.exit_code, 0) << shown.err;
    const v1::Session s = [] {
      v1::Session session;
      session.set_name("sessions/1");
      return session;
    }();
    const v1::ListBroodResponse brood = Brood(alice.get(), s);
    ASSERT_EQ(brood.generation(), generation);
    for (size_t u = 0; u < users.size(); ++u) {
      CommandResult voted = Evo(
          users[u], {"session", "vote", "1",
                     brood.brood(static_cast<int>(u)).genome().name(), "+1"});
      ASSERT_EQ(voted.exit_code, 0) << voted.err;
    }
    CommandResult advanced =
        Evo(users[generation % 3], {"session", "advance", "1", "--generation",
                                    std::to_string(generation)});
    ASSERT_EQ(advanced.exit_code, 0) << advanced.err;
  }
  ASSERT_EQ(Evo("alice", {"watch", p.name()}).exit_code, 0);
  // The whole log, replayed by a watcher process: created, 2 joins, then 3
  // votes and an advance per generation.
  CommandResult log =
      Evo("carol", {"--json", "session", "watch", "1", "--after", "0",
                    "--no-progress", "--max-events", "0"});
  EXPECT_EQ(log.exit_code, 2);  // --max-events must be at least 1
  log = Evo("carol", {"session", "watch", "1", "--after", "1", "--no-progress",
                      "--max-events", "22"});
  ASSERT_EQ(log.exit_code, 0) << log.err;
  EXPECT_EQ(std::count(log.out.begin(), log.out.end(), '\n'), 23);
  EXPECT_THAT(log.out, HasSubstr("joined carol as breeder"));
  EXPECT_THAT(log.out, HasSubstr("vote carol +1"));
  EXPECT_THAT(log.out, HasSubstr("advanced by alice to generation 4"));
  EXPECT_THAT(log.out, HasSubstr("advanced by bob to generation 5"));
  // Publish, gallery, branch.
  const std::string best = [&] {
    v1::ListGenomesRequest request;
    request.set_population(p.name());
    request.set_generation(5);
    request.set_order(v1::BY_FITNESS);
    request.set_page_size(1);
    return alice->ListGenomes(request)->genomes(0).name();
  }();
  CommandResult published =
      Evo("carol", {"publish", best, "--title", "five generations"});
  ASSERT_EQ(published.exit_code, 0) << published.err;
  EXPECT_THAT(published.out, HasSubstr("as gallery/1"));
  CommandResult gallery = Evo("eve", {"gallery"});
  ASSERT_EQ(gallery.exit_code, 0) << gallery.err;
  EXPECT_THAT(gallery.out, HasSubstr("five generations"));
  EXPECT_THAT(gallery.out, HasSubstr(best));
  CommandResult branched = Evo(
      "eve", {"--json", "branch", "gallery/1", "--size", "3", "--seed", "5"});
  ASSERT_EQ(branched.exit_code, 0) << branched.err;
  EXPECT_THAT(branched.out, HasSubstr("\"owner\":\"eve\""));
  CommandResult lineage =
      Evo("eve", {"genome", "lineage", "genomes/1", "--depth", "1"});
  EXPECT_EQ(lineage.exit_code, 1);  // alice's generation 0: not eve's to see
  EXPECT_THAT(lineage.err, HasSubstr("NOT_FOUND"));
}

}  // namespace
}  // namespace evo::testing

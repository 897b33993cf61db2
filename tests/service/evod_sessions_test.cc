// Breeding sessions against real evod processes with authentication on: users
// from `evod user add`, each with its own connection, voting on and advancing
// one population; roles, concurrency, restarts and the effect of votes.
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "tests/service/sessions_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

TEST_F(EvodSessionsTest, ThreeUsersBreedFiveGenerationsWithVotes) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto carol = AddUser("carol");
  auto walt = AddUser("walt");
  auto eve = AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 6, 5);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  EXPECT_FALSE(s.join_code().empty());
  v1::JoinSessionRequest join;
  join.set_join_code(s.join_code());
  ASSERT_TRUE(bob->JoinSession(join).ok());
  v1::InviteToSessionRequest invite;
  invite.set_session(s.name());
  invite.set_user("carol");
  ASSERT_TRUE(alice->InviteToSession(invite).ok());
  invite.set_user("walt");
  invite.set_role(v1::WATCHER);
  ASSERT_OK_AND_ASSIGN(invited, alice->InviteToSession(invite));
  EXPECT_EQ(invited.members_size(), 4);
  v1::GetSessionRequest get;
  get.set_session(s.name());
  EXPECT_TRUE(bob->GetSession(get)->join_code().empty());
  EXPECT_EQ(eve->GetSession(get).status().code(), absl::StatusCode::kNotFound);
  std::vector<client::EvoClient*> breeders = {alice.get(), bob.get(),
                                              carol.get()};
  for (int generation = 0; generation < 5; ++generation) {
    WaitIdle(alice.get(), p.name());
    const v1::ListBroodResponse brood = Brood(bob.get(), s);
    ASSERT_EQ(brood.generation(), generation);
    ASSERT_EQ(brood.brood_size(), 6);
    for (size_t u = 0; u < breeders.size(); ++u) {
      ASSERT_TRUE(Vote(breeders[u], s, brood.brood(u).genome().name(), 1).ok());
      ASSERT_TRUE(
          Vote(breeders[u], s, brood.brood(5).genome().name(), -1).ok());
    }
    const absl::Status watcher =
        Vote(walt.get(), s, brood.brood(0).genome().name(), 1);
    EXPECT_EQ(watcher.code(), absl::StatusCode::kPermissionDenied);
    const v1::ListBroodResponse tallied = Brood(carol.get(), s);
    EXPECT_EQ(tallied.brood(0).points(), 1);
    EXPECT_EQ(tallied.brood(5).down_votes(), 3);
    EXPECT_EQ(tallied.brood(2).my_vote(), 1);
    EXPECT_EQ(tallied.brood(0).my_vote(), 0);
    ASSERT_OK_AND_ASSIGN(advanced,
                         Advance(breeders[generation % 3], s, generation));
    EXPECT_EQ(advanced.generation(), generation + 1);
    if (generation == 0) {
      const absl::Status late =
          Vote(bob.get(), s, brood.brood(0).genome().name(), 1);
      EXPECT_EQ(late.code(), absl::StatusCode::kFailedPrecondition);
      EXPECT_THAT(late.message(), HasSubstr("current generation 1"));
    }
  }
  EXPECT_EQ(WaitIdle(alice.get(), p.name()).generation(), 5);
}

TEST_F(EvodSessionsTest, FiftyConcurrentVotersAndTwoAdvances) {
  StartSecure();
  auto alice = AddUser("alice");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 9);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  constexpr int kVoters = 50;
  std::vector<std::unique_ptr<client::EvoClient>> voters;
  v1::JoinSessionRequest join;
  join.set_join_code(s.join_code());
  for (int i = 0; i < kVoters; ++i) {
    voters.push_back(AddUser(absl::StrCat("voter", i)));
    ASSERT_TRUE(voters.back()->JoinSession(join).ok());
  }
  const v1::ListBroodResponse brood = Brood(alice.get(), s);
  ASSERT_EQ(brood.brood_size(), 4);
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < kVoters; ++i) {
    threads.emplace_back([&, i] {
      for (int g = 0; g < 4; ++g) {
        if (!Vote(voters[i].get(), s, brood.brood(g).genome().name(), -1)
                 .ok() ||
            !Vote(voters[i].get(), s, brood.brood(g).genome().name(),
                  g % 2 == 0 ? 1 : -1)
                 .ok()) {
          ++failures;
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  const v1::ListBroodResponse tallied = Brood(alice.get(), s);
  for (int g = 0; g < 4; ++g) {
    EXPECT_EQ(tallied.brood(g).up_votes(), g % 2 == 0 ? kVoters : 0);
    EXPECT_EQ(tallied.brood(g).down_votes(), g % 2 == 0 ? 0 : kVoters);
  }

  // The votes survive a restart.
  server_->Stop();
  StartSecure();
  alice = ConnectAs("alice");
  EXPECT_EQ(Brood(alice.get(), s).brood(0).up_votes(), kVoters);

  WaitIdle(alice.get(), p.name());
  auto bob = ConnectAs("voter0");
  absl::StatusOr<v1::Session> first, second;
  std::thread a([&] { first = Advance(alice.get(), s, 0); });
  std::thread b([&] { second = Advance(bob.get(), s, 0); });
  a.join();
  b.join();
  EXPECT_NE(first.ok(), second.ok());
  const absl::Status lost = first.ok() ? second.status() : first.status();
  EXPECT_EQ(lost.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(lost.message(), HasSubstr("the current generation is 1"));
}

TEST_F(EvodSessionsTest, VotesMakeAnEliteOfTheWorst) {
  StartSecure();
  auto alice = AddUser("alice");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 8, 3);
  const v1::Session s = NewSession(alice.get(), p.name(), 100);
  WaitIdle(alice.get(), p.name());
  const v1::ListBroodResponse brood = Brood(alice.get(), s);
  int worst = 0;
  for (int i = 0; i < brood.brood_size(); ++i) {
    if (brood.brood(i).genome().fitness() <
        brood.brood(worst).genome().fitness()) {
      worst = i;
    }
  }
  const std::string chosen = brood.brood(worst).genome().name();
  ASSERT_TRUE(Vote(alice.get(), s, chosen, 1).ok());
  ASSERT_TRUE(Advance(alice.get(), s, 0).ok());
  bool elite = false;
  for (const v1::Genome& g : AllGenomes(alice.get(), p.name())) {
    if (g.generation() == 1 && g.index() == 0) {
      ASSERT_EQ(g.parents_size(), 1);
      elite = g.parents(0) == chosen;
    }
  }
  EXPECT_TRUE(elite) << "the voted genome " << chosen << " is not elite 0";
}

// Mixed mode: an automatic Evolve run breeds with the session's votes too.
TEST_F(EvodSessionsTest, EvolveCountsTheVotes) {
  StartSecure();
  auto alice = AddUser("alice");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 8, 4);
  const v1::Session s = NewSession(alice.get(), p.name(), 100);
  WaitIdle(alice.get(), p.name());
  const v1::ListBroodResponse brood = Brood(alice.get(), s);
  int worst = 0;
  int best = 0;
  for (int i = 0; i < brood.brood_size(); ++i) {
    const double fitness = brood.brood(i).genome().fitness();
    if (fitness < brood.brood(worst).genome().fitness()) worst = i;
    if (fitness > brood.brood(best).genome().fitness()) best = i;
  }
  ASSERT_NE(worst, best);
  const std::string chosen = brood.brood(worst).genome().name();
  ASSERT_TRUE(Vote(alice.get(), s, chosen, 1).ok());
  EXPECT_EQ(Evolve(alice.get(), p.name(), 1).generation(), 1);
  std::string elite;
  for (const v1::Genome& g : AllGenomes(alice.get(), p.name())) {
    if (g.generation() == 1 && g.index() == 0 && g.parents_size() == 1) {
      elite = g.parents(0);
    }
  }
  EXPECT_EQ(elite, chosen);
}

TEST_F(EvodSessionsTest, TheCliBreedsInASession) {
  StartSecure();
  auto alice = AddUser("alice");
  AddUser("bob");
  AddUser("walt");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 2);
  CommandResult created = Evo("alice", {"session", "create", p.name()});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const size_t at = created.out.find("join code ");
  ASSERT_NE(at, std::string::npos) << created.out;
  const std::string code = created.out.substr(at + 10, 32);
  CommandResult joined = Evo("bob", {"session", "join", code});
  ASSERT_EQ(joined.exit_code, 0) << joined.err;
  EXPECT_THAT(joined.out, HasSubstr("bob breeder"));
  EXPECT_THAT(joined.out, Not(HasSubstr("join code")));
  ASSERT_EQ(Evo("alice", {"session", "invite", "sessions/1", "walt", "--role",
                          "watcher"})
                .exit_code,
            0);
  WaitIdle(alice.get(), p.name());
  const v1::Session s = [&] {
    v1::Session session;
    session.set_name("sessions/1");
    return session;
  }();
  const std::string genome = Brood(alice.get(), s).brood(1).genome().name();
  CommandResult voted = Evo("bob", {"session", "vote", "1", genome, "+1"});
  EXPECT_EQ(voted.exit_code, 0) << voted.err;
  EXPECT_EQ(voted.out, absl::StrCat("voted +1 on ", genome, " in sessions/1\n"));
  CommandResult down = Evo("alice", {"session", "vote", "1", genome, "-1"});
  EXPECT_EQ(down.exit_code, 0) << down.err;
  CommandResult twice = Evo("alice", {"session", "vote", "1", genome, "+2"});
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_THAT(twice.err, StartsWith("evo: VALUE is \"+2\"; it must be +1, -1"));
  CommandResult picked = Evo("bob", {"session", "pick", "1", genome});
  EXPECT_EQ(picked.exit_code, 0) << picked.err;
  EXPECT_EQ(picked.out, absl::StrCat("picked ", genome, " in sessions/1\n"));
  CommandResult watcher = Evo("walt", {"session", "vote", "1", genome, "+1"});
  EXPECT_EQ(watcher.exit_code, 1);
  EXPECT_THAT(watcher.err, HasSubstr("PERMISSION_DENIED"));
  CommandResult shown = Evo("bob", {"session", "show", "1"});
  ASSERT_EQ(shown.exit_code, 0) << shown.err;
  EXPECT_THAT(shown.out, HasSubstr(genome));
  CommandResult shown_json = Evo("bob", {"--json", "session", "show", "1"});
  ASSERT_EQ(shown_json.exit_code, 0) << shown_json.err;
  EXPECT_EQ(std::count(shown_json.out.begin(), shown_json.out.end(), '\n'), 1);
  EXPECT_THAT(shown_json.out, StartsWith("{\"session\":{\"name\":\"sessions/1\""));
  EXPECT_THAT(shown_json.out, HasSubstr("},\"brood\":[{\"genome\":{"));
  EXPECT_EQ(Brood(alice.get(), s).brood(1).up_votes(), 1);
  EXPECT_EQ(Brood(alice.get(), s).brood(1).down_votes(), 1);
  EXPECT_EQ(Brood(alice.get(), s).brood(1).picks(), 1);
  // Without --generation, the current one.
  CommandResult advanced = Evo("bob", {"session", "advance", "1"});
  EXPECT_EQ(advanced.exit_code, 0) << advanced.err;
  EXPECT_THAT(advanced.out,
              StartsWith("advanced sessions/1 from generation 0 to 1\n"));
  CommandResult again =
      Evo("bob", {"session", "advance", "1", "--generation", "0"});
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.err, HasSubstr("the current generation is 1"));
}

// The join code cannot undo the owner's decisions: a watcher who leaves and
// rejoins is still a watcher, a removed member cannot rejoin by code (only an
// invitation brings it back), and a rotated code stops working at once.
TEST_F(EvodSessionsTest, TheJoinCodeCannotUndoTheOwnersDecisions) {
  StartSecure();
  auto alice = AddUser("alice");
  auto bob = AddUser("bob");
  auto walt = AddUser("walt");
  auto eve = AddUser("eve");
  const v1::Population p = CreatePopulation(alice.get(), "walker2d", 4, 3);
  const v1::Session s = NewSession(alice.get(), p.name(), 1);
  v1::JoinSessionRequest join;
  join.set_join_code(s.join_code());
  ASSERT_TRUE(bob->JoinSession(join).ok());
  v1::InviteToSessionRequest invite;
  invite.set_session(s.name());
  invite.set_user("walt");
  invite.set_role(v1::WATCHER);
  ASSERT_TRUE(alice->InviteToSession(invite).ok());
  WaitIdle(alice.get(), p.name());
  const std::string genome = Brood(alice.get(), s).brood(0).genome().name();

  // walt leaves and rejoins: still a watcher.
  v1::LeaveSessionRequest leave;
  leave.set_session(s.name());
  ASSERT_TRUE(walt->LeaveSession(leave).ok());
  ASSERT_OK_AND_ASSIGN(rejoined, walt->JoinSession(join));
  for (const v1::SessionMember& m : rejoined.members()) {
    if (m.user() == "walt") {
      EXPECT_EQ(m.role(), v1::WATCHER);
    }
  }
  EXPECT_EQ(Vote(walt.get(), s, genome, 1).code(),
            absl::StatusCode::kPermissionDenied);

  // alice removes bob: the code no longer lets him in; an invitation does.
  v1::LeaveSessionRequest remove;
  remove.set_session(s.name());
  remove.set_user("bob");
  ASSERT_TRUE(alice->LeaveSession(remove).ok());
  const absl::Status refused = bob->JoinSession(join).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kPermissionDenied) << refused;
  EXPECT_EQ(refused.message(),
            "the owner removed bob from session 1; only an invitation brings "
            "bob back");
  v1::GetSessionRequest get;
  get.set_session(s.name());
  EXPECT_EQ(bob->GetSession(get).status().code(), absl::StatusCode::kNotFound);
  invite.set_user("bob");
  invite.set_role(v1::BREEDER);
  ASSERT_TRUE(alice->InviteToSession(invite).ok());
  EXPECT_TRUE(Vote(bob.get(), s, genome, 1).ok());
  // Leaving on his own, bob may come back by code as the breeder he was.
  ASSERT_TRUE(bob->LeaveSession(leave).ok());
  ASSERT_TRUE(bob->JoinSession(join).ok());
  EXPECT_TRUE(Vote(bob.get(), s, genome, -1).ok());

  // Only the owner rotates the code; the old one then admits nobody.
  v1::RotateJoinCodeRequest rotate;
  rotate.set_session(s.name());
  EXPECT_EQ(bob->RotateJoinCode(rotate).status().code(),
            absl::StatusCode::kPermissionDenied);
  ASSERT_OK_AND_ASSIGN(rotated, alice->RotateJoinCode(rotate));
  ASSERT_EQ(rotated.join_code().size(), 32u);
  EXPECT_NE(rotated.join_code(), s.join_code());
  EXPECT_EQ(eve->JoinSession(join).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(rotated.members_size(), 3);  // alice, walt, bob stay
  CommandResult cli = Evo("alice", {"session", "rotate-code", "1"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const size_t at = cli.out.find("join code ");
  ASSERT_NE(at, std::string::npos) << cli.out;
  const std::string newest = cli.out.substr(at + 10, 32);
  EXPECT_NE(newest, rotated.join_code());
  join.set_join_code(rotated.join_code());
  EXPECT_EQ(eve->JoinSession(join).status().code(), absl::StatusCode::kNotFound);
  join.set_join_code(newest);
  EXPECT_TRUE(eve->JoinSession(join).ok());
}

}  // namespace
}  // namespace evo::testing

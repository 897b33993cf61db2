// Several coordinators on one PostgreSQL database (pg_coordination.h): leases
// taken, renewed, expired and taken over; the fence on the engine's writes;
// the change feed; and the coordinator lock's shared and exclusive modes.
#include "server/storage/pg_coordination.h"

#include <libpq-fe.h>

#include <algorithm>
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/pg_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::UnorderedElementsAre;

constexpr absl::Duration kLease = absl::Milliseconds(400);

std::unique_ptr<Store> OpenShared(const std::string& db,
                                  const std::string& name) {
  PostgresStoreOptions options;
  options.connections = 2;
  options.coordinator = name;
  options.lease_time = kLease;
  absl::StatusOr<std::unique_ptr<Store>> store = OpenPostgresStore(db, options);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

// A population of 4 pending genomes; their ids in `genomes`.
int64_t PendingPopulation(Store& store, std::vector<int64_t>* genomes) {
  const PopulationRecord p =
      store.CreatePopulation(SamplePopulation(), SampleGeneration(4)).value();
  const std::vector<GenomeRecord> unfinished =
      store.ListUnfinished(p.id).value();
  for (const GenomeRecord& g : unfinished) genomes->push_back(g.id);
  return p.id;
}

// pg_trigger.tgenabled of the change trigger on genomes: "O" on, "D" off.
std::string ChangeTriggerState(const std::string& db) {
  PGconn* conn = PQconnectdb(db.c_str());
  PGresult* r = PQexec(conn,
                       "SELECT tgenabled FROM pg_trigger WHERE tgname = "
                       "'genomes_inserted'");
  std::string state = PQntuples(r) == 1 ? PQgetvalue(r, 0, 0) : "";
  PQclear(r);
  PQfinish(conn);
  return state;
}

// Reads the feed until a call returns no `everything` (the first does).
Changes NextChanges(Coordination& c, absl::Duration timeout) {
  for (;;) {
    absl::StatusOr<Changes> changes = c.WaitForChanges(timeout);
    EXPECT_TRUE(changes.ok()) << changes.status();
    if (!changes.ok() || !changes->everything) {
      return changes.ok() ? *changes : Changes();
    }
  }
}

// Two coordinators, a and b, on a fresh database.
class PostgresCoordinationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db = FreshDatabase();
    a = OpenShared(db, "a");
    b = OpenShared(db, "b");
    ASSERT_NE(a, nullptr);
    ASSERT_NE(b, nullptr);
    ca = GetPostgresCoordination(*a);
    cb = GetPostgresCoordination(*b);
    ASSERT_NE(ca, nullptr);
    ASSERT_NE(cb, nullptr);
  }

  std::string db;
  std::unique_ptr<Store> a, b;
  Coordination* ca = nullptr;
  Coordination* cb = nullptr;
};

TEST_F(PostgresCoordinationTest, OneHolderAtATimeUntilTheLeaseExpires) {
  EXPECT_EQ(ca->name(), "a");
  EXPECT_EQ(ca->lease_time(), kLease);
  std::vector<int64_t> genomes;
  const int64_t p = PendingPopulation(*a, &genomes);

  EXPECT_TRUE(ca->Claim(p).value());
  EXPECT_TRUE(ca->Claim(p).value());  // ours already: extended
  EXPECT_FALSE(cb->Claim(p).value());
  EXPECT_FALSE(cb->Claim(p + 1000).value());  // no such population
  EXPECT_THAT(cb->ClaimOrphans().value(), IsEmpty());
  // Renewed, the lease outlives its first term.
  absl::SleepFor(kLease / 2);
  EXPECT_THAT(ca->Renew({p}).value(), ElementsAre(p));
  absl::SleepFor(kLease / 2 + absl::Milliseconds(50));
  EXPECT_THAT(cb->ClaimOrphans().value(), IsEmpty());
  EXPECT_TRUE(a->MarkRunning(genomes).ok());

  // Not renewed, it expires, and the population has work: b takes it over.
  absl::SleepFor(kLease + absl::Milliseconds(100));
  EXPECT_THAT(cb->ClaimOrphans().value(), ElementsAre(p));
  // a learns at its next renewal that it lost the lease...
  EXPECT_THAT(ca->Renew({p}).value(), IsEmpty());
  EXPECT_FALSE(ca->Claim(p).value());
  // ... and its engine writes for the population are refused, changing
  // nothing, while b's go through.
  const absl::Status outcomes =
      a->RecordOutcomes({DoneOutcome(genomes[0], 1.5)});
  EXPECT_EQ(outcomes.code(), absl::StatusCode::kAborted) << outcomes;
  EXPECT_THAT(outcomes.message(), HasSubstr("coordinator a"));
  EXPECT_EQ(a->MarkRunning({genomes[1]}).code(), absl::StatusCode::kAborted);
  EXPECT_EQ(a->GetGenome(genomes[0]).value().state, GenomeState::kRunning);
  EXPECT_TRUE(b->RecordOutcomes({DoneOutcome(genomes[0], 1.5)}).ok());
  EXPECT_EQ(b->GetGenome(genomes[0]).value().state, GenomeState::kDone);
  // The API's writes are anyone's: a still adds genomes to the population.
  EXPECT_TRUE(a->AddGenomes(p, {SampleGenome(4)}).ok());
}

TEST_F(PostgresCoordinationTest, BreedingIsFencedToo) {
  std::vector<int64_t> genomes;
  const int64_t p = PendingPopulation(*a, &genomes);
  ASSERT_TRUE(a->AddTargetGenerations(p, 1).ok());
  ASSERT_TRUE(cb->Claim(p).value());
  std::vector<EvaluationOutcome> outcomes;
  for (const int64_t id : genomes) outcomes.push_back(DoneOutcome(id, 1));
  ASSERT_TRUE(b->RecordOutcomes(outcomes).ok());
  const auto breed = [](const PopulationRecord&,
                        const std::vector<GenomeRecord>&) {
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  const absl::StatusOr<std::vector<GenomeRecord>> by_a =
      a->AdvanceGeneration(p, 0, breed);
  EXPECT_EQ(by_a.status().code(), absl::StatusCode::kAborted);
  EXPECT_EQ(a->GetPopulation(p).value().generation, 0);
  EXPECT_EQ(b->AdvanceGeneration(p, 0, breed).value().size(), 4u);
}

// A writer that stalls inside its transaction (here a breeder that sleeps for
// two lease times; in life SIGSTOP or a frozen machine) holds the writer lock
// for half a lease at most: the server ends its idle session, the others
// write meanwhile, and the stalled write runs again when it wakes.
TEST_F(PostgresCoordinationTest, AStalledWriterDoesNotHoldUpTheOthers) {
  std::vector<int64_t> genomes;
  const int64_t p = PendingPopulation(*a, &genomes);
  const int64_t q = PendingPopulation(*a, &genomes);
  ASSERT_TRUE(a->AddTargetGenerations(p, 1).ok());
  ASSERT_TRUE(ca->Claim(p).value());
  std::vector<EvaluationOutcome> outcomes;
  for (size_t i = 0; i < 4; ++i) outcomes.push_back(DoneOutcome(genomes[i], 1));
  ASSERT_TRUE(a->RecordOutcomes(outcomes).ok());
  std::atomic<int> calls{0};
  std::atomic<bool> stall_over{false};
  std::atomic<bool> breeding{false};
  const auto breed = [&](const PopulationRecord&,
                         const std::vector<GenomeRecord>&) {
    if (calls.fetch_add(1) == 0) {
      breeding = true;
      absl::SleepFor(2 * kLease);
      stall_over = true;
    }
    return absl::StatusOr<std::vector<NewGenome>>(SampleGeneration(4));
  };
  absl::StatusOr<std::vector<GenomeRecord>> bred;
  std::thread stalled([&] { bred = a->AdvanceGeneration(p, 0, breed); });
  while (!breeding) absl::SleepFor(absl::Milliseconds(5));
  // b writes while a's transaction is stalled.
  EXPECT_TRUE(cb->Claim(q).value());
  EXPECT_FALSE(stall_over.load());
  stalled.join();
  ASSERT_TRUE(bred.ok()) << bred.status();
  EXPECT_EQ(bred->size(), 4u);
  EXPECT_EQ(calls.load(), 2);  // the stalled attempt was rolled back
  EXPECT_EQ(b->GetPopulation(p).value().generation, 1);
}

// A coordinator that stops reading its feed (frozen) would pin every later
// notification in the server's shared queue, which refuses NOTIFY once full:
// the server ends its idle listener after a lease. A live one keeps its
// session however quiet the database is.
TEST_F(PostgresCoordinationTest, AFrozenFeedIsEndedAndALiveOneKept) {
  const std::string listening =
      "SELECT COUNT(*)::text FROM pg_stat_activity WHERE datname = "
      "current_database() AND query LIKE 'SET idle_session_timeout%'";
  ASSERT_TRUE(ca->WaitForChanges(absl::Milliseconds(10)).value().everything);
  ASSERT_TRUE(cb->WaitForChanges(absl::Milliseconds(10)).value().everything);
  PGconn* admin = PQconnectdb(db.c_str());
  const auto count = [&] {
    PGresult* r = PQexec(admin, listening.c_str());
    std::string n = PQntuples(r) == 1 ? PQgetvalue(r, 0, 0) : "";
    PQclear(r);
    return n;
  };
  EXPECT_EQ(count(), "2");
  // a follows its feed for three leases; b does not call it at all.
  const absl::Time until = absl::Now() + 3 * kLease;
  while (absl::Now() < until) {
    absl::StatusOr<Changes> changes = ca->WaitForChanges(kLease / 10);
    ASSERT_TRUE(changes.ok()) << changes.status();
    EXPECT_FALSE(changes->everything);
  }
  // Only a's listener is left (its last statement is now the keepalive).
  const std::string all =
      "SELECT COUNT(*)::text FROM pg_stat_activity WHERE datname = "
      "current_database() AND (query LIKE 'SET idle_session_timeout%' OR "
      "query = 'SELECT 1')";
  PGresult* r = PQexec(admin, all.c_str());
  EXPECT_STREQ(PQgetvalue(r, 0, 0), "1");
  PQclear(r);
  PQfinish(admin);
  // b finds its feed gone, and says anything may have changed.
  absl::StatusOr<Changes> after = cb->WaitForChanges(absl::Milliseconds(50));
  if (!after.ok()) after = cb->WaitForChanges(absl::Milliseconds(50));
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_TRUE(after->everything);
}

TEST_F(PostgresCoordinationTest, ReleasedAndIdleLeasesAreFreeAtOnce) {
  std::vector<int64_t> genomes;
  const int64_t p = PendingPopulation(*a, &genomes);
  const int64_t q = PendingPopulation(*a, &genomes);
  ASSERT_TRUE(ca->Claim(p).value());
  ASSERT_TRUE(ca->Claim(q).value());
  // Renewing only p releases q.
  EXPECT_THAT(ca->Renew({p}).value(), ElementsAre(p));
  EXPECT_TRUE(cb->Claim(q).value());
  // b follows the feed; a stops cleanly and says so.
  NextChanges(*cb, absl::Milliseconds(10));
  ASSERT_TRUE(ca->ReleaseAll().ok());
  const Changes changes = NextChanges(*cb, absl::Seconds(5));
  EXPECT_TRUE(changes.released);
  EXPECT_THAT(changes.populations, ElementsAre(p));
  EXPECT_THAT(cb->ClaimOrphans().value(), ElementsAre(p));
}

TEST_F(PostgresCoordinationTest, TheFeedCarriesOtherCoordinatorsChanges) {
  std::vector<int64_t> genomes;
  const int64_t p = PendingPopulation(*a, &genomes);
  const int64_t q = PendingPopulation(*a, &genomes);
  // The first call (re)connects: anything may have changed.
  EXPECT_TRUE(ca->WaitForChanges(absl::Milliseconds(10)).value().everything);
  EXPECT_THAT(ca->WaitForChanges(absl::Milliseconds(50)).value().populations,
              IsEmpty());
  // Its own writes are not news to a.
  ASSERT_TRUE(a->AddTargetGenerations(p, 1).ok());
  EXPECT_THAT(ca->WaitForChanges(absl::Milliseconds(100)).value().populations,
              IsEmpty());
  // b's: genomes added to p, q's target, a session's event on q; each
  // population once.
  ASSERT_TRUE(b->AddGenomes(p, {SampleGenome(4), SampleGenome(5)}).ok());
  ASSERT_TRUE(b->AddTargetGenerations(q, 1).ok());
  SessionRecord session;
  session.population_id = q;
  session.owner = "";
  session.join_code = "JOINCODE1";
  session.brood_size = 4;
  ASSERT_TRUE(b->CreateSession(session).ok());
  std::vector<int64_t> seen;
  const absl::Time deadline = absl::Now() + absl::Seconds(5);
  while (seen.size() < 2 && absl::Now() < deadline) {
    for (const int64_t id : NextChanges(*ca, absl::Seconds(1)).populations) {
      if (std::find(seen.begin(), seen.end(), id) == seen.end()) {
        seen.push_back(id);
      }
    }
  }
  EXPECT_THAT(seen, UnorderedElementsAre(p, q));
  // A deletion is a change too.
  ASSERT_TRUE(b->DeletePopulation(q).ok());
  EXPECT_THAT(NextChanges(*ca, absl::Seconds(5)).populations, ElementsAre(q));
  // A dropped feed connection says so: everything may have changed.
  PGconn* admin = PQconnectdb(db.c_str());
  PQclear(PQexec(admin,
                 "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                 "WHERE datname = current_database() AND query LIKE "
                 "'LISTEN%'"));
  PQfinish(admin);
  absl::StatusOr<Changes> after = ca->WaitForChanges(absl::Seconds(2));
  if (!after.ok()) {
    EXPECT_EQ(after.status().code(), absl::StatusCode::kUnavailable);
    after = ca->WaitForChanges(absl::Seconds(2));
  }
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_TRUE(after->everything);
}

TEST(PostgresCoordinationModesTest,
     SharedAndExclusiveCoordinatorsRefuseEachOther) {
  const std::string db = FreshDatabase();
  {
    std::unique_ptr<Store> a = OpenShared(db, "a");
    std::unique_ptr<Store> b = OpenShared(db, "b");
    EXPECT_EQ(ChangeTriggerState(db), "O");
    const absl::StatusOr<std::unique_ptr<Store>> alone = OpenPostgresStore(db);
    EXPECT_EQ(alone.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(alone.status().message(), HasSubstr("--shared-db"));
  }
  std::unique_ptr<Store> alone = OpenPostgresStore(db).value();
  EXPECT_EQ(GetPostgresCoordination(*alone), nullptr);
  // Alone, nobody listens: the change triggers are off.
  EXPECT_EQ(ChangeTriggerState(db), "D");
  PostgresStoreOptions shared;
  shared.coordinator = "a";
  const absl::StatusOr<std::unique_ptr<Store>> refused =
      OpenPostgresStore(db, shared);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(refused.status().message(), HasSubstr("alone"));
}

TEST(PostgresCoordinationModesTest, BadSharingOptionsNameTheField) {
  const std::string db = FreshDatabase();
  PostgresStoreOptions options;
  options.coordinator = "has space";
  EXPECT_THAT(OpenPostgresStore(db, options).status().message(),
              HasSubstr("coordinator name"));
  options.coordinator = "a";
  options.lease_time = absl::Milliseconds(10);
  EXPECT_THAT(OpenPostgresStore(db, options).status().message(),
              HasSubstr("lease_time"));
  options.lease_time = absl::Seconds(1);
  options.exclusive = false;
  EXPECT_EQ(OpenPostgresStore(db, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace evo::storage::testing

// evod on a real PostgreSQL 15 (`--db postgresql://...`), against real
// processes on loopback: the lineage of a seed is exactly the SQLite store's,
// a kill -9 mid-run loses nothing and changes nothing, a second evod on the
// same database is refused, and `evod user` administers accounts beside a
// running server, counting at once. With --shared-db, several coordinators
// serve one database: any of them answers, watch streams follow a run driven
// by another, and a coordinator killed or stopped mid-run hands its run over
// with the lineage unchanged.
#include <signal.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "gmock/gmock.h"
#include "tests/service/metrics_scrape.h"
#include "tests/service/test_fixture.h"
#include "tests/storage/postgres_server.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

constexpr char kSpecies[] = "walker2d";
constexpr int kSize = 40;
constexpr uint64_t kSeed = 23;
constexpr int kGenerations = 8;

class EvodPostgresTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    absl::StatusOr<std::string> db = NewPostgresDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    sqlite_db_ = db_;
    conninfo_ = *db;
    db_ = PostgresUri(*db);
  }

  // Breeds the test's run on `c` (Evolve to the end); the population's name.
  std::string Breed(client::EvoClient* c) {
    const v1::Population p = CreatePopulation(c, kSpecies, kSize, kSeed);
    Evolve(c, p.name(), kGenerations);
    return p.name();
  }

  // The whole lineage of a finished run, checked to be whole.
  std::map<Position, Member> Finished(client::EvoClient* c,
                                      const std::string& population) {
    const std::vector<v1::Genome> genomes = AllGenomes(c, population);
    EXPECT_EQ(genomes.size(), static_cast<size_t>(kSize * (kGenerations + 1)));
    for (const v1::Genome& g : genomes) {
      EXPECT_EQ(g.state(), v1::DONE) << g.name() << " " << g.error();
    }
    return Lineage(genomes);
  }

  // The lineage the SQLite store breeds for the same seed.
  std::map<Position, Member> SqliteLineage() {
    absl::StatusOr<EvodProcess> sqlite = EvodProcess::Start(sqlite_db_, 2);
    EXPECT_TRUE(sqlite.ok()) << sqlite.status();
    if (!sqlite.ok()) return {};
    std::unique_ptr<client::EvoClient> c = Connect(sqlite->address());
    return Finished(c.get(), Breed(c.get()));
  }

  // A coordinator sharing the database (--shared-db), 1 worker: a lease
  // that lasts `lease_ms` without renewal.
  std::unique_ptr<EvodProcess> StartShared(int lease_ms) {
    absl::StatusOr<EvodProcess> started = EvodProcess::Start(
        db_, 1, {"--shared-db", "--lease-ms", std::to_string(lease_ms)});
    EXPECT_TRUE(started.ok()) << started.status();
    return started.ok() ? std::make_unique<EvodProcess>(*std::move(started))
                        : nullptr;
  }

  // Two coordinators sharing the database, and the test's population, made
  // through a (which so drives it).
  struct Pair {
    std::unique_ptr<EvodProcess> a, b;
    std::unique_ptr<client::EvoClient> ca, cb;
    v1::Population p;
  };
  bool StartPair(int lease_ms, Pair* pair) {
    pair->a = StartShared(lease_ms);
    pair->b = StartShared(lease_ms);
    if (pair->a == nullptr || pair->b == nullptr) return false;
    pair->ca = Connect(pair->a->address());
    pair->cb = Connect(pair->b->address());
    pair->p = CreatePopulation(pair->ca.get(), kSpecies, kSize, kSeed);
    return !pair->p.name().empty();
  }

  // Streams Evolve on `c` until the run ends, calling `on_progress` with
  // each message (it returns false to stop the stream).
  void EvolveWith(
      client::EvoClient* c, const std::string& population,
      const std::function<bool(const v1::EvolutionProgress&)>& on_progress) {
    v1::EvolveRequest request;
    request.set_population(population);
    request.set_generations(kGenerations);
    c->Evolve(request, on_progress).IgnoreError();  // it may end with a kill
  }

  int64_t Evaluations(client::EvoClient* c) {
    absl::StatusOr<v1::ServerStatus> status = c->GetServerStatus();
    EXPECT_TRUE(status.ok()) << status.status();
    return status.ok() ? status->evaluations_total() : -1;
  }

  std::string sqlite_db_;  // the fixture's SQLite file, for the comparison
  std::string conninfo_;   // db_ as a libpq connection string
};

TEST_F(EvodPostgresTest, BreedsTheSqliteLineageAndServesStoreMetrics) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  absl::StatusOr<EvodProcess> server =
      EvodProcess::Start(db_, 2, {"--metrics", "127.0.0.1:0"});
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = std::make_unique<EvodProcess>(*std::move(server));
  client_ = Connect(server_->address());
  EXPECT_EQ(Finished(client_.get(), Breed(client_.get())), sqlite);
  ASSERT_OK_AND_ASSIGN(status, client_->GetServerStatus());
  EXPECT_GT(status.database_bytes(), 0);
  // The store's commit latency and retries, PostgreSQL's own (no WAL frames:
  // they are SQLite's).
  const Samples samples = Scrape(MetricsHostPort(server_->metrics_url()));
  EXPECT_GT(Get(samples, "evod_store_transactions_total"), kGenerations);
  EXPECT_EQ(Get(samples, "evod_store_transaction_seconds_count"),
            Get(samples, "evod_store_transactions_total"));
  EXPECT_GE(Get(samples, "evod_store_retries_total"), 0);
  EXPECT_EQ(samples.count("evod_store_wal_frames"), 0u);
  EXPECT_GT(Get(samples, "evod_database_bytes"), 0);
  EXPECT_EQ(server_->Stop(), 0);
}

TEST_F(EvodPostgresTest, AKillMidRunLosesNothingAndKeepsTheLineage) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  StartServer();
  const v1::Population p =
      CreatePopulation(client_.get(), kSpecies, kSize, kSeed);
  v1::EvolveRequest request;
  request.set_population(p.name());
  request.set_generations(kGenerations);
  bool killed = false;
  // The stream ends with the process; its status is not the point.
  client_
      ->Evolve(request,
               [&](const v1::EvolutionProgress& progress) {
                 if (progress.generation() >= 1 && !killed) {
                   server_->Kill();
                   killed = true;
                   return false;
                 }
                 return true;
               })
      .IgnoreError();
  ASSERT_TRUE(killed);
  // The restarted server resumes the run from the database: the target, the
  // unfinished genomes.
  StartServer();
  const v1::EvolutionProgress last = WaitIdle(client_.get(), p.name());
  EXPECT_EQ(last.generation(), kGenerations);
  EXPECT_EQ(Finished(client_.get(), p.name()), sqlite);
}

// Every connection evod has to PostgreSQL dropped mid-run, twice (what a
// PostgreSQL restart or failover does to it): evod reconnects, takes its lock
// again, stores what it evaluated, and the run finishes with the lineage.
TEST_F(EvodPostgresTest, DroppedDatabaseConnectionsMidRunChangeNothing) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  StartServer();
  const v1::Population p =
      CreatePopulation(client_.get(), kSpecies, kSize, kSeed);
  const std::string conninfo = conninfo_;
  int drops = 0;
  const auto drop_all = [&] {
    const CommandResult dropped = RunCommand(
        {"/usr/bin/psql", "-qAt", conninfo, "-c",
         "SELECT COUNT(pg_terminate_backend(pid)) FROM pg_stat_activity "
         "WHERE datname = current_database() AND pid <> pg_backend_pid()"});
    EXPECT_EQ(dropped.exit_code, 0) << dropped.err;
    EXPECT_NE(dropped.out, "0\n");
    ++drops;
  };
  v1::EvolveRequest request;
  request.set_population(p.name());
  request.set_generations(kGenerations);
  // The stream may end with an error when its own reads lose the server;
  // WaitIdle below follows the run to its end either way.
  client_
      ->Evolve(request,
               [&](const v1::EvolutionProgress& progress) {
                 if (progress.generation() >= 1 + drops && drops < 2) {
                   drop_all();
                 }
                 return true;
               })
      .IgnoreError();
  EXPECT_EQ(drops, 2);
  const v1::EvolutionProgress last = WaitIdle(client_.get(), p.name());
  EXPECT_EQ(last.generation(), kGenerations);
  EXPECT_EQ(Finished(client_.get(), p.name()), sqlite);
  EXPECT_EQ(server_->Stop(), 0);
}

TEST_F(EvodPostgresTest, ASecondEvodOnTheDatabaseIsRefused) {
  StartServer();
  const CommandResult second =
      RunCommand({EvodPath(), "--db", db_, "--listen", "127.0.0.1:0",
                  "--insecure-no-auth"});
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_THAT(second.err, HasSubstr("another evod already serves this "
                                    "PostgreSQL database"));
  // The first one serves on.
  EXPECT_TRUE(client_->GetServerStatus().ok());
}

TEST_F(EvodPostgresTest, BadUrisFailClearlyWithoutShowingThePassword) {
  const CommandResult unreachable = RunCommand(
      {EvodPath(), "--db", "postgresql://evo:hunter2@%2Fnonexistent-evo/x",
       "--listen", "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(unreachable.exit_code, 1);
  EXPECT_THAT(unreachable.err, HasSubstr("UNAVAILABLE"));
  EXPECT_THAT(unreachable.err, HasSubstr("cannot connect"));
  EXPECT_THAT(unreachable.err, Not(HasSubstr("hunter2")));
  // A password in the URI is legal, but the process list shows it.
  EXPECT_THAT(unreachable.err, HasSubstr("warning: --db holds a password"));
  const CommandResult without = RunCommand(
      {EvodPath(), "--db", "postgres://evo@%2Fnonexistent-evo:5432/x",
       "--listen", "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(without.exit_code, 1);
  EXPECT_THAT(without.err, Not(HasSubstr("warning")));
}

TEST_F(EvodPostgresTest, UsersAddedBesideTheServerCountAtOnce) {
  absl::StatusOr<EvodProcess> server =
      EvodProcess::Start(db_, 1, {}, Auth::kRequired);
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = std::make_unique<EvodProcess>(*std::move(server));
  const CommandResult added =
      RunCommand({EvodPath(), "user", "add", "alice", "--db", db_});
  ASSERT_EQ(added.exit_code, 0) << added.err;
  std::string token = added.out;
  if (!token.empty() && token.back() == '\n') token.pop_back();
  EXPECT_THAT(token, StartsWith("evo_"));

  client::ChannelOptions options;
  options.bearer_token = token;
  options.default_timeout = absl::Seconds(60);
  std::unique_ptr<client::EvoClient> alice =
      client::EvoClient::Connect(server_->address(), options).value();
  EXPECT_TRUE(alice->GetServerStatus().ok());
  const v1::Population p = CreatePopulation(alice.get(), kSpecies, 4, 1);
  EXPECT_FALSE(p.name().empty());

  const CommandResult listed =
      RunCommand({EvodPath(), "user", "list", "--db", db_});
  EXPECT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_THAT(listed.out, HasSubstr("alice"));
  EXPECT_THAT(listed.err, HasSubstr("1 user in the PostgreSQL database"));

  const CommandResult revoked =
      RunCommand({EvodPath(), "user", "revoke", "alice", "--db", db_});
  EXPECT_EQ(revoked.exit_code, 0) << revoked.err;
  EXPECT_EQ(alice->GetServerStatus().status().code(),
            absl::StatusCode::kUnauthenticated);
}

// A run asked of one coordinator, on a population that another created and
// so drives: the other evaluates it all, the first streams its progress, and
// the lineage is the one a single server breeds. Work that the first adds to
// the population (a Mutate) is evaluated by the lease's holder too.
TEST_F(EvodPostgresTest, SharedCoordinatorsAnswerForEachOther) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  Pair pair;
  ASSERT_TRUE(StartPair(10000, &pair));
  auto& [a, b, ca, cb, p] = pair;
  std::set<int64_t> generations;  // of b's progress messages
  v1::EvolutionProgress last;
  EvolveWith(cb.get(), p.name(), [&](const v1::EvolutionProgress& progress) {
    generations.insert(progress.generation());
    last = progress;
    return true;
  });
  EXPECT_EQ(last.generation(), kGenerations);
  // b saw the run go on, not only its end.
  EXPECT_GT(generations.size(), 1u);
  EXPECT_EQ(Finished(cb.get(), p.name()), sqlite);
  EXPECT_EQ(Finished(ca.get(), p.name()), sqlite);
  EXPECT_EQ(Evaluations(ca.get()), kSize * (kGenerations + 1));
  EXPECT_EQ(Evaluations(cb.get()), 0);
  // Each says who it is and what it drives.
  const v1::ServerStatus status_a = ca->GetServerStatus().value();
  const v1::ServerStatus status_b = cb->GetServerStatus().value();
  EXPECT_EQ(status_a.shared().leases_held(), 1);
  EXPECT_EQ(status_b.shared().leases_held(), 0);
  EXPECT_NE(status_a.shared().coordinator(), status_b.shared().coordinator());
  EXPECT_FALSE(status_b.shared().coordinator().empty());

  v1::MutateRequest mutate;
  mutate.set_parent(last.best_genome());
  mutate.set_count(3);
  absl::StatusOr<v1::MutateResponse> children = cb->Mutate(mutate);
  ASSERT_TRUE(children.ok()) << children.status();
  WaitIdle(cb.get(), p.name());
  for (const v1::Genome& child : children->children()) {
    v1::GetGenomeRequest get;
    get.set_name(child.name());
    absl::StatusOr<v1::Genome> done = cb->GetGenome(get);
    ASSERT_TRUE(done.ok()) << done.status();
    EXPECT_EQ(done->state(), v1::DONE) << child.name();
  }
  EXPECT_EQ(Evaluations(ca.get()), kSize * (kGenerations + 1) + 3);
  EXPECT_EQ(Evaluations(cb.get()), 0);
  EXPECT_EQ(a->Stop(), 0);
  EXPECT_EQ(b->Stop(), 0);
}

// kill -9 the coordinator driving a run: once its lease expires (1 s), the
// other takes the run over and finishes it, with the same lineage.
TEST_F(EvodPostgresTest, AKilledCoordinatorsRunIsTakenOver) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  Pair pair;
  ASSERT_TRUE(StartPair(1000, &pair));
  auto& [a, b, ca, cb, p] = pair;
  bool killed = false;
  EvolveWith(ca.get(), p.name(), [&](const v1::EvolutionProgress& progress) {
    if (progress.generation() >= 2 && !killed) {
      a->Kill();
      killed = true;
      return false;
    }
    return true;
  });
  ASSERT_TRUE(killed);
  const v1::EvolutionProgress last = WaitIdle(cb.get(), p.name());
  EXPECT_EQ(last.generation(), kGenerations);
  EXPECT_EQ(Finished(cb.get(), p.name()), sqlite);
  EXPECT_GT(Evaluations(cb.get()), 0);
  EXPECT_EQ(b->Stop(), 0);
}

// A coordinator that stalls (SIGSTOP: a long pause, a partition) past its
// lease loses its run to the other. When it wakes, the store refuses what it
// still had in flight for the population (the fence), it drops its copy of
// the work, and the lineage is unchanged.
TEST_F(EvodPostgresTest, AStalledCoordinatorIsFencedOffItsLostRun) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  Pair pair;
  ASSERT_TRUE(StartPair(1000, &pair));
  auto& [a, b, ca, cb, p] = pair;
  int64_t paused_at = -1;
  bool resumed = false;
  v1::EvolutionProgress last;
  EvolveWith(cb.get(), p.name(), [&](const v1::EvolutionProgress& progress) {
    last = progress;
    if (paused_at < 0 && progress.generation() >= 2) {
      EXPECT_EQ(kill(a->pid(), SIGSTOP), 0);
      paused_at = progress.generation();
    } else if (paused_at >= 0 && !resumed &&
               progress.generation() >= paused_at + 2) {
      // b has bred generations since: it holds the run.
      EXPECT_EQ(kill(a->pid(), SIGCONT), 0);
      resumed = true;
    }
    return true;
  });
  ASSERT_GE(paused_at, 0);
  if (!resumed) kill(a->pid(), SIGCONT);
  EXPECT_TRUE(resumed);
  EXPECT_EQ(last.generation(), kGenerations);
  EXPECT_EQ(Finished(cb.get(), p.name()), sqlite);
  // Both drove part of the run, and a, awake, serves the same lineage.
  EXPECT_GT(Evaluations(ca.get()), 0);
  EXPECT_GT(Evaluations(cb.get()), 0);
  EXPECT_EQ(Finished(ca.get(), p.name()), sqlite);
  EXPECT_EQ(a->Stop(), 0);
  EXPECT_EQ(b->Stop(), 0);
}

// A coordinator stopped cleanly (a rolling restart) releases its leases, and
// the other takes its run over at once, long before the leases (60 s) would
// have expired.
TEST_F(EvodPostgresTest, AStoppedCoordinatorHandsItsRunOverAtOnce) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  Pair pair;
  ASSERT_TRUE(StartPair(60000, &pair));
  auto& [a, b, ca, cb, p] = pair;
  absl::Time stopped = absl::InfiniteFuture();
  v1::EvolutionProgress last;
  EvolveWith(cb.get(), p.name(), [&](const v1::EvolutionProgress& progress) {
    last = progress;
    if (progress.generation() >= 2 && stopped == absl::InfiniteFuture()) {
      EXPECT_EQ(a->Stop(), 0);
      stopped = absl::Now();
    }
    return true;
  });
  ASSERT_NE(stopped, absl::InfiniteFuture());
  EXPECT_EQ(last.generation(), kGenerations);
  // b's own orphan claim comes every 20 s (a third of the lease).
  EXPECT_LT(absl::Now() - stopped, absl::Seconds(15));
  EXPECT_EQ(Finished(cb.get(), p.name()), sqlite);
  EXPECT_EQ(b->Stop(), 0);
}

// Every database connection of both coordinators dropped mid-run, twice (a
// PostgreSQL restart): their writes, lease renewals and feeds reconnect, and
// the run finishes with the lineage, watched through the one not driving it.
TEST_F(EvodPostgresTest, SharedCoordinatorsRideOutDroppedConnections) {
  const std::map<Position, Member> sqlite = SqliteLineage();
  Pair pair;
  ASSERT_TRUE(StartPair(2000, &pair));
  auto& [a, b, ca, cb, p] = pair;
  const std::string conninfo = conninfo_;
  int drops = 0;
  EvolveWith(cb.get(), p.name(), [&](const v1::EvolutionProgress& progress) {
    if (progress.generation() >= 1 + 2 * drops && drops < 2) {
      const CommandResult dropped = RunCommand(
          {"/usr/bin/psql", "-qAt", conninfo, "-c",
           "SELECT COUNT(pg_terminate_backend(pid)) FROM pg_stat_activity "
           "WHERE datname = current_database() AND pid <> pg_backend_pid()"});
      EXPECT_EQ(dropped.exit_code, 0) << dropped.err;
      ++drops;
    }
    return true;
  });
  EXPECT_EQ(drops, 2);
  const v1::EvolutionProgress last = WaitIdle(cb.get(), p.name());
  EXPECT_EQ(last.generation(), kGenerations);
  EXPECT_EQ(Finished(cb.get(), p.name()), sqlite);
  EXPECT_EQ(Finished(ca.get(), p.name()), sqlite);
  EXPECT_EQ(a->Stop(), 0);
  EXPECT_EQ(b->Stop(), 0);
}

// A breeding session across coordinators: events written through one (a
// vote, an Advance) reach a WatchSession stream on the other, and the
// Advance's children are evaluated by the population's lease holder.
TEST_F(EvodPostgresTest, SessionEventsCrossCoordinators) {
  std::vector<std::unique_ptr<EvodProcess>> servers;
  for (int i = 0; i < 2; ++i) {
    absl::StatusOr<EvodProcess> started = EvodProcess::Start(
        db_, 1, {"--shared-db", "--lease-ms", "10000"}, Auth::kRequired);
    ASSERT_TRUE(started.ok()) << started.status();
    servers.push_back(std::make_unique<EvodProcess>(*std::move(started)));
  }
  const CommandResult added =
      RunCommand({EvodPath(), "user", "add", "alice", "--db", db_});
  ASSERT_EQ(added.exit_code, 0) << added.err;
  client::ChannelOptions options;
  options.bearer_token =
      std::string(absl::StripTrailingAsciiWhitespace(added.out));
  options.default_timeout = absl::Seconds(60);
  std::unique_ptr<client::EvoClient> a =
      client::EvoClient::Connect(servers[0]->address(), options).value();
  std::unique_ptr<client::EvoClient> b =
      client::EvoClient::Connect(servers[1]->address(), options).value();
  const v1::Population p = CreatePopulation(a.get(), kSpecies, 8, kSeed);
  WaitIdle(a.get(), p.name());
  v1::CreateSessionRequest create;
  create.set_population(p.name());
  absl::StatusOr<v1::Session> session = a->CreateSession(create);
  ASSERT_TRUE(session.ok()) << session.status();
  const std::string genome = AllGenomes(a.get(), p.name()).front().name();

  // b watches; everything is done through a.
  std::vector<v1::SessionEventKind> seen;
  std::thread watcher([&] {
    v1::WatchSessionRequest request;
    request.set_session(session->name());
    b->WatchSession(request, [&](const v1::SessionEvent& e) {
       if (e.kind() == v1::SNAPSHOT) {
         v1::VoteRequest vote;
         vote.set_session(session->name());
         vote.set_genome(genome);
         vote.set_value(1);
         EXPECT_TRUE(a->Vote(vote).ok());
         v1::AdvanceRequest advance;
         advance.set_session(session->name());
         advance.set_expected_generation(0);
         EXPECT_TRUE(a->Advance(advance).ok());
       }
       if (e.kind() != v1::PROGRESS) seen.push_back(e.kind());
       return e.kind() != v1::ADVANCED;
     }).IgnoreError();
  });
  watcher.join();
  EXPECT_THAT(seen,
              ::testing::ElementsAre(v1::SNAPSHOT, v1::VOTE, v1::ADVANCED));
  // The Advance went through a, the population's holder; b asked nothing.
  const v1::EvolutionProgress last = WaitIdle(b.get(), p.name());
  EXPECT_EQ(last.generation(), 1);
  for (const v1::Genome& g : AllGenomes(b.get(), p.name())) {
    EXPECT_EQ(g.state(), v1::DONE) << g.name();
  }
  EXPECT_EQ(b->GetServerStatus().value().evaluations_total(), 0);
}

TEST_F(EvodPostgresTest, SharedAndLoneCoordinatorsRefuseEachOther) {
  std::unique_ptr<EvodProcess> shared = StartShared(1000);
  ASSERT_TRUE(shared != nullptr);
  const CommandResult alone = RunCommand({EvodPath(), "--db", db_, "--listen",
                                          "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(alone.exit_code, 1);
  EXPECT_THAT(alone.err, HasSubstr("--shared-db"));
  EXPECT_EQ(shared->Stop(), 0);
  StartServer();  // alone
  const CommandResult refused =
      RunCommand({EvodPath(), "--db", db_, "--shared-db", "--listen",
                  "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_THAT(refused.err, HasSubstr("serves this PostgreSQL database alone"));
  // Flags that make no sense are refused before anything opens.
  const CommandResult sqlite =
      RunCommand({EvodPath(), "--db", sqlite_db_, "--shared-db", "--listen",
                  "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(sqlite.exit_code, 2);
  EXPECT_THAT(sqlite.err, HasSubstr("--shared-db needs a PostgreSQL"));
  const CommandResult lease =
      RunCommand({EvodPath(), "--db", db_, "--lease-ms", "5000", "--listen",
                  "127.0.0.1:0", "--insecure-no-auth"});
  EXPECT_EQ(lease.exit_code, 2);
  EXPECT_THAT(lease.err, HasSubstr("--lease-ms goes with --shared-db"));
}

}  // namespace
}  // namespace evo::testing

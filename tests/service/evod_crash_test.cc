// Crash recovery (issue 5): evod is killed with SIGKILL at a dozen random
// moments of an Evolve run and restarted on the same database each time, while
// a second client keeps making acknowledged writes (SubmitGenomes, Mutate and
// session votes) to another population. After every kill the database file
// passes PRAGMA integrity_check and holds every write the server acknowledged
// before it; at the end the run has resumed by itself to exactly, bit for bit,
// the lineage and fitnesses of an uninterrupted run with the same seed.
//
// The kill moments come from a seeded std::mt19937_64 (EVO_CRASH_SEED to
// replay one; the seed is printed): some right after a progress event that
// shows a new generation (plus 0-50 ms), the others at a random time after
// the restart (usually mid-batch). Where each one landed is read back from
// the database and printed.
#include <sqlite3.h>

#include <bit>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

static_assert(std::endian::native == std::endian::little,
              "genes are stored as little-endian doubles");

constexpr int kWorkers = 2;
constexpr int kPopulationSize = 40;
// Enough that the run outlasts all kills with room to spare (a kill after a
// progress event can let up to ~5 generations pass).
constexpr int kGenerations = 150;
constexpr uint64_t kPopulationSeed = 5150;
// Longer evaluations than the default 10 s make a generation take long enough
// for the progress stream (at most 10 messages a second) to see most of them.
constexpr double kDurationS = 30;
constexpr int kKills = 12;
constexpr int kQSize = 8;
constexpr uint64_t kQSeed = 909;
constexpr int kWalkerGenes = 17;
constexpr auto kPace = std::chrono::milliseconds(3);  // between writes
constexpr absl::Duration kCallTimeout = absl::Seconds(10);
// The least a wait for the run may take; run_timeout_ grows it to three times
// the reference run, which a loaded machine (ctest -j4) stretches too.
constexpr absl::Duration kRunTimeout = absl::Seconds(30);

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start)
      .count();
}

int64_t IdOf(const std::string& name) {
  int64_t id = -1;
  const size_t slash = name.rfind('/');
  if (slash == std::string::npos ||
      !absl::SimpleAtoi(name.substr(slash + 1), &id)) {
    ADD_FAILURE() << "not a resource name: " << name;
  }
  return id;
}

// The stored form of genes: 8 little-endian bytes per double.
std::string GeneBytes(const std::vector<double>& genes) {
  std::string bytes(genes.size() * sizeof(double), '\0');
  if (!genes.empty()) std::memcpy(bytes.data(), genes.data(), bytes.size());
  return bytes;
}

std::vector<double> GenesOf(const v1::Genome& g) {
  return {g.genes().begin(), g.genes().end()};
}

// Where the server currently listens, by epoch (one per start). The writer
// reconnects to each new epoch; a call that fails after its epoch was marked
// down (just before the SIGKILL) failed because of the kill.
class ServerAddress {
 public:
  void Publish(const std::string& address) {
    std::lock_guard<std::mutex> lock(mu_);
    address_ = address;
    ++epoch_;
    changed_.notify_all();
  }
  void MarkDown() {
    std::lock_guard<std::mutex> lock(mu_);
    down_epoch_ = epoch_;
  }
  void Stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stopped_ = true;
    changed_.notify_all();
  }
  bool stopped() {
    std::lock_guard<std::mutex> lock(mu_);
    return stopped_;
  }
  bool IsDown(uint64_t epoch) {
    std::lock_guard<std::mutex> lock(mu_);
    return down_epoch_ >= epoch;
  }
  // Waits for an epoch after `*epoch` (bounded); false once stopped.
  bool WaitNewer(uint64_t* epoch, std::string* address) {
    std::unique_lock<std::mutex> lock(mu_);
    const bool changed =
        changed_.wait_for(lock, std::chrono::seconds(120),
                          [&] { return stopped_ || epoch_ > *epoch; });
    if (stopped_ || !changed) return false;
    *epoch = epoch_;
    *address = address_;
    return true;
  }

 private:
  std::mutex mu_;
  std::condition_variable changed_;
  std::string address_;
  uint64_t epoch_ = 0;
  uint64_t down_epoch_ = 0;
  bool stopped_ = false;
};

// Every write to Q the server acknowledged, and what unacknowledged attempts
// may have left behind. An attempt is recorded before it is sent, so a
// snapshot taken while the server is down covers every write it could have
// committed.
struct WriteLog {
  std::mutex mu;
  std::map<int64_t, std::vector<double>> genomes;  // acknowledged: id -> genes
  // Per genome voted on: the values its vote may hold (0: no vote). One value
  // once the latest attempt was acknowledged.
  std::map<int64_t, std::set<int>> votes;
  int64_t attempted_genomes = 0;  // genomes asked for, acknowledged or not
  std::map<std::string, int> acknowledged;  // by kind of write
  std::map<std::string, int> failed_by_kill;
  std::vector<std::string> unexpected;  // failures while the server was up

  struct Snapshot {
    std::map<int64_t, std::vector<double>> genomes;
    std::map<int64_t, std::set<int>> votes;
    int64_t attempted_genomes = 0;
    int acknowledged_writes = 0;
  };
  Snapshot Take() {
    std::lock_guard<std::mutex> lock(mu);
    Snapshot s{genomes, votes, attempted_genomes, 0};
    for (const auto& [kind, n] : acknowledged) s.acknowledged_writes += n;
    return s;
  }
};

// The writer thread's work: acknowledged writes to Q through its own client,
// reconnecting after every restart.
class Writer {
 public:
  Writer(ServerAddress* address, WriteLog* log, std::string population,
         std::string session, std::vector<int64_t> known, uint64_t seed)
      : address_(address),
        log_(log),
        population_(std::move(population)),
        session_(std::move(session)),
        known_(std::move(known)),
        rng_(seed) {}

  void Run() {
    uint64_t epoch = 0;
    std::string address;
    while (address_->WaitNewer(&epoch, &address)) {
      client::ChannelOptions options;
      options.default_timeout = kCallTimeout;
      absl::StatusOr<std::unique_ptr<client::EvoClient>> c =
          client::EvoClient::Connect(address, options);
      if (!c.ok()) {
        Unexpected(absl::StrCat("connect: ", c.status().ToString()));
        continue;
      }
      while (!address_->stopped()) {
        const auto [kind, status] = WriteOnce(c->get());
        if (!status.ok()) {
          Failed(kind, status, epoch);
          break;  // wait for the next server
        }
        std::this_thread::sleep_for(kPace);
      }
    }
  }

 private:
  using Result = std::pair<std::string, absl::Status>;

  Result WriteOnce(client::EvoClient* c) {
    const uint64_t r = rng_() % 10;
    if (r < 3) return {"submit", Submit(c)};
    if (r < 5) return {"mutate", Mutate(c)};
    return {"vote", Vote(c)};
  }

  absl::Status Submit(client::EvoClient* c) {
    v1::SubmitGenomesRequest request;
    request.set_population(population_);
    const int count = 1 + static_cast<int>(rng_() % 3);
    std::uniform_real_distribution<double> gene(0.0, 1.0);
    for (int i = 0; i < count; ++i) {
      v1::GenomeInput* input = request.add_genomes();
      for (int j = 0; j < kWalkerGenes; ++j) input->add_genes(gene(rng_));
    }
    Attempt(count);
    absl::StatusOr<v1::SubmitGenomesResponse> response =
        c->SubmitGenomes(request);
    if (!response.ok()) return response.status();
    for (int i = 0; i < count; ++i) {
      const std::vector<double> sent(request.genomes(i).genes().begin(),
                                     request.genomes(i).genes().end());
      if (i >= response->genomes_size() ||
          GenesOf(response->genomes(i)) != sent) {
        Unexpected("SubmitGenomes answered other genes than it was sent");
      }
    }
    Acknowledge("submit", response->genomes());
    return absl::OkStatus();
  }

  absl::Status Mutate(client::EvoClient* c) {
    v1::MutateRequest request;
    request.set_parent(client::GenomeName(Pick(known_.size())));
    request.set_count(1 + static_cast<int>(rng_() % 2));
    request.set_seed(rng_());
    Attempt(request.count());
    absl::StatusOr<v1::MutateResponse> response = c->Mutate(request);
    if (!response.ok()) return response.status();
    Acknowledge("mutate", response->children());
    return absl::OkStatus();
  }

  // Votes on one of the newest genomes (so a genome is often voted on again,
  // which replaces its vote): +1, -1 or 0 (withdraw).
  absl::Status Vote(client::EvoClient* c) {
    const int64_t genome = Pick(20);
    const int value = static_cast<int>(rng_() % 3) - 1;
    {
      std::lock_guard<std::mutex> lock(log_->mu);
      auto [it, fresh] = log_->votes.try_emplace(genome, std::set<int>{0});
      it->second.insert(value);
    }
    v1::VoteRequest request;
    request.set_session(session_);
    request.set_genome(client::GenomeName(genome));
    request.set_value(value);
    absl::StatusOr<v1::VoteResponse> response = c->Vote(request);
    if (!response.ok()) return response.status();
    std::lock_guard<std::mutex> lock(log_->mu);
    log_->votes[genome] = {value};
    ++log_->acknowledged["vote"];
    return absl::OkStatus();
  }

  // One of the `newest` most recently known genomes of Q.
  int64_t Pick(size_t newest) {
    const size_t n = std::min(newest, known_.size());
    return known_[known_.size() - 1 - rng_() % n];
  }

  void Attempt(int genomes) {
    std::lock_guard<std::mutex> lock(log_->mu);
    log_->attempted_genomes += genomes;
  }

  void Acknowledge(const std::string& kind,
                   const google::protobuf::RepeatedPtrField<v1::Genome>& made) {
    std::lock_guard<std::mutex> lock(log_->mu);
    for (const v1::Genome& g : made) {
      const int64_t id = IdOf(g.name());
      log_->genomes[id] = GenesOf(g);
      known_.push_back(id);
    }
    ++log_->acknowledged[kind];
  }

  void Failed(const std::string& kind, const absl::Status& status,
              uint64_t epoch) {
    if (!address_->IsDown(epoch)) {
      Unexpected(absl::StrCat(
          kind, " failed with the server up: ", status.ToString()));
      return;
    }
    std::lock_guard<std::mutex> lock(log_->mu);
    ++log_->failed_by_kill[absl::StrCat(
        kind, " ", absl::StatusCodeToString(status.code()))];
  }

  void Unexpected(const std::string& what) {
    std::lock_guard<std::mutex> lock(log_->mu);
    log_->unexpected.push_back(what);
  }

  ServerAddress* address_;
  WriteLog* log_;
  const std::string population_;
  const std::string session_;
  std::vector<int64_t> known_;  // Q's genome ids, oldest first
  std::mt19937_64 rng_;
};

// Runs the writer on its own thread; stops and joins it on every way out.
class WriterThread {
 public:
  WriterThread(ServerAddress* address, std::function<void()> run)
      : address_(address), thread_(std::move(run)) {}
  ~WriterThread() { Join(); }
  void Join() {
    address_->Stop();
    if (thread_.joinable()) thread_.join();
  }

 private:
  ServerAddress* address_;
  std::thread thread_;
};

// The database file opened read-only with the SQLite C API, while no server
// runs on it (a killed evod leaves its WAL behind, which SQLite reads).
class ReadOnlyDb {
 public:
  explicit ReadOnlyDb(const std::string& path) {
    const int rc =
        sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr);
    EXPECT_EQ(rc, SQLITE_OK)
        << "opening " << path << ": " << (db_ ? sqlite3_errmsg(db_) : "?");
  }
  ~ReadOnlyDb() { sqlite3_close(db_); }
  ReadOnlyDb(const ReadOnlyDb&) = delete;
  ReadOnlyDb& operator=(const ReadOnlyDb&) = delete;

  // Every row's first column as text, joined by newlines.
  std::string Text(const std::string& sql) {
    std::vector<std::string> rows;
    Query(sql, {}, [&](sqlite3_stmt* s) {
      const unsigned char* text = sqlite3_column_text(s, 0);
      rows.push_back(text ? reinterpret_cast<const char*>(text) : "NULL");
    });
    return absl::StrJoin(rows, "\n");
  }

  int64_t Int(const std::string& sql, std::vector<int64_t> args = {}) {
    int64_t value = -1;
    Query(sql, args,
          [&](sqlite3_stmt* s) { value = sqlite3_column_int64(s, 0); });
    return value;
  }

  // The first column of the first row as bytes; nullopt without a row.
  std::optional<std::string> Blob(const std::string& sql,
                                  std::vector<int64_t> args) {
    std::optional<std::string> blob;
    Query(sql, args, [&](sqlite3_stmt* s) {
      const void* data = sqlite3_column_blob(s, 0);
      blob = std::string(static_cast<const char*>(data),
                         static_cast<size_t>(sqlite3_column_bytes(s, 0)));
    });
    return blob;
  }

  // Calls on_row for every row of `sql` with `args` bound in order.
  template <typename OnRow>
  void Query(const std::string& sql, const std::vector<int64_t>& args,
             OnRow on_row) {
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr), SQLITE_OK)
        << sql << ": " << sqlite3_errmsg(db_);
    for (size_t i = 0; i < args.size(); ++i)
      sqlite3_bind_int64(s, static_cast<int>(i + 1), args[i]);
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) on_row(s);
    EXPECT_EQ(rc, SQLITE_DONE) << sql << ": " << sqlite3_errmsg(db_);
    sqlite3_finalize(s);
  }

 private:
  sqlite3* db_ = nullptr;
};

// Where one kill landed.
struct KillMoment {
  bool after_progress = false;  // else at a random time after the restart
  int64_t generations_waited = 0;
  int delay_ms = 0;
  double at_ms = 0;        // since the restart
  int64_t generation = 0;  // P's newest generation in the database
  int64_t pending = 0, running = 0, done = 0;  // of that generation
  int acknowledged_writes = 0;
  int64_t evaluated = 0;  // P's evaluated genomes, all checked
};

class EvodCrashTest : public EvodTest {
 protected:
  static uint64_t ScheduleSeed() {
    const char* env = std::getenv("EVO_CRASH_SEED");
    uint64_t seed = 0;
    if (env != nullptr && absl::SimpleAtoi(env, &seed)) return seed;
    return (static_cast<uint64_t>(std::random_device{}()) << 32) ^
           std::random_device{}();
  }

  v1::Population CreateP(client::EvoClient* c) {
    v1::CreatePopulationRequest request;
    request.set_species("walker2d");
    request.set_size(kPopulationSize);
    request.set_seed(kPopulationSeed);
    request.set_display_name("crash P");
    request.mutable_settings()->set_duration_s(kDurationS);
    absl::StatusOr<v1::Population> p = c->CreatePopulation(request);
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : v1::Population();
  }

  // The reference: an uninterrupted run on its own database; its lineage.
  std::map<Position, Member> RunReference(double* ms) {
    db_ = dir_ + "/reference.db";
    StartServer(kWorkers);
    if (server_ == nullptr) return {};
    const v1::Population reference = CreateP(client_.get());
    const Clock::time_point start = Clock::now();
    // As long as the machine needs (57 s seen under ctest -j4, over 120 s
    // with -j4 --repeat): the test's own timeout bounds it.
    EXPECT_EQ(Evolve(client_.get(), reference.name(), kGenerations,
                     absl::Seconds(500))
                  .generation(),
              kGenerations);
    *ms = MsSince(start);
    const std::vector<v1::Genome> genomes =
        AllGenomes(client_.get(), reference.name());
    for (const v1::Genome& g : genomes)
      reference_[{g.generation(), g.index()}] = g;
    auto lineage = Lineage(genomes);
    EXPECT_EQ(server_->Stop(), 0);
    return lineage;
  }

  // Q, the writer's population, and a breeding session on it.
  struct SideRecord {
    v1::Population q;
    v1::Session session;
    std::vector<int64_t> ids;  // Q's generation 0
  };
  SideRecord CreateSide() {
    SideRecord side;
    side.q = CreatePopulation(client_.get(), "walker2d", kQSize, kQSeed);
    q_id_ = IdOf(side.q.name());
    v1::CreateSessionRequest request;
    request.set_population(side.q.name());
    absl::StatusOr<v1::Session> session = client_->CreateSession(request);
    EXPECT_TRUE(session.ok()) << session.status();
    if (session.ok()) side.session = *session;
    for (const v1::Genome& g : AllGenomes(client_.get(), side.q.name()))
      side.ids.push_back(IdOf(g.name()));
    return side;
  }

  // Prints what the writer did; no call failed while its server was up, and
  // every kind of write was acknowledged more often than there were kills.
  static void ExpectWriterBehaved(WriteLog* log) {
    std::lock_guard<std::mutex> lock(log->mu);
    EXPECT_TRUE(log->unexpected.empty())
        << absl::StrJoin(log->unexpected, "\n");
    std::printf("acknowledged writes to Q: ");
    for (const auto& [kind, n] : log->acknowledged)
      std::printf("%s %d  ", kind.c_str(), n);
    std::printf("\nwrites cut off by a kill: ");
    for (const auto& [kind, n] : log->failed_by_kill)
      std::printf("%s %d  ", kind.c_str(), n);
    std::printf("\n");
    for (const char* kind : {"submit", "mutate", "vote"})
      EXPECT_GT(log->acknowledged[kind], kKills) << kind;
  }

  // Waits (bounded) for a population's run to end; the last progress message.
  v1::EvolutionProgress WaitRunEnds(const std::string& population) {
    v1::WatchEvolutionRequest request;
    request.set_population(population);
    client::CallOptions options;
    options.timeout = run_timeout_;
    v1::EvolutionProgress last;
    const absl::Status status = client_->WatchEvolution(
        request,
        [&](const v1::EvolutionProgress& p) {
          last = p;
          return true;
        },
        options);
    EXPECT_TRUE(status.ok())
        << "the run did not end within " << absl::FormatDuration(run_timeout_)
        << " after the last restart (engine stuck?): " << status;
    return last;
  }

  void Restart(ServerAddress* address) {
    const Clock::time_point start = Clock::now();
    StartServer(kWorkers);
    restart_ms_.push_back(MsSince(start));
    if (server_ != nullptr) address->Publish(server_->address());
  }

  // Waits for a progress message showing P `n` generations on from the first
  // one; false when the run ended first.
  bool WaitGenerations(const std::string& population, int64_t n) {
    v1::WatchEvolutionRequest request;
    request.set_population(population);
    client::CallOptions options;
    options.timeout = run_timeout_;
    int64_t first = -1;
    bool reached = false;
    const absl::Status status = client_->WatchEvolution(
        request,
        [&](const v1::EvolutionProgress& p) {
          if (first < 0) first = p.generation();
          reached = p.generation() >= first + n;
          return !reached;
        },
        options);
    EXPECT_TRUE(status.ok())
        << "watching for a generation boundary: " << status;
    return reached;
  }

  // Chooses a moment, kills the server there (SIGKILL), and reads back from
  // the database where it landed.
  KillMoment KillAtRandomMoment(const std::string& population, bool progress,
                                int wall_max_ms, ServerAddress* address,
                                WriteLog* log) {
    const Clock::time_point start = Clock::now();
    KillMoment k;
    k.after_progress = progress;
    if (progress) {
      k.generations_waited = 1 + static_cast<int64_t>(rng_() % 2);
      k.delay_ms = static_cast<int>(rng_() % 51);
      EXPECT_TRUE(WaitGenerations(population, k.generations_waited))
          << "the run ended before this kill; raise kGenerations";
    } else {
      k.delay_ms = static_cast<int>(rng_() % (wall_max_ms + 1));
    }
    // The random moment itself, not a synchronization.
    std::this_thread::sleep_for(std::chrono::milliseconds(k.delay_ms));
    address->MarkDown();
    server_->Kill();
    k.at_ms = MsSince(start);
    const WriteLog::Snapshot acknowledged = log->Take();
    k.acknowledged_writes = acknowledged.acknowledged_writes;
    ReadOnlyDb db(db_);
    EXPECT_EQ(db.Text("PRAGMA integrity_check"), "ok");
    EXPECT_EQ(db.Text("PRAGMA quick_check"), "ok");
    const int64_t p_id = IdOf(population);
    k.generation =
        db.Int("SELECT generation FROM populations WHERE id = ?", {p_id});
    const std::string count =
        "SELECT COUNT(*) FROM genomes WHERE population_id = ? AND "
        "generation = ? AND state = ?";
    k.pending = db.Int(count, {p_id, k.generation, 0});
    k.running = db.Int(count, {p_id, k.generation, 1});
    k.done = db.Int(count, {p_id, k.generation, 2});
    EXPECT_FALSE(k.generation == kGenerations && k.running + k.pending == 0)
        << "the run had ended before this kill; raise kGenerations";
    ExpectAcknowledgedInDb(&db, acknowledged);
    k.evaluated = ExpectEvaluatedAsReference(&db, p_id);
    return k;
  }

  // Every genome of P evaluated so far is in the file exactly as in the
  // reference run (genes, fitness and trace hash bit-exact); their count.
  int64_t ExpectEvaluatedAsReference(ReadOnlyDb* db, int64_t p_id) {
    int64_t checked = 0;
    db->Query(
        "SELECT generation, idx, genes, fitness, trace_hash FROM genomes "
        "WHERE population_id = ? AND state = 2",
        {p_id}, [&](sqlite3_stmt* s) {
          const Position at{sqlite3_column_int64(s, 0),
                            sqlite3_column_int(s, 1)};
          auto it = reference_.find(at);
          ++checked;
          if (it == reference_.end()) {
            ADD_FAILURE() << "generation " << at.first << " index " << at.second
                          << " is not in the reference run";
            return;
          }
          const std::string genes(
              static_cast<const char*>(sqlite3_column_blob(s, 2)),
              static_cast<size_t>(sqlite3_column_bytes(s, 2)));
          const double fitness = sqlite3_column_double(s, 3);
          const auto hash = static_cast<uint64_t>(sqlite3_column_int64(s, 4));
          EXPECT_TRUE(genes == GeneBytes(GenesOf(it->second)) &&
                      std::bit_cast<uint64_t>(fitness) ==
                          std::bit_cast<uint64_t>(it->second.fitness()) &&
                      hash == it->second.metrics().trace_hash())
              << "generation " << at.first << " index " << at.second
              << " differs from the reference run";
        });
    return checked;
  }

  // Every acknowledged genome is in the file with its genes, every vote with
  // a value it may hold, and no more genomes than were asked for.
  void ExpectAcknowledgedInDb(ReadOnlyDb* db,
                              const WriteLog::Snapshot& acknowledged) {
    for (const auto& [id, genes] : acknowledged.genomes) {
      const std::optional<std::string> stored =
          db->Blob("SELECT genes FROM genomes WHERE id = ?", {id});
      EXPECT_TRUE(stored.has_value())
          << "acknowledged genome " << id << " is missing";
      if (stored.has_value()) {
        EXPECT_TRUE(*stored == GeneBytes(genes))
            << "genome " << id << " has other genes than acknowledged";
      }
    }
    for (const auto& [id, allowed] : acknowledged.votes) {
      // No row: no vote (0).
      const int64_t value = db->Int(
          "SELECT COALESCE((SELECT value FROM votes WHERE genome_id = ? AND "
          "user = ''), 0)",
          {id});
      EXPECT_TRUE(allowed.count(static_cast<int>(value)))
          << "genome " << id << " has vote " << value << ", acknowledged "
          << absl::StrJoin(allowed, " or ");
    }
    EXPECT_LE(db->Int("SELECT COUNT(*) FROM genomes WHERE population_id = ?",
                      {q_id_}),
              kQSize + acknowledged.attempted_genomes);
  }

  // The final state through the API: Q holds every acknowledged genome and
  // vote; everything is evaluated.
  void ExpectAcknowledgedThroughApi(const std::string& q,
                                    const std::string& session,
                                    const WriteLog::Snapshot& acknowledged) {
    std::map<int64_t, v1::Genome> stored;
    for (const v1::Genome& g : AllGenomes(client_.get(), q)) {
      EXPECT_EQ(g.state(), v1::DONE) << g.name();
      stored[IdOf(g.name())] = g;
    }
    for (const auto& [id, genes] : acknowledged.genomes) {
      auto it = stored.find(id);
      ASSERT_NE(it, stored.end()) << "acknowledged genome " << id << " lost";
      EXPECT_EQ(GeneBytes(GenesOf(it->second)), GeneBytes(genes)) << id;
    }
    EXPECT_LE(stored.size(),
              static_cast<size_t>(kQSize + acknowledged.attempted_genomes));
    v1::ListBroodRequest request;
    request.set_session(session);
    request.set_page_size(1000);
    std::map<int64_t, int> my_votes;
    for (;;) {
      ASSERT_OK_AND_ASSIGN(page, client_->ListBrood(request));
      for (const v1::BroodMember& m : page.brood()) {
        my_votes[IdOf(m.genome().name())] = m.my_vote();
        EXPECT_EQ(m.points(), m.my_vote()) << "one voter only";
      }
      if (page.next_page_token().empty()) break;
      request.set_page_token(page.next_page_token());
    }
    EXPECT_EQ(my_votes.size(), stored.size()) << "the brood is all of Q";
    for (const auto& [id, vote] : my_votes) {
      auto it = acknowledged.votes.find(id);
      const std::set<int> allowed =
          it == acknowledged.votes.end() ? std::set<int>{0} : it->second;
      EXPECT_TRUE(allowed.count(vote))
          << "genome " << id << " has vote " << vote << ", acknowledged "
          << absl::StrJoin(allowed, " or ");
    }
  }

  // The first position where two lineages differ, for the failure message.
  static std::string FirstDifference(const std::map<Position, Member>& expected,
                                     const std::map<Position, Member>& actual) {
    for (const auto& [position, member] : expected) {
      auto it = actual.find(position);
      if (it == actual.end())
        return absl::StrCat("generation ", position.first, " index ",
                            position.second, " is missing");
      if (!(it->second == member))
        return absl::StrCat("generation ", position.first, " index ",
                            position.second, " differs");
    }
    return actual.size() == expected.size() ? "none" : "extra genomes";
  }

  std::mt19937_64 rng_;
  std::map<Position, v1::Genome> reference_;  // the reference run's P
  absl::Duration run_timeout_ = kRunTimeout;
  int64_t q_id_ = -1;
  std::vector<double> restart_ms_;
};

void PrintMoments(const std::vector<KillMoment>& moments) {
  std::printf(
      "kill  moment                              at_ms  generation  "
      "pending running done  acked_writes  P_evaluated\n");
  for (size_t i = 0; i < moments.size(); ++i) {
    const KillMoment& k = moments[i];
    const std::string how =
        k.after_progress ? absl::StrCat("+", k.generations_waited,
                                        " gen(s) then ", k.delay_ms, " ms")
                         : absl::StrCat("restart + ", k.delay_ms, " ms");
    std::printf(
        "%4zu  %-34s %7.0f  %10lld  %7lld %7lld %4lld  %12d  %11lld\n", i + 1,
        how.c_str(), k.at_ms, static_cast<long long>(k.generation),
        static_cast<long long>(k.pending), static_cast<long long>(k.running),
        static_cast<long long>(k.done), k.acknowledged_writes,
        static_cast<long long>(k.evaluated));
  }
}

TEST_F(EvodCrashTest, KillsAtRandomMomentsLoseNothingAndKeepTheLineage) {
  const uint64_t schedule_seed = ScheduleSeed();
  rng_.seed(schedule_seed);
  std::printf("kill schedule seed %llu (EVO_CRASH_SEED=%llu replays it)\n",
              static_cast<unsigned long long>(schedule_seed),
              static_cast<unsigned long long>(schedule_seed));
  RecordProperty("schedule_seed", std::to_string(schedule_seed));
  double reference_ms = 0;
  const std::map<Position, Member> expected = RunReference(&reference_ms);
  run_timeout_ = std::max(kRunTimeout, absl::Milliseconds(3 * reference_ms));
  ASSERT_EQ(expected.size(),
            static_cast<size_t>(kPopulationSize * (kGenerations + 1)));
  const int generation_ms = static_cast<int>(reference_ms / (kGenerations + 1));
  const int wall_max_ms = 2 * generation_ms + 20;

  // The same population on a fresh database, with Q and a session beside it.
  db_ = dir_ + "/crashed.db";
  ServerAddress address;
  const Clock::time_point start = Clock::now();
  Restart(&address);
  ASSERT_NE(server_, nullptr);
  const v1::Population p = CreateP(client_.get());
  const SideRecord side = CreateSide();
  ASSERT_EQ(side.ids.size(), static_cast<size_t>(kQSize));
  v1::EvolveRequest evolve;
  evolve.set_population(p.name());
  evolve.set_generations(kGenerations);
  evolve.set_detach(true);
  ASSERT_TRUE(client_->Evolve(evolve, [](const auto&) { return true; }).ok());

  WriteLog log;
  Writer writer(&address, &log, side.q.name(), side.session.name(), side.ids,
                rng_());
  WriterThread writer_thread(&address, [&writer] { writer.Run(); });
  // Half the kills after a progress event, half at random times, shuffled.
  std::vector<bool> after_progress(kKills);
  for (int i = 0; i < kKills; ++i) after_progress[i] = i % 2 == 0;
  std::shuffle(after_progress.begin(), after_progress.end(), rng_);
  std::vector<KillMoment> moments;
  for (int i = 0; i < kKills && !HasFailure(); ++i) {
    moments.push_back(KillAtRandomMoment(p.name(), after_progress[i],
                                         wall_max_ms, &address, &log));
    Restart(&address);
    ASSERT_NE(server_, nullptr) << "evod did not restart after kill " << i + 1;
  }
  PrintMoments(moments);

  EXPECT_EQ(WaitRunEnds(p.name()).generation(), kGenerations);
  const double crashed_ms = MsSince(start);
  writer_thread.Join();
  WaitIdle(client_.get(), side.q.name());
  const WriteLog::Snapshot acknowledged = log.Take();
  ExpectAcknowledgedThroughApi(side.q.name(), side.session.name(),
                               acknowledged);
  const auto actual = Lineage(AllGenomes(client_.get(), p.name()));
  EXPECT_TRUE(actual == expected)
      << "the lineage differs from the uninterrupted run's; first: "
      << FirstDifference(expected, actual);
  EXPECT_EQ(server_->Stop(), 0);
  {
    ReadOnlyDb db(db_);
    EXPECT_EQ(db.Text("PRAGMA integrity_check"), "ok");
    ExpectAcknowledgedInDb(&db, acknowledged);
  }
  ExpectWriterBehaved(&log);
  double restart_total = 0;
  for (double ms : restart_ms_) restart_total += ms;
  std::printf(
      "reference run: %d generations of %d in %.0f ms; crashed run with %d "
      "kills: %.0f ms (mean restart %.0f ms)\n",
      kGenerations, kPopulationSize, reference_ms, kKills, crashed_ms,
      restart_total / static_cast<double>(restart_ms_.size()));
}

}  // namespace
}  // namespace evo::testing

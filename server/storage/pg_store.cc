#include "server/storage/pg_store.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <random>
#include <thread>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/base/status_macros.h"
#include "server/storage/migrations.h"
#include "server/storage/pg_coordination.h"
#include "server/storage/pg_db.h"
#include "server/storage/pg_statements.h"
#include "server/storage/pg_writer.h"
#include "server/storage/store_logic.h"

namespace evo::storage {
namespace internal {
namespace {

// Session advisory lock key of the one coordinator (PostgresStoreOptions::
// exclusive) and transaction lock key of schema migrations.
constexpr int64_t kCoordinatorLock = 0x65766f0002;
constexpr int64_t kMigrationLock = 0x65766f0003;
// Transaction advisory lock key that every write transaction takes first.
constexpr int64_t kWriterLock = 0x65766f0004;
// A write transaction idle this long (its process stalled) is ended by the
// server (OpenSession); a shared coordinator's is half its lease time.
// Breeding, the longest client-side work inside one, takes milliseconds.
constexpr int64_t kIdleTimeoutMs = 10000;

// Connections, each used by one call at a time; a lost one is replaced on its
// next use.
class PgPool {
 public:
  PgPool(PgConnect connect, int size) : connect_(std::move(connect)) {
    free_.resize(static_cast<size_t>(size));
  }

  // A connection (nullptr slot: connect now). Blocks while all are in use.
  absl::StatusOr<std::unique_ptr<PgConnection>> Take() {
    std::unique_ptr<PgConnection> connection;
    {
      std::unique_lock<std::mutex> lock(mu_);
      available_.wait(lock, [&] { return !free_.empty(); });
      connection = std::move(free_.back());
      free_.pop_back();
    }
    if (connection == nullptr || connection->Broken()) {
      absl::StatusOr<std::unique_ptr<PgConnection>> opened = connect_();
      if (!opened.ok()) {
        Give(nullptr);
        return opened.status();
      }
      connection = *std::move(opened);
    }
    return connection;
  }

  // Returns a connection (nullptr: it was lost; the slot reconnects).
  void Give(std::unique_ptr<PgConnection> connection) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      free_.push_back(std::move(connection));
    }
    available_.notify_one();
  }

 private:
  const PgConnect connect_;
  std::mutex mu_;
  std::condition_variable available_;
  std::vector<std::unique_ptr<PgConnection>> free_;
};

// Takes the coordinator lock: exclusive alone, shared among named
// coordinators (pg_store.h). 1 when taken.
const char* TryLockSql(bool shared) {
  return shared ? "SELECT pg_try_advisory_lock_shared($1)::integer"
                : "SELECT pg_try_advisory_lock($1)::integer";
}

// How long the server lets a transaction of this store sit idle (see
// OpenSession): half a lease when shared, kIdleTimeoutMs alone.
int64_t IdleTimeoutMs(const PostgresStoreOptions& options) {
  if (options.coordinator.empty()) return kIdleTimeoutMs;
  return std::max<int64_t>(50,
                           absl::ToInt64Milliseconds(options.lease_time / 2));
}

// A connection of the store's pool or writer, with the session's settings:
//  - A shared coordinator names itself (evo.coordinator): the change triggers
//    put the name in their notifications, and the fence checks leases against
//    it (0002_leases.sql, pg_coordination.h).
//  - An idle timeout for transactions: a process that stalls while its
//    transaction holds the writer lock (SIGSTOP, a frozen machine, a
//    partition) would hold up every writer of the database, every other
//    coordinator's lease renewals included, and a stalled read would hold
//    back vacuum. PostgreSQL ends such a session after the timeout, which
//    rolls its transaction back and frees the lock; the stalled writer finds
//    its connection lost when it wakes, and runs its batch again (fenced, if
//    its leases were taken meanwhile). The timeout is half a lease for a
//    shared coordinator, so that the others' leases outlive it.
absl::StatusOr<std::unique_ptr<PgConnection>> OpenSession(
    const std::string& conninfo, const PostgresStoreOptions& options) {
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<PgConnection> db,
                       PgConnection::Open(conninfo));
  EVO_RETURN_IF_ERROR(db->Exec(absl::StrCat(
      "SET idle_in_transaction_session_timeout = ", IdleTimeoutMs(options))));
  if (!options.coordinator.empty()) {
    EVO_RETURN_IF_ERROR(
        db->Query("SELECT set_config('evo.coordinator', $1, false)",
                  PgParams().Text(options.coordinator))
            .status());
    db->set_coordinator(options.coordinator);
  }
  return db;
}

class PgBackend {
 public:
  using Db = PgConnection;

  PgBackend(std::string conninfo, std::unique_ptr<PgPool> pool,
            std::unique_ptr<PgConnection> coordinator_lock,
            const PostgresStoreOptions& options, int64_t schema_version)
      : conninfo_(std::move(conninfo)),
        pool_(std::move(pool)),
        coordinator_lock_(std::move(coordinator_lock)),
        coordinator_(options.coordinator),
        max_attempts_(options.max_attempts),
        schema_version_(schema_version),
        writer_(std::make_unique<PgWriter>(
            [conninfo = conninfo_, options] {
              return OpenSession(conninfo, options);
            },
            [this](PgConnection& db) { return Prologue(db); },
            options.max_batch, options.max_attempts)) {
    if (!coordinator_.empty()) {
      coordination_ = NewPgCoordination(
          conninfo_, coordinator_, options.lease_time,
          [this](absl::FunctionRef<absl::Status(PgConnection&)> work) {
            return writer_->Submit(work, PgWriter::Priority::kInteractive);
          });
    }
  }

  ~PgBackend() {
    coordination_.reset();
    writer_.reset();  // before what its prologue uses
  }

  Coordination* coordination() const { return coordination_.get(); }

  // Writes: one request of the writer thread's next batch (pg_writer.h).
  // Reads: one REPEATABLE READ READ ONLY transaction on a pooled connection,
  // run again on a connection lost, up to max_attempts times.
  absl::Status Run(Access access, absl::FunctionRef<absl::Status(Db&)> work) {
    if (access != Access::kRead) {
      return writer_->Submit(work, access == Access::kWriteBulk
                                       ? PgWriter::Priority::kBulk
                                       : PgWriter::Priority::kInteractive);
    }
    absl::Status last;
    for (int attempt = 1; attempt <= max_attempts_; ++attempt) {
      if (attempt > 1) Pause(attempt);
      last = Read(work);
      if (last.ok() || !IsConnectionLost(last)) return last;
    }
    return last;
  }

  PostgresStoreStats Stats() const {
    PostgresStoreStats stats;
    writer_->AddStats(&stats);
    stats.schema_version = schema_version_;
    return stats;
  }

 private:
  absl::Status Read(absl::FunctionRef<absl::Status(Db&)> work) {
    EVO_ASSIGN_OR_RETURN(std::unique_ptr<PgConnection> db, pool_->Take());
    absl::Status status =
        db->Exec("BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY");
    if (status.ok()) status = work(*db);
    // A read-only transaction: COMMIT and ROLLBACK end it alike.
    const absl::Status ended =
        db->Broken() ? absl::OkStatus() : db->Exec("COMMIT");
    if (status.ok()) status = ended;
    pool_->Give(db->Broken() ? nullptr : std::move(db));
    return status;
  }

  // The start of every write transaction. One writer at a time (see
  // pg_store.h): every statement after the lock sees every write committed
  // before it. (The session's settings, OpenSession, name a shared
  // coordinator and bound how long a stalled transaction holds the lock.)
  absl::Status Prologue(PgConnection& db) {
    EVO_RETURN_IF_ERROR(db.Query("SELECT pg_advisory_xact_lock($1)",
                                 PgParams().Int(kWriterLock))
                            .status());
    return CheckCoordinatorLock(db);
  }

  // Inside a write, holding the writer lock: an exclusive store writes only
  // while its lock session still holds the coordinator lock. That session
  // ends with its connection (a PostgreSQL restart, an administrator's
  // pg_terminate_backend); then the store takes the lock again on a new
  // connection if it is free, and otherwise refuses every write: another
  // evod serves the database now.
  absl::Status CheckCoordinatorLock(PgConnection& db) {
    std::lock_guard<std::mutex> guard(lock_mu_);
    if (coordinator_lock_ == nullptr && !lost_lock_) return absl::OkStatus();
    if (coordinator_lock_ != nullptr) {
      // An advisory lock's bigint key is (classid << 32) | objid.
      EVO_ASSIGN_OR_RETURN(
          const int64_t held,
          db.QueryInt("SELECT COUNT(*) FROM pg_locks WHERE locktype = "
                      "'advisory' AND granted AND pid = $1 AND "
                      "((classid::bigint << 32) | objid::bigint) = $2",
                      PgParams()
                          .Int(coordinator_lock_->BackendPid())
                          .Int(kCoordinatorLock)));
      if (held > 0) return absl::OkStatus();
      coordinator_lock_.reset();
    }
    lost_lock_ = true;
    absl::StatusOr<std::unique_ptr<PgConnection>> again =
        PgConnection::Open(conninfo_);
    if (again.ok()) {
      absl::StatusOr<int64_t> taken = (*again)->QueryInt(
          TryLockSql(!coordinator_.empty()), PgParams().Int(kCoordinatorLock));
      if (taken.ok() && *taken == 1) {
        coordinator_lock_ = *std::move(again);
        lost_lock_ = false;
        return absl::OkStatus();
      }
    }
    return absl::FailedPreconditionError(
        "this evod lost its hold on the PostgreSQL database (its lock "
        "session ended) and another evod serves it now; this one writes "
        "nothing more: stop it");
  }

  // A randomised pause before attempt n (2, 3, ...): up to 1 ms doubling to
  // 32 ms, so that conflicting writers do not meet again in step.
  static void Pause(int attempt) {
    thread_local std::minstd_rand random(static_cast<unsigned>(
        std::hash<std::thread::id>()(std::this_thread::get_id())));
    const int ceiling_us = 1000 << std::min(attempt - 2, 5);
    std::uniform_int_distribution<int> pause(ceiling_us / 4, ceiling_us);
    std::this_thread::sleep_for(std::chrono::microseconds(pause(random)));
  }

  const std::string conninfo_;
  std::unique_ptr<PgPool> pool_;
  std::mutex lock_mu_;
  // Null unless exclusive; guarded by lock_mu_, as is lost_lock_ (set once
  // the session lost the lock, until it is taken again).
  std::unique_ptr<PgConnection> coordinator_lock_;
  bool lost_lock_ = false;
  const std::string coordinator_;  // empty unless shared
  const int max_attempts_;
  const int64_t schema_version_;
  std::unique_ptr<PgWriter> writer_;            // it runs Prologue
  std::unique_ptr<Coordination> coordination_;  // null unless shared; uses
                                                // writer_
};

using PgStoreImpl = StoreLogic<PgBackend>;

absl::Status CheckOptions(const PostgresStoreOptions& options) {
  if (options.connections < 1 || options.connections > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "connections ", options.connections, " is outside [1, 64]"));
  }
  if (options.max_batch < 1 || options.max_batch > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_batch ", options.max_batch, " is outside [1, 100000]"));
  }
  if (options.max_attempts < 1 || options.max_attempts > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_attempts ", options.max_attempts, " is outside [1, 1000]"));
  }
  if (!options.coordinator.empty()) {
    if (!options.exclusive) {
      return absl::InvalidArgumentError(
          "a coordinator name needs the coordinator lock (exclusive)");
    }
    if (options.coordinator.size() > 200 ||
        options.coordinator.find_first_of(" \t\n\r") != std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat(
          "coordinator name \"", options.coordinator.substr(0, 200),
          "\" is longer than 200 bytes or holds white space"));
    }
    if (options.lease_time < absl::Milliseconds(100) ||
        options.lease_time > absl::Hours(1)) {
      return absl::InvalidArgumentError(
          absl::StrCat("lease_time ", absl::FormatDuration(options.lease_time),
                       " is outside [100ms, 1h]"));
    }
  }
  return absl::OkStatus();
}

// Brings the schema up to date in one transaction (PostgreSQL's DDL is
// transactional: a failing migration leaves the version before it), under a
// transaction advisory lock, so coordinators starting together migrate once.
// Returns the version reached.
absl::StatusOr<int64_t> Migrate(PgConnection& db) {
  const absl::Span<const Migration> migrations = EmbeddedPostgresMigrations();
  EVO_RETURN_IF_ERROR(db.Exec("BEGIN"));
  absl::StatusOr<int64_t> version = [&]() -> absl::StatusOr<int64_t> {
    EVO_RETURN_IF_ERROR(db.Query("SELECT pg_advisory_xact_lock($1)",
                                 PgParams().Int(kMigrationLock))
                            .status());
    EVO_RETURN_IF_ERROR(db.Exec(
        "CREATE TABLE IF NOT EXISTS schema_migrations (version integer "
        "PRIMARY KEY, name text NOT NULL, applied_at_ms bigint NOT NULL)"));
    EVO_ASSIGN_OR_RETURN(
        int64_t current,
        db.QueryInt("SELECT COALESCE(MAX(version), 0) FROM schema_migrations"));
    const int64_t newest = migrations.empty() ? 0 : migrations.back().version;
    if (current > newest) {
      return absl::FailedPreconditionError(
          absl::StrCat("the PostgreSQL database is at schema version ", current,
                       ", newer than this evod knows (", newest,
                       "); run a newer evod on it"));
    }
    for (const Migration& m : migrations) {
      if (m.version <= current) continue;
      const absl::Status applied = db.Exec(m.sql);
      if (!applied.ok()) {
        return absl::InternalError(absl::StrCat(
            "migration ", m.version, "_", m.name, ": ", applied.message()));
      }
      EVO_RETURN_IF_ERROR(
          db.Query("INSERT INTO schema_migrations (version, name, "
                   "applied_at_ms) VALUES ($1, $2, $3)",
                   PgParams().Int(m.version).Text(m.name).Int(NowMs()))
              .status());
      current = m.version;
    }
    return current;
  }();
  if (!version.ok()) {
    db.Exec("ROLLBACK").IgnoreError();
    return version.status();
  }
  EVO_RETURN_IF_ERROR(db.Exec("COMMIT"));
  return version;
}

// The change triggers (0002_leases.sql) serve only coordinators that share
// the database: a lone one turns them off, sparing every write their
// transition tables (6 % of the store's write rate in store_bench), and a
// shared one turns them on. Run holding the coordinator lock, so the two
// never run at once.
absl::Status SetChangeTriggers(PgConnection& db, bool shared) {
  const char* mode = shared ? "ENABLE" : "DISABLE";
  return db.Exec(absl::StrCat(
      "BEGIN; ALTER TABLE genomes ", mode, " TRIGGER USER; ALTER TABLE ",
      "populations ", mode, " TRIGGER USER; ALTER TABLE session_events ", mode,
      " TRIGGER USER; ALTER TABLE sessions ", mode, " TRIGGER USER; COMMIT"));
}

}  // namespace
}  // namespace internal

using internal::PgConnection;
using internal::PgParams;

bool IsPostgresUri(absl::string_view db) {
  return absl::StartsWith(db, "postgresql://") ||
         absl::StartsWith(db, "postgres://");
}

absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(
    const std::string& conninfo, const PostgresStoreOptions& options) {
  EVO_RETURN_IF_ERROR(internal::CheckOptions(options));
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<PgConnection> first,
                       PgConnection::Open(conninfo));
  std::unique_ptr<PgConnection> lock;
  if (options.exclusive) {
    const bool shared = !options.coordinator.empty();
    EVO_ASSIGN_OR_RETURN(
        const int64_t taken,
        first->QueryInt(internal::TryLockSql(shared),
                        PgParams().Int(internal::kCoordinatorLock)));
    if (taken == 0) {
      return absl::FailedPreconditionError(
          shared ? "an evod without --shared-db serves this PostgreSQL "
                   "database alone; stop it, or give every coordinator "
                   "--shared-db"
                 : "another evod already serves this PostgreSQL database; "
                   "stop it, or give every coordinator --shared-db to share "
                   "the database");
    }
  }
  EVO_ASSIGN_OR_RETURN(const int64_t version, internal::Migrate(*first));
  if (options.exclusive) {
    EVO_RETURN_IF_ERROR(
        internal::SetChangeTriggers(*first, !options.coordinator.empty()));
    lock = std::move(first);
  }
  auto pool = std::make_unique<internal::PgPool>(
      [conninfo, options] { return internal::OpenSession(conninfo, options); },
      options.connections);
  return std::unique_ptr<Store>(
      new internal::PgStoreImpl(std::make_unique<internal::PgBackend>(
          conninfo, std::move(pool), std::move(lock), options, version)));
}

absl::StatusOr<std::vector<UserRecord>> ListPostgresUsers(
    const std::string& conninfo) {
  EVO_ASSIGN_OR_RETURN(std::unique_ptr<PgConnection> db,
                       PgConnection::Open(conninfo));
  EVO_ASSIGN_OR_RETURN(
      const int64_t has_users,
      db->QueryInt("SELECT (to_regclass('users') IS NOT NULL)::integer"));
  if (has_users == 0) return std::vector<UserRecord>();
  return internal::ListUserRows(*db);
}

Coordination* GetPostgresCoordination(const Store& store) {
  const auto* pg = dynamic_cast<const internal::PgStoreImpl*>(&store);
  return pg != nullptr ? pg->backend().coordination() : nullptr;
}

PostgresStoreStats GetPostgresStoreStats(const Store& store) {
  const auto* pg = dynamic_cast<const internal::PgStoreImpl*>(&store);
  return pg != nullptr ? pg->backend().Stats() : PostgresStoreStats();
}

}  // namespace evo::storage

// The SQLite store's implementation class, shared by the files that define its
// methods (sqlite_store.cc: populations, genomes, users;
// sqlite_store_sessions.cc: sessions, events and the gallery). Internal to
// server/storage: everything else sees only store.h and sqlite_store.h.
#ifndef EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_
#define EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_

#include <sqlite3.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "server/storage/batch_writer.h"
#include "server/storage/file_lock.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
#include "server/base/status_macros.h"
#include "server/storage/store.h"

namespace evo::storage::internal {

inline int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// INVALID_ARGUMENT "NAME is NaN, which cannot be stored" for a NaN.
absl::Status NotNaN(double value, absl::string_view name);
// INVALID_ARGUMENT unless 1 <= limit <= 10000.
absl::Status CheckLimit(int limit);

// Replaces db's busy handler (busy_timeout) with one that polls the lock every
// 100 us for the first 20 ms, then every ms, and gives up after timeout_ms.
// SQLite's own sleeps 1, 2, 5, 10 ms... and so would hold a commit up to
// twice as long as the lock it waits for (a RESTART checkpoint's few ms).
void PollWhenBusy(sqlite3* db, int timeout_ms);

// The read-only connections; each is lent to one thread at a time.
class ReadPool {
 public:
  explicit ReadPool(std::vector<std::unique_ptr<Connection>> connections)
      : connections_(std::move(connections)) {
    for (auto& connection : connections_) free_.push_back(connection.get());
  }

  class Lease {
   public:
    Lease(ReadPool* pool, Connection* connection)
        : pool_(pool), connection_(connection) {}
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease() { pool_->Release(connection_); }
    Connection& connection() const { return *connection_; }

   private:
    ReadPool* pool_;
    Connection* connection_;
  };

  // Waits for a free connection.
  Connection* Take() {
    std::unique_lock<std::mutex> lock(mu_);
    freed_.wait(lock, [this] { return !free_.empty(); });
    Connection* connection = free_.back();
    free_.pop_back();
    return connection;
  }

 private:
  void Release(Connection* connection) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      free_.push_back(connection);
    }
    freed_.notify_one();
  }

  std::vector<std::unique_ptr<Connection>> connections_;
  // std::mutex, not absl::Mutex: see batch_writer.h.
  std::mutex mu_;
  std::condition_variable freed_;
  std::vector<Connection*> free_;  // guarded by mu_
};

// Keeps the WAL short without making commits pay for checkpoints.
//
// The writer's automatic checkpoints are off: a commit would otherwise copy the
// WAL back and sync the database file itself, and a write's p99 latency became
// a checkpoint's (several ms). Instead this thread checkpoints on its own
// connection, once a second and whenever a commit leaves kRestartFrames or
// more in the WAL (the writer's WAL hook wakes it):
//  * first PASSIVE, which waits for no one and copies back all it can;
//  * then, when the WAL still holds kRestartFrames or more, RESTART: it takes
//    the write lock (waiting at most ~kLockWaitMs for a batch to commit),
//    copies the few frames committed since, and waits (again at most
//    ~kLockWaitMs per lock) until no reader is using the WAL, so that the next
//    commit writes the WAL over from its start. The writer is held up only
//    while the checkpointer has the write lock: a few ms (a sync of the
//    database file), once per kRestartFrames written; past kLimitFrames the
//    RESTART waits up to kLongLockWaitMs for long reads to end.
// Why the RESTART: SQLite can only start the WAL over when a commit finds it
// entirely copied back and no reader in it. Under sustained writes PASSIVE
// never leaves it so (each commit appends while it copies), so the WAL only
// grew: 0.75-1.4 GB at 100,000 genomes in scale_bench.
//
// Backpressure: a commit that leaves kLimitFrames or more (the checkpointer
// starved of CPU, or its RESTARTs failing on busy readers) makes the writer
// thread wait in its WAL hook (after the commit, holding no lock) for the
// checkpointer's next round, at most kWriterWait. So the WAL's size is bounded
// by what a commit finds, not by how often a timer fires.
//
// Durability is unchanged: checkpoints copy only committed frames, sync the
// database file before the WAL may be reused, and a commit is acknowledged
// once it is in the WAL, as before.
class Checkpointer {
 public:
  // WAL frames (a page, 4 KiB by default, plus 24 bytes each). Each RESTART
  // holds the writer up for a sync of the database file, so not much lower:
  // at 1000 frames, service_bench's Mutate p99 went from 2-3 ms to 4.5-9.6 ms.
  static constexpr int kRestartFrames = 2000;              // ~8 MiB
  static constexpr int kLimitFrames = 4 * kRestartFrames;  // ~32 MiB
  // How long a RESTART waits for each lock (the writer's, a reader's), in ms;
  // past kLimitFrames as long as a read may take.
  static constexpr int kLockWaitMs = 20;
  static constexpr int kLongLockWaitMs = 1000;

  explicit Checkpointer(std::unique_ptr<Connection> db);
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;
  ~Checkpointer();

  // Hooks the writer connection's commits to this checkpointer and returns
  // it. Unwatch before this checkpointer goes.
  std::unique_ptr<Connection> Watch(std::unique_ptr<Connection> writer);
  static void Unwatch(Connection& writer);

 private:
  static constexpr std::chrono::milliseconds kInterval{1000};
  static constexpr std::chrono::milliseconds kWriterWait{5000};

  // sqlite3_wal_hook's callback, on the writer thread after each commit.
  static int OnCommit(void* self, sqlite3* db, const char* name, int frames);
  void AfterCommit(int frames);
  void Run();
  // One round: PASSIVE, then RESTART when the WAL is still long.
  void Checkpoint();

  std::unique_ptr<Connection> db_;
  std::mutex mu_;
  std::condition_variable wake_;   // a round requested, or stopping
  std::condition_variable round_;  // a round finished
  bool stopping_ = false;          // guarded by mu_
  bool requested_ = false;         // guarded by mu_
  bool running_ = false;           // a round in progress; guarded by mu_
  int64_t rounds_ = 0;             // rounds finished; guarded by mu_
  std::thread thread_;
};

class SqliteStoreImpl final : public Store {
 public:
  SqliteStoreImpl(std::unique_ptr<FileLock> lock,
                  std::unique_ptr<Connection> writer,
                  std::vector<std::unique_ptr<Connection>> readers,
                  std::unique_ptr<Connection> checkpointer, int max_batch,
                  int64_t schema_version)
      : lock_(std::move(lock)),
        checkpointer_(std::make_unique<Checkpointer>(std::move(checkpointer))),
        writer_(std::make_unique<internal::BatchWriter>(
            checkpointer_->Watch(std::move(writer)), max_batch)),
        readers_(std::make_unique<ReadPool>(std::move(readers))),
        schema_version_(schema_version) {}

  ~SqliteStoreImpl() override {
    // The writer's last commits may still wait for the checkpointer.
    std::unique_ptr<Connection> writer = writer_->Stop();
    if (writer != nullptr) Checkpointer::Unwatch(*writer);
    checkpointer_.reset();
    readers_.reset();
    if (writer != nullptr) {
      // Best effort: a failure here loses nothing (everything is committed).
      writer->Exec("PRAGMA optimize").IgnoreError();
      writer->Exec("PRAGMA wal_checkpoint(TRUNCATE)").IgnoreError();
    }
    writer.reset();
    lock_.reset();
  }

  SqliteStoreStats Stats() const {
    SqliteStoreStats stats;
    writer_->AddStats(&stats);
    stats.schema_version = schema_version_;
    return stats;
  }

  using Store::AddGenomes;
  using Store::CreatePopulation;
  absl::StatusOr<PopulationRecord> CreatePopulation(
      const PopulationRecord& population,
      const std::vector<NewGenome>& generation0, const Quota& quota) override;
  absl::StatusOr<PopulationRecord> GetPopulation(int64_t id) override;
  using Store::ListPopulations;
  absl::StatusOr<std::vector<PopulationRecord>> ListPopulations(
      int64_t after_id, int limit, const std::string& viewer) override;
  absl::Status DeletePopulation(int64_t id) override;
  absl::StatusOr<PopulationRecord> AddTargetGenerations(
      int64_t id, int64_t generations) override;
  absl::StatusOr<PopulationRecord> CancelEvolution(int64_t id) override;
  absl::StatusOr<std::vector<GenomeRecord>> AddGenomes(
      int64_t population_id, const std::vector<NewGenome>& genomes,
      const Quota& quota) override;
  absl::StatusOr<GenomeRecord> GetGenome(int64_t id) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListGenomes(
      const GenomeQuery& query) override;
  absl::StatusOr<GenerationSummary> SummarizeGeneration(
      int64_t population_id, int64_t generation) override;
  absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerations(
      int64_t population_id, int64_t first_generation, int limit) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListUnfinished() override;
  absl::Status MarkRunning(const std::vector<int64_t>& genome_ids) override;
  absl::Status RecordOutcomes(
      const std::vector<EvaluationOutcome>& outcomes) override;
  absl::StatusOr<std::vector<GenomeRecord>> AdvanceGeneration(
      int64_t population_id, int64_t from_generation,
      const Breeder& breed) override;
  using Store::AdvanceNow;
  absl::StatusOr<std::vector<GenomeRecord>> AdvanceNow(
      int64_t population_id, int64_t expected_generation, const Breeder& breed,
      const std::string& actor, const Quota& quota) override;
  absl::StatusOr<std::vector<GenomeRecord>> ListAncestors(int64_t genome_id,
                                                          int depth) override;
  absl::StatusOr<UserRecord> AddUser(const std::string& name,
                                     const std::string& token_sha256) override;
  absl::Status RevokeUser(const std::string& name) override;
  absl::StatusOr<UserRecord> FindUserByTokenHash(
      const std::string& token_sha256) override;
  absl::StatusOr<SessionRecord> CreateSession(
      const SessionRecord& session) override;
  absl::StatusOr<SessionRecord> GetSession(int64_t id) override;
  absl::StatusOr<SessionRecord> FindSessionByJoinCode(
      const std::string& join_code) override;
  using Store::SetSessionMember;
  absl::StatusOr<SessionRecord> SetSessionMember(
      int64_t session_id, const SessionMember& member,
      const std::string& actor) override;
  absl::StatusOr<SessionRecord> JoinSessionByCode(
      const std::string& join_code, const std::string& user) override;
  absl::StatusOr<SessionRecord> SetSessionJoinCode(
      int64_t session_id, const std::string& join_code) override;
  absl::StatusOr<SessionRecord> RemoveSessionMember(
      int64_t session_id, const std::string& user,
      const std::string& actor) override;
  absl::Status DeleteSession(int64_t session_id) override;
  absl::StatusOr<std::vector<SessionRecord>> ListSessions(
      const std::string& member, int64_t after_id, int limit) override;
  absl::StatusOr<bool> IsSessionBreeder(int64_t population_id,
                                        const std::string& user) override;
  absl::StatusOr<bool> IsSessionMember(int64_t population_id,
                                       const std::string& user) override;
  absl::StatusOr<std::vector<SessionEvent>> ListSessionEvents(
      int64_t session_id, int64_t after_id, int limit) override;
  absl::StatusOr<int64_t> LastSessionEventId(int64_t session_id) override;
  absl::StatusOr<PopulationRecord> SetVisibility(
      int64_t population_id, Visibility visibility) override;
  absl::StatusOr<GalleryEntry> Publish(int64_t genome_id,
                                       const std::string& title,
                                       const std::string& publisher) override;
  absl::StatusOr<GalleryEntry> GetGalleryEntry(int64_t id) override;
  absl::StatusOr<std::vector<GalleryEntry>> ListGallery(
      int64_t before_id, int limit, const std::string& species) override;
  absl::StatusOr<std::optional<int64_t>> FindGalleryEntry(
      int64_t genome_id) override;
  absl::Status Unpublish(int64_t entry_id) override;
  absl::Status SetVote(int64_t session_id, int64_t genome_id,
                       const std::string& user, int value) override;
  absl::Status SetPick(int64_t session_id, int64_t genome_id,
                       const std::string& user, bool picked) override;
  absl::StatusOr<std::vector<Ballot>> ListBallots(int64_t population_id,
                                                  int64_t generation) override;
  absl::StatusOr<int64_t> CountUnfinished() override;
  absl::StatusOr<int64_t> CountUnfinishedByOwner(
      const std::string& owner) override;
  absl::StatusOr<int64_t> DatabaseSizeBytes() override;

 private:
  // Runs `work` as one request of the writer's next batch (see batch_writer.h).
  template <typename T>
  absl::StatusOr<T> Write(
      absl::FunctionRef<absl::StatusOr<T>(Connection&)> work) {
    std::optional<T> result;
    EVO_RETURN_IF_ERROR(
        writer_->Submit([&](Connection& db) -> absl::Status {
          EVO_ASSIGN_OR_RETURN(result, work(db));
          return absl::OkStatus();
        }));
    return *std::move(result);
  }

  absl::Status WriteStatus(absl::FunctionRef<absl::Status(Connection&)> work) {
    return writer_->Submit(work);
  }

  // Runs `work` on a read connection, in one read transaction (one snapshot).
  template <typename T>
  absl::StatusOr<T> Read(
      absl::FunctionRef<absl::StatusOr<T>(Connection&)> work) {
    ReadPool::Lease lease(readers_.get(), readers_->Take());
    Connection& db = lease.connection();
    EVO_RETURN_IF_ERROR(db.Run("BEGIN"));
    absl::StatusOr<T> result = work(db);
    const absl::Status ended = db.Run(result.ok() ? "COMMIT" : "ROLLBACK");
    if (result.ok() && !ended.ok()) return ended;
    return result;
  }

  std::unique_ptr<FileLock> lock_;
  std::unique_ptr<Checkpointer> checkpointer_;
  std::unique_ptr<internal::BatchWriter> writer_;
  std::unique_ptr<ReadPool> readers_;
  const int64_t schema_version_;
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_

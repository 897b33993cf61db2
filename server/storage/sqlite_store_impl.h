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
#include "server/base/status_macros.h"
#include "server/storage/batch_writer.h"
#include "server/storage/checkpointer.h"
#include "server/storage/file_lock.h"
#include "server/storage/read_pool.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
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
    stats.wal_frames = checkpointer_->WalFrames();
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
  absl::StatusOr<int64_t> CountGenomes(const GenomeQuery& query) override;
  absl::StatusOr<int64_t> NewestGenomeId() override;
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

  // The engine's writes (outcomes, bred generations): behind the API's.
  template <typename T>
  absl::StatusOr<T> WriteBulk(
      absl::FunctionRef<absl::StatusOr<T>(Connection&)> work) {
    std::optional<T> result;
    EVO_RETURN_IF_ERROR(writer_->Submit(
        [&](Connection& db) -> absl::Status {
          EVO_ASSIGN_OR_RETURN(result, work(db));
          return absl::OkStatus();
        },
        internal::BatchWriter::Priority::kBulk));
    return *std::move(result);
  }
  absl::Status WriteStatusBulk(
      absl::FunctionRef<absl::Status(Connection&)> work) {
    return writer_->Submit(work, internal::BatchWriter::Priority::kBulk);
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

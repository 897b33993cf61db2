// Internal to server/storage: the SQLite backend of StoreLogic (store_logic.h)
// and the store type OpenSqliteStore makes. Everything else sees only store.h
// and sqlite_store.h.
#ifndef EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_
#define EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "server/base/status_macros.h"
#include "server/storage/batch_writer.h"
#include "server/storage/checkpointer.h"
#include "server/storage/file_lock.h"
#include "server/storage/read_pool.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_statements.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/store_logic.h"

namespace evo::storage::internal {

// Transactions on one SQLite file (sqlite_store.h describes the connections):
// writes go to the BatchWriter's thread, reads to a pooled read-only
// connection.
class SqliteBackend {
 public:
  using Db = Connection;

  SqliteBackend(std::unique_ptr<FileLock> lock,
                std::unique_ptr<Connection> writer,
                std::vector<std::unique_ptr<Connection>> readers,
                std::unique_ptr<Connection> checkpointer, int max_batch,
                int64_t schema_version)
      : lock_(std::move(lock)),
        checkpointer_(std::make_unique<Checkpointer>(std::move(checkpointer))),
        writer_(std::make_unique<BatchWriter>(
            checkpointer_->Watch(std::move(writer)), max_batch)),
        readers_(std::make_unique<ReadPool>(std::move(readers))),
        schema_version_(schema_version) {}

  ~SqliteBackend() {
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

  // Writes: one request of the writer's next batch (batch_writer.h), the
  // engine's bulk ones behind the API's. Reads: one read transaction on a
  // pooled connection (one snapshot). Each runs `work` once.
  absl::Status Run(Access access, absl::FunctionRef<absl::Status(Db&)> work) {
    if (access == Access::kWrite) return writer_->Submit(work);
    if (access == Access::kWriteBulk) {
      return writer_->Submit(work, BatchWriter::Priority::kBulk);
    }
    ReadPool::Lease lease(readers_.get(), readers_->Take());
    Connection& db = lease.connection();
    EVO_RETURN_IF_ERROR(db.Run("BEGIN"));
    const absl::Status result = work(db);
    const absl::Status ended = db.Run(result.ok() ? "COMMIT" : "ROLLBACK");
    if (result.ok() && !ended.ok()) return ended;
    return result;
  }

  SqliteStoreStats Stats() const {
    SqliteStoreStats stats;
    writer_->AddStats(&stats);
    stats.schema_version = schema_version_;
    stats.wal_frames = checkpointer_->WalFrames();
    return stats;
  }

 private:
  std::unique_ptr<FileLock> lock_;
  std::unique_ptr<Checkpointer> checkpointer_;
  std::unique_ptr<BatchWriter> writer_;
  std::unique_ptr<ReadPool> readers_;
  const int64_t schema_version_;
};

using SqliteStoreImpl = StoreLogic<SqliteBackend>;

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_SQLITE_STORE_IMPL_H_

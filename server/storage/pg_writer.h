// Internal to server/storage: the PostgreSQL store's writer thread, which
// batches concurrent writes into one transaction, as the SQLite store's
// BatchWriter does (batch_writer.h), so that they share one commit (one
// fsync) instead of queueing behind the writer lock one commit at a time.
//
// Every write is a request, run on the thread against its own connection.
// The thread takes what is queued (up to max_batch requests; interactive ones
// first, bulk ones never starved: write_queues.h), opens
// one transaction, runs the prologue (the writer lock and the coordinator
// check, pg_store.cc), runs each request in its own SAVEPOINT (a failing
// request rolls back only itself and gets its own error), COMMITs, and only
// then completes the requests. A batch that fails as a whole before COMMIT
// (a lost connection, a deadlock) runs again from the start, every request's
// work included, up to max_attempts times; a connection lost during COMMIT
// fails the batch's requests with UNAVAILABLE ("may or may not have been
// applied"), never with a guess.
#ifndef EVO_SERVER_STORAGE_PG_WRITER_H_
#define EVO_SERVER_STORAGE_PG_WRITER_H_

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "server/storage/pg_db.h"
#include "server/storage/pg_store.h"
#include "server/storage/write_queues.h"

namespace evo::storage::internal {

class PgWriter {
 public:
  using Work = absl::FunctionRef<absl::Status(PgConnection&)>;
  // Runs first in every batch's transaction; its error fails the batch.
  using Prologue = std::function<absl::Status(PgConnection&)>;
  enum class Priority { kInteractive, kBulk };

  // Starts the thread; it connects with `connect` (and again after a loss).
  PgWriter(PgConnect connect, Prologue prologue, int max_batch,
           int max_attempts);
  PgWriter(const PgWriter&) = delete;
  PgWriter& operator=(const PgWriter&) = delete;
  ~PgWriter();  // runs what is queued, then stops the thread

  // Runs `work` in the next batch and blocks until it is committed. Returns
  // work's error, or the batch's. FAILED_PRECONDITION when called from the
  // writer thread itself (from inside a Work: it would wait for itself).
  absl::Status Submit(Work work, Priority priority);

  // transactions, commits, retries and the duration histogram.
  void AddStats(PostgresStoreStats* stats) const;

 private:
  struct Request {
    explicit Request(Work w) : work(w) {}
    Work work;
    absl::Status status;  // set by the thread
    bool done = false;    // guarded by mu_
    std::condition_variable done_cv;
  };

  void Loop();
  void RunBatch(const std::vector<Request*>& batch);
  // One attempt; false when the whole batch should run again.
  bool Attempt(const std::vector<Request*>& batch, absl::Status* failure);
  void Record(double ms);

  const PgConnect connect_;
  const Prologue prologue_;
  const size_t max_batch_;
  const int max_attempts_;
  std::unique_ptr<PgConnection> connection_;  // touched only by the thread

  mutable std::mutex mu_;
  std::condition_variable work_cv_;
  WriteQueues<Request> queues_;  // guarded by mu_
  bool stopping_ = false;        // guarded by mu_
  std::thread thread_;
  std::thread::id thread_id_;

  std::atomic<int64_t> transactions_{0};
  std::atomic<int64_t> commits_{0};
  std::atomic<int64_t> retries_{0};
  std::array<std::atomic<int64_t>,
             SqliteStoreStats::kTransactionBucketsMs.size() + 1>
      buckets_{};
  std::atomic<int64_t> micros_{0};
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_PG_WRITER_H_

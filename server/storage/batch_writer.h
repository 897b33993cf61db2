// Internal to server/storage: the one writer thread and its batching.
//
// Every write is a request: a function run on the writer thread against the
// writer connection. The thread takes everything queued (up to max_batch),
// opens one transaction (BEGIN IMMEDIATE), runs each request inside its own
// SAVEPOINT (a failing request rolls back only itself and gets its own error),
// COMMITs, and only then completes the requests: Submit returns after the
// commit. So concurrent writers share one commit, and a read-then-write request
// is atomic (nothing else writes while it runs).
//
// Two priorities: interactive requests (API calls a user waits on) go ahead of
// bulk ones (the engine's outcomes and bred generations). While interactive
// requests wait, a batch takes only them, so one waits at most for the
// transaction already running, not for the bulk queue; after
// WriteQueues::kMaxInARow such batches with bulk requests waiting, one bulk
// batch runs, so bulk work is never starved.
#ifndef EVO_SERVER_STORAGE_BATCH_WRITER_H_
#define EVO_SERVER_STORAGE_BATCH_WRITER_H_

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "server/storage/sqlite_db.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/write_queues.h"

namespace evo::storage::internal {

class BatchWriter {
 public:
  // Runs inside the batch's transaction, in its own savepoint. An error rolls
  // back what it wrote and is returned by Submit.
  using Work = absl::FunctionRef<absl::Status(Connection& connection)>;
  enum class Priority { kInteractive, kBulk };

  // Starts the writer thread, which owns `connection` from now on.
  BatchWriter(std::unique_ptr<Connection> connection, int max_batch);
  BatchWriter(const BatchWriter&) = delete;
  BatchWriter& operator=(const BatchWriter&) = delete;
  ~BatchWriter();  // Stop()

  // Runs `work` in the next batch and blocks until that batch is committed.
  // Returns work's error, or the transaction's (then nothing of `work` is
  // kept). FAILED_PRECONDITION when called from the writer thread itself (from
  // inside a Work: it would wait for itself) or after Stop.
  absl::Status Submit(Work work, Priority priority = Priority::kInteractive);

  // Runs every queued request, stops the thread and hands the connection back
  // (null after the first call).
  std::unique_ptr<Connection> Stop();

  // Counters so far: requests, transactions, commits, largest batch.
  void AddStats(SqliteStoreStats* stats) const;

  // Requests waiting for the next batch, of both priorities (for tests).
  size_t Queued() const;

 private:
  struct Request {
    explicit Request(Work w) : work(w) {}
    Work work;
    absl::Status status;              // set by the writer thread
    bool done = false;                // guarded by mu_
    std::condition_variable done_cv;  // signalled when `done` is set
  };

  void Loop();
  void RunBatch(const std::vector<Request*>& batch);
  // Runs batch[begin, ...) in one transaction; returns where a transaction that
  // SQLite rolled back by itself stopped (batch.size() when none was).
  size_t RunTransaction(const std::vector<Request*>& batch, size_t begin);
  // RunTransaction without the timing.
  size_t RunTransactionBody(const std::vector<Request*>& batch, size_t begin);
  void RunInSavepoint(Request* request);

  const size_t max_batch_;
  std::unique_ptr<Connection> connection_;  // touched only by the thread

  // std::mutex rather than absl::Mutex: Debian's Abseil is not built with
  // ThreadSanitizer annotations, and this is the code TSan should check.
  mutable std::mutex mu_;
  std::condition_variable work_cv_;  // signalled on a new request, and on Stop
  WriteQueues<Request> queues_;      // guarded by mu_
  bool stopping_ = false;            // guarded by mu_

  std::thread thread_;
  std::thread::id thread_id_;

  std::atomic<int64_t> requests_{0};
  std::atomic<int64_t> failed_requests_{0};
  std::atomic<int64_t> transactions_{0};
  std::atomic<int64_t> commits_{0};
  std::atomic<int64_t> largest_batch_{0};
  // SqliteStoreStats' transaction histogram.
  std::array<std::atomic<int64_t>,
             SqliteStoreStats::kTransactionBucketsMs.size() + 1>
      transaction_buckets_{};
  std::atomic<int64_t> transaction_micros_{0};
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_BATCH_WRITER_H_

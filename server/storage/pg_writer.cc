#include "server/storage/pg_writer.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"

namespace evo::storage::internal {

PgWriter::PgWriter(PgConnect connect, Prologue prologue, int max_batch,
                   int max_attempts)
    : connect_(std::move(connect)),
      prologue_(std::move(prologue)),
      max_batch_(static_cast<size_t>(max_batch)),
      max_attempts_(max_attempts) {
  thread_ = std::thread([this] { Loop(); });
  thread_id_ = thread_.get_id();
}

PgWriter::~PgWriter() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  work_cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

absl::Status PgWriter::Submit(Work work, Priority priority) {
  if (std::this_thread::get_id() == thread_id_) {
    return absl::FailedPreconditionError(
        "a store write was called from inside a store write (a Breeder must "
        "not write to the store): it would wait for itself");
  }
  Request request(work);
  std::unique_lock<std::mutex> lock(mu_);
  if (stopping_) return absl::FailedPreconditionError("the store is closed");
  queues_.Push(&request, priority == Priority::kBulk);
  work_cv_.notify_one();
  request.done_cv.wait(lock, [&request] { return request.done; });
  return request.status;
}

void PgWriter::AddStats(PostgresStoreStats* stats) const {
  stats->transactions = transactions_.load();
  stats->commits = commits_.load();
  stats->retries = retries_.load();
  for (size_t i = 0; i < buckets_.size(); ++i) {
    stats->transaction_buckets[i] = buckets_[i].load();
  }
  stats->transaction_seconds = static_cast<double>(micros_.load()) / 1e6;
}

void PgWriter::Loop() {
  std::vector<Request*> batch;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [this] { return !queues_.empty() || stopping_; });
      if (queues_.empty()) return;  // stopping, and everything is done
      queues_.TakeBatch(max_batch_, &batch);
    }
    RunBatch(batch);
    // Notified under the lock: once `done` is seen, the request may be gone.
    std::lock_guard<std::mutex> lock(mu_);
    for (Request* request : batch) {
      request->done = true;
      request->done_cv.notify_one();
    }
  }
}

void PgWriter::RunBatch(const std::vector<Request*>& batch) {
  absl::Status failure;
  for (int attempt = 1; attempt <= max_attempts_; ++attempt) {
    if (attempt > 1) {
      retries_.fetch_add(1, std::memory_order_relaxed);
      // 1 ms doubling to 32 ms: a restarting server, a deadlock's partner.
      std::this_thread::sleep_for(
          std::chrono::milliseconds(1 << std::min(attempt - 2, 5)));
    }
    if (Attempt(batch, &failure)) return;
  }
  for (Request* request : batch) {
    request->status =
        absl::Status(failure.code(),
                     absl::StrCat("a PostgreSQL write failed ", max_attempts_,
                                  " times in a row: ", failure.message()));
  }
}

bool PgWriter::Attempt(const std::vector<Request*>& batch,
                       absl::Status* failure) {
  if (connection_ == nullptr || connection_->Broken()) {
    absl::StatusOr<std::unique_ptr<PgConnection>> opened = connect_();
    if (!opened.ok()) {
      *failure = opened.status();
      return false;
    }
    connection_ = *std::move(opened);
  }
  PgConnection& db = *connection_;
  const auto start = std::chrono::steady_clock::now();
  transactions_.fetch_add(1, std::memory_order_relaxed);
  // Fails the whole batch: run again when it may succeed, else give up.
  const auto whole = [&](const absl::Status& status) {
    if (!db.Broken()) db.Exec("ROLLBACK").IgnoreError();
    *failure = status;
    if (IsRetryable(status)) return false;
    for (Request* request : batch) request->status = status;
    return true;
  };
  absl::Status status = db.Exec("BEGIN ISOLATION LEVEL READ COMMITTED");
  if (status.ok()) status = prologue_(db);
  if (!status.ok()) return whole(status);
  for (Request* request : batch) {
    status = db.Exec("SAVEPOINT request");
    if (status.ok()) {
      request->status = request->work(db);
      status = request->status.ok() ? db.Exec("RELEASE request")
                                    : db.Exec("ROLLBACK TO request");
    }
    if (!status.ok()) return whole(status);  // the transaction is lost
  }
  status = db.Exec("COMMIT");
  const double ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start)
                        .count();
  Record(ms);
  if (status.ok()) {
    commits_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  if (IsConnectionLost(status)) {
    for (Request* request : batch) {
      request->status = absl::UnavailableError(absl::StrCat(
          "the connection to PostgreSQL was lost while committing; the "
          "write may or may not have been applied (",
          status.message(), ")"));
    }
    return true;
  }
  return whole(status);
}

void PgWriter::Record(double ms) {
  const auto& bounds = SqliteStoreStats::kTransactionBucketsMs;
  const size_t bucket = static_cast<size_t>(
      std::lower_bound(bounds.begin(), bounds.end(), ms) - bounds.begin());
  buckets_[bucket].fetch_add(1, std::memory_order_relaxed);
  micros_.fetch_add(static_cast<int64_t>(ms * 1e3), std::memory_order_relaxed);
}

}  // namespace evo::storage::internal

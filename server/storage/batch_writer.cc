#include "server/storage/batch_writer.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"

namespace evo::storage::internal {

BatchWriter::BatchWriter(std::unique_ptr<Connection> connection, int max_batch)
    : max_batch_(static_cast<size_t>(std::max(1, max_batch))),
      connection_(std::move(connection)) {
  thread_ = std::thread([this] { Loop(); });
  thread_id_ = thread_.get_id();
}

BatchWriter::~BatchWriter() { Stop(); }

absl::Status BatchWriter::Submit(Work work, Priority priority) {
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

std::unique_ptr<Connection> BatchWriter::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  work_cv_.notify_one();
  if (thread_.joinable()) thread_.join();
  return std::move(connection_);
}

void BatchWriter::AddStats(SqliteStoreStats* stats) const {
  stats->write_requests = requests_.load();
  stats->failed_requests = failed_requests_.load();
  stats->transactions = transactions_.load();
  stats->commits = commits_.load();
  stats->largest_batch = largest_batch_.load();
  for (size_t i = 0; i < transaction_buckets_.size(); ++i) {
    stats->transaction_buckets[i] = transaction_buckets_[i].load();
  }
  stats->transaction_seconds =
      static_cast<double>(transaction_micros_.load()) / 1e6;
}

size_t BatchWriter::Queued() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queues_.size();
}

void BatchWriter::Loop() {
  std::vector<Request*> batch;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [this] { return !queues_.empty() || stopping_; });
      if (queues_.empty()) return;  // stopping, and everything is done
      queues_.TakeBatch(max_batch_, &batch);
    }
    RunBatch(batch);
    int64_t failed = 0;
    for (const Request* request : batch) failed += request->status.ok() ? 0 : 1;
    requests_ += static_cast<int64_t>(batch.size());
    failed_requests_ += failed;
    if (static_cast<int64_t>(batch.size()) > largest_batch_.load()) {
      largest_batch_ = static_cast<int64_t>(batch.size());
    }
    {
      // Notified under the lock: once `done` is seen, the request (and its
      // condition variable) may be gone with its Submit.
      std::lock_guard<std::mutex> lock(mu_);
      for (Request* request : batch) {
        request->done = true;
        request->done_cv.notify_one();
      }
    }
  }
}

void BatchWriter::RunBatch(const std::vector<Request*>& batch) {
  size_t begin = 0;
  while (begin < batch.size()) {
    const size_t lost_at = RunTransaction(batch, begin);
    if (lost_at == batch.size()) return;
    // SQLite rolled the whole transaction back after batch[lost_at] (e.g. disk
    // full): what the requests before it wrote is gone too. They fail; the rest
    // run in a new transaction.
    for (size_t i = begin; i < lost_at; ++i) {
      if (batch[i]->status.ok()) {
        batch[i]->status =
            absl::Status(batch[lost_at]->status.code(),
                         absl::StrCat("the transaction was rolled back: ",
                                      batch[lost_at]->status.message()));
      }
    }
    begin = lost_at + 1;
  }
}

size_t BatchWriter::RunTransaction(const std::vector<Request*>& batch,
                                   size_t begin) {
  const auto start = std::chrono::steady_clock::now();
  const size_t stopped = RunTransactionBody(batch, begin);
  const double ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start)
                        .count();
  const auto& bounds = SqliteStoreStats::kTransactionBucketsMs;
  const size_t bucket = static_cast<size_t>(
      std::lower_bound(bounds.begin(), bounds.end(), ms) - bounds.begin());
  ++transaction_buckets_[bucket];
  transaction_micros_ += static_cast<int64_t>(ms * 1e3);
  return stopped;
}

size_t BatchWriter::RunTransactionBody(const std::vector<Request*>& batch,
                                       size_t begin) {
  ++transactions_;
  absl::StatusOr<Transaction> transaction =
      Transaction::Begin(connection_.get());
  if (!transaction.ok()) {
    for (size_t i = begin; i < batch.size(); ++i) {
      batch[i]->status = transaction.status();
    }
    return batch.size();
  }
  for (size_t i = begin; i < batch.size(); ++i) {
    RunInSavepoint(batch[i]);
    if (!connection_->InTransaction()) return i;  // SQLite rolled it back
  }
  const absl::Status committed = transaction->Commit();
  if (committed.ok()) {
    ++commits_;
    return batch.size();
  }
  for (size_t i = begin; i < batch.size(); ++i) {
    if (batch[i]->status.ok()) batch[i]->status = committed;
  }
  return batch.size();
}

void BatchWriter::RunInSavepoint(Request* request) {
  request->status = connection_->Run("SAVEPOINT request");
  if (!request->status.ok()) return;
  request->status = request->work(*connection_);
  if (request->status.ok()) {
    request->status = connection_->Run("RELEASE request");
    if (request->status.ok()) return;
  }
  if (connection_->InTransaction()) {
    connection_->Run("ROLLBACK TO request").IgnoreError();
    connection_->Run("RELEASE request").IgnoreError();
  }
}

}  // namespace evo::storage::internal

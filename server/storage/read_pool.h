// Internal to server/storage: the SQLite store's read-only connections, lent
// to one thread at a time. Thread-safe.
#ifndef EVO_SERVER_STORAGE_READ_POOL_H_
#define EVO_SERVER_STORAGE_READ_POOL_H_

#include <condition_variable>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "server/storage/sqlite_db.h"

namespace evo::storage::internal {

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

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_READ_POOL_H_

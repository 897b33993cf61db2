// Internal to server/storage: the two priority queues of a writer thread
// (batch_writer.h for SQLite, pg_writer.h for PostgreSQL) and the rule that
// picks each batch from them.
#ifndef EVO_SERVER_STORAGE_WRITE_QUEUES_H_
#define EVO_SERVER_STORAGE_WRITE_QUEUES_H_

#include <algorithm>
#include <cstddef>
#include <deque>
#include <vector>

namespace evo::storage::internal {

// Interactive requests (API calls a user waits on) go ahead of bulk ones (the
// engine's). While interactive requests wait, a batch takes only them, so one
// waits at most for the transaction already running; after kMaxInARow such
// batches with bulk requests waiting, one bulk batch runs, so bulk work is
// never starved. Not thread-safe: the writer's mutex guards it.
template <typename Request>
class WriteQueues {
 public:
  static constexpr int kMaxInARow = 4;

  void Push(Request* request, bool bulk) {
    (bulk ? bulk_ : interactive_).push_back(request);
  }
  bool empty() const { return interactive_.empty() && bulk_.empty(); }
  size_t size() const { return interactive_.size() + bulk_.size(); }

  // Moves the next batch (at most max_batch requests) into *batch.
  // Precondition: !empty().
  void TakeBatch(size_t max_batch, std::vector<Request*>* batch) {
    const bool bulk_turn =
        interactive_.empty() || (!bulk_.empty() && in_a_row_ >= kMaxInARow);
    std::deque<Request*>& from = bulk_turn ? bulk_ : interactive_;
    in_a_row_ = bulk_turn || bulk_.empty() ? 0 : in_a_row_ + 1;
    const size_t n = std::min(from.size(), max_batch);
    batch->assign(from.begin(), from.begin() + static_cast<long>(n));
    from.erase(from.begin(), from.begin() + static_cast<long>(n));
  }

 private:
  std::deque<Request*> interactive_;
  std::deque<Request*> bulk_;
  int in_a_row_ = 0;  // interactive batches taken while bulk ones waited
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_WRITE_QUEUES_H_

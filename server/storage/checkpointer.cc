#include "server/storage/checkpointer.h"

#include <utility>

namespace evo::storage::internal {

Checkpointer::Checkpointer(std::unique_ptr<Connection> db)
    : db_(std::move(db)) {
  // sqlite3_wal_checkpoint_v2 does nothing (and reports -1 frames) on a
  // connection that has not opened the WAL yet; its first read opens it.
  db_->QueryInt("PRAGMA schema_version").IgnoreError();
  thread_ = std::thread([this] { Run(); });
}

Checkpointer::~Checkpointer() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  wake_.notify_one();
  round_.notify_all();
  thread_.join();
}

std::unique_ptr<Connection> Checkpointer::Watch(
    std::unique_ptr<Connection> writer) {
  sqlite3_wal_hook(writer->db(), &Checkpointer::OnCommit, this);
  return writer;
}

void Checkpointer::Unwatch(Connection& writer) {
  sqlite3_wal_hook(writer.db(), nullptr, nullptr);
}

int Checkpointer::OnCommit(void* self, sqlite3* /*db*/, const char* /*name*/,
                           int frames) {
  static_cast<Checkpointer*>(self)->AfterCommit(frames);
  return SQLITE_OK;
}

void Checkpointer::AfterCommit(int frames) {
  wal_frames_.store(frames);
  if (frames < kRestartFrames) return;
  std::unique_lock<std::mutex> lock(mu_);
  if (!requested_) {
    requested_ = true;
    wake_.notify_one();
  }
  if (frames < kLimitFrames) return;
  // A round already running may have looked at the WAL before this commit.
  const int64_t until = rounds_ + (running_ ? 2 : 1);
  round_.wait_for(lock, kWriterWait,
                  [&] { return rounds_ >= until || stopping_; });
}

void Checkpointer::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    wake_.wait_for(lock, kInterval, [this] { return stopping_ || requested_; });
    if (stopping_) return;
    requested_ = false;
    running_ = true;
    lock.unlock();
    Checkpoint();
    lock.lock();
    running_ = false;
    ++rounds_;
    round_.notify_all();
  }
}

void Checkpointer::Checkpoint() {
  // Best effort: a busy or failed checkpoint is retried at the next round.
  int frames = 0, copied = 0;
  const int passive = sqlite3_wal_checkpoint_v2(
      db_->db(), nullptr, SQLITE_CHECKPOINT_PASSIVE, &frames, &copied);
  if (passive != SQLITE_OK || frames < kRestartFrames) return;
  PollWhenBusy(db_->db(),
               frames >= kLimitFrames ? kLongLockWaitMs : kLockWaitMs);
  sqlite3_wal_checkpoint_v2(db_->db(), nullptr, SQLITE_CHECKPOINT_RESTART,
                            &frames, &copied);
}

}  // namespace evo::storage::internal

// Internal to server/storage: the SQLite store's checkpoint thread.
#ifndef EVO_SERVER_STORAGE_CHECKPOINTER_H_
#define EVO_SERVER_STORAGE_CHECKPOINTER_H_

#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "server/storage/sqlite_db.h"

namespace evo::storage::internal {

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

  // Frames in the WAL after the latest commit (0 before the first): how far
  // checkpoints lag behind. Thread-safe.
  int64_t WalFrames() const { return wal_frames_.load(); }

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
  std::atomic<int64_t> wal_frames_{0};
  std::thread thread_;
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_CHECKPOINTER_H_

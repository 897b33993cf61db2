// Internal to server/storage: the guard that makes one store the only owner of
// its database file.
//
// The lock is an exclusive flock(2) on the database file itself, so it belongs
// to the file's inode, not to the name it was opened by: a second store reached
// through a symlink, a bind mount or a relative path is refused like one on the
// same name. SQLite's own locks are POSIX fcntl locks, which on Linux never
// interact with flock, so holding this one costs SQLite nothing.
//
// A database with more than one hard link is refused outright. SQLite names the
// write-ahead log after the path it was given ("<path>-wal"), so two names of
// one file have two logs: a server started by the second name after a crash
// would not see the committed transactions waiting in the first name's log,
// and a later replay of that log would corrupt the file.
//
// POSIX locks are per process and inode, and closing *any* descriptor of the
// inode drops all of them. So while this process has a store on the file, it
// must never open and close the file again: TryAcquire first consults a table
// of the inodes this process holds, and answers "in use" without touching the
// file.
//
// Thread-safe.
#ifndef EVO_SERVER_STORAGE_FILE_LOCK_H_
#define EVO_SERVER_STORAGE_FILE_LOCK_H_

#include <sys/types.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace evo::storage::internal {

class FileLock {
 public:
  // Opens `database` (creating it empty, mode 0600, when missing; an empty
  // file is an empty SQLite database) and locks it. nullptr (and OK) when
  // another store, in this process or another, holds it. FAILED_PRECONDITION
  // for a file that is not a regular file or has more than one hard link;
  // INTERNAL for other file-system errors, with the path and errno's text.
  static absl::StatusOr<std::unique_ptr<FileLock>> TryAcquire(
      const std::string& database);
  // As TryAcquire, but FAILED_PRECONDITION "the database PATH is in use by
  // another evod or store" when it is held.
  static absl::StatusOr<std::unique_ptr<FileLock>> Acquire(
      const std::string& database);

  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  // Releases the lock. Call it only after every SQLite connection of this
  // process to the file is closed (closing the descriptor drops their locks).
  ~FileLock();

 private:
  FileLock(int fd, dev_t device, ino_t inode)
      : fd_(fd), device_(device), inode_(inode) {}
  int fd_;
  dev_t device_;
  ino_t inode_;
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_FILE_LOCK_H_

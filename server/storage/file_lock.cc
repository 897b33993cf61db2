#include "server/storage/file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>
#include <set>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace evo::storage::internal {
namespace {

using InodeId = std::pair<dev_t, ino_t>;

// The inodes this process holds a FileLock on, and descriptors that must stay
// open (see Park). Guarded by HeldMutex().
std::mutex& HeldMutex() {
  static std::mutex* mu = new std::mutex;
  return *mu;
}
std::set<InodeId>& Held() {
  static std::set<InodeId>* held = new std::set<InodeId>;
  return *held;
}

// Keeps `fd` open for the life of the process. Used only if the name was
// switched to a held inode between stat and open: closing the descriptor
// would drop this process's SQLite locks on that inode.
void Park(int fd) {
  static std::vector<int>* parked = new std::vector<int>;
  parked->push_back(fd);
}

absl::Status Errno(absl::string_view what, const std::string& path, int error) {
  return absl::InternalError(
      absl::StrCat("cannot ", what, " ", path, ": ", std::strerror(error)));
}

absl::Status CheckFile(const std::string& path, const struct stat& info) {
  if (!S_ISREG(info.st_mode)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the database ", path, " is not a regular file"));
  }
  if (info.st_nlink > 1) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the database ", path, " has ", info.st_nlink,
        " hard links; SQLite names its write-ahead log after the path, so "
        "a database reachable by two names can lose or corrupt commits. "
        "Remove the other links (find / -samefile ",
        path, ") or use a copy"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<FileLock>> FileLock::TryAcquire(
    const std::string& database) {
  std::lock_guard<std::mutex> guard(HeldMutex());
  struct stat info;
  if (stat(database.c_str(), &info) == 0) {
    if (Held().count({info.st_dev, info.st_ino}) > 0) return nullptr;
  } else if (errno != ENOENT) {
    return Errno("stat", database, errno);
  }
  // 0600: the file holds every private population and the token hashes.
  // SQLite gives the -wal and -shm files the database's own mode.
  const int fd = open(database.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) return Errno("open", database, errno);
  if (fstat(fd, &info) != 0) {
    const int error = errno;
    close(fd);
    return Errno("stat", database, error);
  }
  const InodeId id{info.st_dev, info.st_ino};
  if (Held().count(id) > 0) {
    Park(fd);
    return nullptr;
  }
  if (absl::Status checked = CheckFile(database, info); !checked.ok()) {
    close(fd);
    return checked;
  }
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    close(fd);
    if (error == EWOULDBLOCK) return nullptr;
    return Errno("lock", database, error);
  }
  Held().insert(id);
  return std::unique_ptr<FileLock>(new FileLock(fd, id.first, id.second));
}

absl::StatusOr<std::unique_ptr<FileLock>> FileLock::Acquire(
    const std::string& database) {
  absl::StatusOr<std::unique_ptr<FileLock>> lock = TryAcquire(database);
  if (lock.ok() && *lock == nullptr) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the database ", database,
        " is in use by another evod or store (it holds a lock on the file)"));
  }
  return lock;
}

FileLock::~FileLock() {
  std::lock_guard<std::mutex> guard(HeldMutex());
  close(fd_);
  Held().erase({device_, inode_});
}

}  // namespace evo::storage::internal

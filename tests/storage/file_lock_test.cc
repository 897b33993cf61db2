// The store's ownership of its database file (server/storage/file_lock.h) and
// the integrity check at open, on real files.
#include "server/storage/file_lock.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/storage/sqlite_store.h"
#include "tests/storage/test_util.h"

namespace evo::storage::testing {
namespace {

using ::testing::HasSubstr;

// The POSIX (fcntl) locks this process holds on `path`'s inode, as
// /proc/locks lists them. SQLite's connections hold some for their lifetime.
int PosixLocksOnFile(const std::string& path) {
  struct stat info;
  if (stat(path.c_str(), &info) != 0) return -1;
  const std::string inode = absl::StrCat(":", info.st_ino, " ");
  std::ifstream locks("/proc/locks");
  std::string line;
  int count = 0;
  while (std::getline(locks, line)) {
    if (line.find("POSIX") != std::string::npos &&
        line.find(absl::StrCat(" ", getpid(), " ")) != std::string::npos &&
        line.find(inode) != std::string::npos) {
      ++count;
    }
  }
  return count;
}

TEST(FileLockTest, EverySecondStoreOnTheFileIsRefusedByAnyName) {
  const std::string path = FreshDatabasePath();
  const std::string symlinked = path + ".symlink";
  std::remove(symlinked.c_str());
  std::unique_ptr<Store> store = OpenSqliteStore(path).value();
  ASSERT_EQ(symlink(path.c_str(), symlinked.c_str()), 0);
  const std::string dir = path.substr(0, path.rfind('/'));
  const std::string dotted = dir + "/./" + path.substr(path.rfind('/') + 1);
  for (const std::string& name : {path, symlinked, dotted}) {
    const absl::Status second = OpenSqliteStore(name).status();
    EXPECT_EQ(second.code(), absl::StatusCode::kFailedPrecondition) << name;
    EXPECT_THAT(second.message(), HasSubstr("is in use by another evod"));
  }
  store.reset();
  EXPECT_TRUE(OpenSqliteStore(symlinked).ok());
  std::remove(symlinked.c_str());
}

// Refusing a second store in this process must not close a descriptor of the
// file: that would drop every POSIX lock SQLite holds on it.
TEST(FileLockTest, ARefusedSecondStoreLeavesSqlitesLocksInPlace) {
  const std::string path = FreshDatabasePath();
  std::unique_ptr<Store> store = OpenSqliteStore(path).value();
  ASSERT_TRUE(store->CreatePopulation(SamplePopulation(), SampleGeneration(4)).ok());
  const int before = PosixLocksOnFile(path);
  ASSERT_GT(before, 0) << "SQLite holds no lock on the file to watch";
  EXPECT_FALSE(OpenSqliteStore(path).ok());
  EXPECT_EQ(PosixLocksOnFile(path), before);
}

TEST(FileLockTest, ADatabaseWithTwoHardLinksIsRefused) {
  const std::string path = FreshDatabasePath();
  ASSERT_TRUE(OpenSqliteStore(path).ok());
  const std::string linked = path + ".link";
  std::remove(linked.c_str());
  ASSERT_EQ(link(path.c_str(), linked.c_str()), 0);
  for (const std::string& name : {path, linked}) {
    const absl::Status opened = OpenSqliteStore(name).status();
    EXPECT_EQ(opened.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(opened.message(), HasSubstr("has 2 hard links")) << opened;
  }
  ASSERT_EQ(unlink(linked.c_str()), 0);
  EXPECT_TRUE(OpenSqliteStore(path).ok());
}

TEST(FileLockTest, ADirectoryIsNotADatabase) {
  const std::string path = FreshDatabasePath();
  ASSERT_EQ(mkdir(path.c_str(), 0700), 0);
  const absl::Status opened = OpenSqliteStore(path).status();
  EXPECT_FALSE(opened.ok());
  EXPECT_THAT(opened.message(), HasSubstr(path));
  rmdir(path.c_str());
}

TEST(FileLockTest, NewFilesAreOwnerOnly) {
  const std::string path = FreshDatabasePath();
  const mode_t old_umask = umask(0);  // even with a permissive umask
  std::unique_ptr<Store> store = OpenSqliteStore(path).value();
  umask(old_umask);
  ASSERT_TRUE(store->CreatePopulation(SamplePopulation(), SampleGeneration(4)).ok());
  for (const char* suffix : {"", "-wal", "-shm"}) {
    struct stat info;
    ASSERT_EQ(stat((path + suffix).c_str(), &info), 0) << suffix;
    EXPECT_EQ(info.st_mode & 0777, 0600u) << suffix;
  }
}

// A damaged page is found when the store opens, not when a write touches it.
TEST(FileLockTest, ACorruptDatabaseIsRefusedAtOpen) {
  const std::string path = FreshDatabasePath();
  {
    std::unique_ptr<Store> store = OpenSqliteStore(path).value();
    for (int i = 0; i < 200; ++i) {
      ASSERT_TRUE(store->CreatePopulation(SamplePopulation(
                      absl::StrCat("population number ", i)), SampleGeneration(4)).ok());
    }
  }  // checkpointed into the main file
  struct stat info;
  ASSERT_EQ(stat(path.c_str(), &info), 0);
  const int page = 4096;
  ASSERT_GE(info.st_size, 6 * page);
  {
    // Garbage over the middle of the last two pages (table and index data,
    // not the schema), past their headers.
    const int fd = open(path.c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    const std::string junk(page / 2, '\x5a');
    for (off_t at = info.st_size - 2 * page; at < info.st_size; at += page) {
      ASSERT_EQ(pwrite(fd, junk.data(), junk.size(), at + 16),
                static_cast<ssize_t>(junk.size()));
    }
    close(fd);
  }
  const absl::Status opened = OpenSqliteStore(path).status();
  EXPECT_EQ(opened.code(), absl::StatusCode::kFailedPrecondition) << opened;
  EXPECT_THAT(opened.message(), HasSubstr("is corrupt (PRAGMA quick_check"));
  EXPECT_THAT(opened.message(), HasSubstr("restore it from a backup"));
  EXPECT_THAT(opened.message(), HasSubstr(path));
}

TEST(FileLockTest, AFileThatIsNoDatabaseIsRefused) {
  const std::string path = FreshDatabasePath();
  std::ofstream(path) << std::string(8192, 'x');
  const absl::Status opened = OpenSqliteStore(path).status();
  EXPECT_EQ(opened.code(), absl::StatusCode::kFailedPrecondition) << opened;
  EXPECT_THAT(opened.message(), HasSubstr("is not an SQLite database"));
}

}  // namespace
}  // namespace evo::storage::testing

// The tests' PostgreSQL 15 (a real server, never a mock): the one ctest's
// "postgres" fixture started for the whole run (tests/storage/CMakeLists.txt),
// or, when a test binary runs by hand, one started for this process with
// tests/storage/postgres_test_server and stopped when it exits.
#ifndef EVO_TESTS_STORAGE_POSTGRES_SERVER_H_
#define EVO_TESTS_STORAGE_POSTGRES_SERVER_H_

#include <string>

#include "absl/status/statusor.h"

namespace evo::testing {

// A fresh, empty database on the tests' server: its libpq connection string
// ("host=/tmp/... port=5432 user=evo dbname=evo_..."). FAILED_PRECONDITION,
// saying what to install, when PostgreSQL's server is not on the machine: the
// tests fail then, they do not pass silently.
absl::StatusOr<std::string> NewPostgresDatabase();

// The same database as a postgresql:// URI (evod --db), socket directory
// percent-encoded.
std::string PostgresUri(const std::string& conninfo);

}  // namespace evo::testing

#endif  // EVO_TESTS_STORAGE_POSTGRES_SERVER_H_

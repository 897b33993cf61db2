#include "tests/storage/postgres_server.h"

#include <libpq-fe.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace evo::testing {
namespace {

std::string& PrivateServerDir() {
  static std::string dir;
  return dir;
}

void StopPrivateServer() {
  const std::string command =
      absl::StrCat(EVO_TEST_POSTGRES_SCRIPT, " stop ", PrivateServerDir(),
                   " >/dev/null 2>&1");
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "could not stop the test PostgreSQL in %s\n",
                 PrivateServerDir().c_str());
  }
}

// The server's connection string without a database name.
absl::StatusOr<std::string> Server() {
  static std::once_flag once;
  static absl::StatusOr<std::string> server;
  std::call_once(once, [] {
    struct stat info;
    const std::string shared = EVO_TEST_POSTGRES_DIR;
    if (::stat((shared + "/.s.PGSQL.5432").c_str(), &info) == 0) {
      server = absl::StrCat("host=", shared, " port=5432 user=evo");
      return;
    }
    PrivateServerDir() = absl::StrCat("/tmp/evo-test-postgres-", getpid());
    const std::string command =
        absl::StrCat(EVO_TEST_POSTGRES_SCRIPT, " start ", PrivateServerDir(),
                     " ", getpid(), " 2>&1");
    FILE* out = popen(command.c_str(), "r");
    std::string printed;
    char buffer[512];
    while (out != nullptr &&
           std::fgets(buffer, sizeof buffer, out) != nullptr) {
      printed += buffer;
    }
    const int rc = out != nullptr ? pclose(out) : -1;
    if (rc != 0) {
      server = absl::FailedPreconditionError(
          absl::StrCat("the tests' PostgreSQL did not start (",
                       EVO_TEST_POSTGRES_SCRIPT, "): ", printed));
      return;
    }
    std::atexit(StopPrivateServer);
    server = std::string(absl::StripTrailingAsciiWhitespace(printed));
  });
  return server;
}

}  // namespace

absl::StatusOr<std::string> NewPostgresDatabase() {
  absl::StatusOr<std::string> server = Server();
  if (!server.ok()) return server.status();
  static std::atomic<int> counter{0};
  const std::string name =
      absl::StrCat("evo_", getpid(), "_", counter++, "_", std::rand() % 100000);
  PGconn* conn = PQconnectdb(absl::StrCat(*server, " dbname=postgres").c_str());
  if (PQstatus(conn) != CONNECTION_OK) {
    const std::string message = PQerrorMessage(conn);
    PQfinish(conn);
    return absl::UnavailableError(
        absl::StrCat("cannot reach the tests' PostgreSQL: ", message));
  }
  PGresult* result =
      PQexec(conn, absl::StrCat("CREATE DATABASE ", name).c_str());
  const bool created = PQresultStatus(result) == PGRES_COMMAND_OK;
  const std::string message = PQresultErrorMessage(result);
  PQclear(result);
  PQfinish(conn);
  if (!created) {
    return absl::InternalError(absl::StrCat("CREATE DATABASE: ", message));
  }
  return absl::StrCat(*server, " dbname=", name);
}

std::string PostgresUri(const std::string& conninfo) {
  std::string host, port, user, dbname;
  for (absl::string_view field : absl::StrSplit(conninfo, ' ')) {
    if (absl::ConsumePrefix(&field, "host=")) host = std::string(field);
    if (absl::ConsumePrefix(&field, "port=")) port = std::string(field);
    if (absl::ConsumePrefix(&field, "user=")) user = std::string(field);
    if (absl::ConsumePrefix(&field, "dbname=")) dbname = std::string(field);
  }
  std::string encoded;
  for (const char c : host) {
    if (c == '/') {
      encoded += "%2F";
    } else {
      encoded += c;
    }
  }
  return absl::StrCat("postgresql://", user, "@", encoded, ":", port, "/",
                      dbname);
}

}  // namespace evo::testing

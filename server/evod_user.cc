#include "server/evod_user.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/flags/declare.h"
#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "evo_version.h"
#include "server/base/command_line.h"
#include "server/service/auth.h"
#include "server/storage/open_store.h"

ABSL_DECLARE_FLAG(std::string, db);  // evod's (server/main.cc)
ABSL_FLAG(bool, create, false,
          "(add) make the database if there is none at --db; without it a "
          "missing file is an error, not a new empty database");

namespace evo {
namespace {

const base::CommandLine& UserCommandLine() {
  static const base::CommandLine* line = new base::CommandLine{
      .synopsis =
          "evod user add NAME [--db DB] [--create]\n"
          "       evod user revoke NAME [--db DB]\n"
          "       evod user list [--db DB]\n",
      .flags = {base::Flag(FLAGS_db, "DB"), base::Flag(FLAGS_create)},
      .max_positional = 3,  // "user", the verb, NAME
      .epilogue =
          "add makes a user and prints its API token once (the database keeps "
          "only its SHA-256);\nrevoke stops the token working at once; list "
          "shows the users, and whether each is\nrevoked. evod may be serving "
          "the database meanwhile.\n",
  };
  return *line;
}

int Usage(const std::string& error) {
  std::fprintf(stderr, "evod: %s (evod user --help)\n", error.c_str());
  return 2;
}

int Failed(const absl::Status& status) {
  std::fprintf(stderr, "evod: %s\n", status.ToString().c_str());
  return 1;
}

// A missing database: an error naming the path and the way out.
int NoDatabase(const std::string& db, bool can_create) {
  std::fprintf(stderr, "evod: no database at %s (give --db PATH of evod's database%s)\n",
               db.c_str(), can_create ? ", or --create to make a new one" : "");
  return 1;
}

int AddUser(const std::string& db, const std::string& name) {
  absl::StatusOr<std::string> token = service::NewToken();
  if (!token.ok()) return Failed(token.status());
  absl::StatusOr<storage::UserRecord> user =
      storage::AddUserTo(db, name, service::TokenSha256(*token));
  if (!user.ok()) return Failed(user.status());
  // The token alone on stdout (TOKEN=$(evod user add NAME)); the rest on
  // stderr.
  std::printf("%s\n", token->c_str());
  std::fflush(stdout);
  std::fprintf(stderr,
               "evod: user %s added; the token above is shown only this once "
               "(the database keeps only its SHA-256)\n",
               name.c_str());
  return 0;
}

// "2026-12-20 23:43:18 UTC" from Unix milliseconds.
std::string FormatMs(int64_t ms) {
  return absl::FormatTime("%Y-%m-%d %H:%M:%S UTC", absl::FromUnixMillis(ms),
                          absl::UTCTimeZone());
}

int ListUsers(const std::string& db) {
  absl::StatusOr<std::vector<storage::UserRecord>> users =
      storage::ListUsersIn(db);
  if (!users.ok()) return Failed(users.status());
  size_t width = 4;  // "NAME"
  for (const storage::UserRecord& u : *users) width = std::max(width, u.name.size());
  std::printf("%-*s  %-23s  %s\n", static_cast<int>(width), "NAME", "CREATED",
              "TOKEN");
  for (const storage::UserRecord& u : *users) {
    const std::string state =
        u.revoked_ms.has_value()
            ? absl::StrCat("revoked ", FormatMs(*u.revoked_ms))
            : "active";
    std::printf("%-*s  %-23s  %s\n", static_cast<int>(width), u.name.c_str(),
                FormatMs(u.created_ms).c_str(), state.c_str());
  }
  std::fprintf(stderr, "evod: %zu user%s in %s\n", users->size(),
               users->size() == 1 ? "" : "s",
               storage::DescribeDatabase(db).c_str());
  return 0;
}

int RevokeUser(const std::string& db, const std::string& name) {
  const absl::Status revoked = storage::RevokeUserIn(db, name);
  if (!revoked.ok()) return Failed(revoked);
  std::fprintf(stderr, "evod: user %s revoked\n", name.c_str());
  return 0;
}

}  // namespace

int RunUserCommand(int argc, char** argv) {
  // argv[0] is "user": a positional argument like the verb and the name.
  absl::StatusOr<base::ParsedCommandLine> parsed =
      base::Parse(UserCommandLine(), argc, argv, 0);
  if (!parsed.ok()) return Usage(std::string(parsed.status().message()));
  if (parsed->action == base::ParsedCommandLine::Action::kVersion) {
    std::printf("evod %s (commit %s)\n", EVO_VERSION, EVO_GIT_COMMIT);
    return 0;
  }
  if (parsed->action == base::ParsedCommandLine::Action::kHelp) {
    std::fputs(base::Usage(UserCommandLine()).c_str(), stdout);
    return 0;
  }
  const std::string db = absl::GetFlag(FLAGS_db);
  const bool create = absl::GetFlag(FLAGS_create);
  const std::vector<std::string> words(parsed->positional.begin() + 1,
                                       parsed->positional.end());
  if (db.empty()) return Usage("--db must not be empty");
  const std::string verb = words.empty() ? "" : words[0];
  if (verb == "list" && words.size() == 1 && !create) {
    return storage::DatabaseExists(db) ? ListUsers(db) : NoDatabase(db, false);
  }
  if ((verb != "add" && verb != "revoke") || words.size() != 2 ||
      (create && verb != "add")) {
    return Usage(
        "expected \"user add NAME [--create]\", \"user revoke NAME\" or "
        "\"user list\"");
  }
  if (!storage::DatabaseExists(db) && !(verb == "add" && create)) {
    return NoDatabase(db, verb == "add");
  }
  return verb == "add" ? AddUser(db, words[1]) : RevokeUser(db, words[1]);
}

}  // namespace evo

#include "server/evod_user.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "server/service/auth.h"
#include "server/storage/sqlite_store.h"

namespace evo {
namespace {

constexpr char kUserUsage[] =
    "usage: evod user add NAME [--db PATH] [--create]  make a user; prints "
    "its API\n"
    "                                                  token once\n"
    "       evod user revoke NAME [--db PATH]  the user's token stops working "
    "at once\n"
    "       evod user list [--db PATH]         the users, and whether each is "
    "revoked\n"
    "  --db PATH  the database (default ./evo.db); evod may be serving it\n"
    "  --create   (add) make the database if there is none at PATH; without "
    "it a\n"
    "             missing file is an error, not a new empty database\n";

int Usage(const std::string& error) {
  std::fprintf(stderr, "evod: %s\n%s", error.c_str(), kUserUsage);
  return 2;
}

int Failed(const absl::Status& status) {
  std::fprintf(stderr, "evod: %s\n", status.ToString().c_str());
  return 1;
}

bool Exists(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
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
      storage::AdminAddUser(db, name, service::TokenSha256(*token));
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
      storage::AdminListUsers(db);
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
               users->size() == 1 ? "" : "s", db.c_str());
  return 0;
}

int RevokeUser(const std::string& db, const std::string& name) {
  const absl::Status revoked = storage::AdminRevokeUser(db, name);
  if (!revoked.ok()) return Failed(revoked);
  std::fprintf(stderr, "evod: user %s revoked\n", name.c_str());
  return 0;
}

}  // namespace

int RunUserCommand(int argc, char** argv) {
  std::string db = "evo.db";
  bool create = false;
  std::vector<std::string> words;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUserUsage, stdout);
      return 0;
    }
    if (absl::StartsWith(arg, "--db=")) {
      db = arg.substr(5);
    } else if (arg == "--db") {
      if (++i >= argc) return Usage("--db needs a value");
      db = argv[i];
    } else if (arg == "--create") {
      create = true;
    } else if (absl::StartsWith(arg, "-")) {
      return Usage("unknown flag " + arg);
    } else {
      words.push_back(arg);
    }
  }
  if (db.empty()) return Usage("--db must not be empty");
  const std::string verb = words.empty() ? "" : words[0];
  if (verb == "list" && words.size() == 1 && !create) {
    return Exists(db) ? ListUsers(db) : NoDatabase(db, false);
  }
  if ((verb != "add" && verb != "revoke") || words.size() != 2 ||
      (create && verb != "add")) {
    return Usage(
        "expected \"user add NAME [--create]\", \"user revoke NAME\" or "
        "\"user list\"");
  }
  if (!Exists(db) && !(verb == "add" && create)) {
    return NoDatabase(db, verb == "add");
  }
  return verb == "add" ? AddUser(db, words[1]) : RevokeUser(db, words[1]);
}

}  // namespace evo

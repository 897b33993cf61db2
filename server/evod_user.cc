#include "server/evod_user.h"

#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "server/service/auth.h"
#include "server/storage/sqlite_store.h"

namespace evo {
namespace {

constexpr char kUserUsage[] =
    "usage: evod user add NAME [--db PATH]     make a user; prints its API "
    "token once\n"
    "       evod user revoke NAME [--db PATH]  the user's token stops working "
    "at once\n"
    "  --db PATH  the database (default ./evo.db); evod may be serving it\n";

int Usage(const std::string& error) {
  std::fprintf(stderr, "evod: %s\n%s", error.c_str(), kUserUsage);
  return 2;
}

int Failed(const absl::Status& status) {
  std::fprintf(stderr, "evod: %s\n", status.ToString().c_str());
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

int RevokeUser(const std::string& db, const std::string& name) {
  const absl::Status revoked = storage::AdminRevokeUser(db, name);
  if (!revoked.ok()) return Failed(revoked);
  std::fprintf(stderr, "evod: user %s revoked\n", name.c_str());
  return 0;
}

}  // namespace

int RunUserCommand(int argc, char** argv) {
  std::string db = "evo.db";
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
    } else if (absl::StartsWith(arg, "-")) {
      return Usage("unknown flag " + arg);
    } else {
      words.push_back(arg);
    }
  }
  if (db.empty()) return Usage("--db must not be empty");
  if (words.size() != 2 || (words[0] != "add" && words[0] != "revoke")) {
    return Usage("expected \"user add NAME\" or \"user revoke NAME\"");
  }
  return words[0] == "add" ? AddUser(db, words[1]) : RevokeUser(db, words[1]);
}

}  // namespace evo

// evo: the command-line client of the evod server.
//
//   evo [--server HOST:PORT] [--token TOKEN] [--tls-ca FILE] [--json]
//       [--timeout SECONDS] COMMAND [ARGS]
//
// `evo --help` lists the commands; `evo COMMAND --help` shows one. Exit codes:
// 0 ok; 1 the server returned an error ("evo: CODE_NAME: message" on stderr)
// or a local failure (writing a file); 2 a bad command line ("evo: ..." and
// the usage); 3 evod could not be reached ("evo: cannot reach evod at
// HOST:PORT ..."); 130 interrupted by Ctrl-C (evolve and watch detach: the run
// goes on server-side).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "evo_version.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/cli/args.h"
#include "client/cli/commands.h"
#include "client/cli/interrupt.h"
#include "client/cli/output.h"
#include "client/evo_client.h"

namespace evo::cli {

constexpr absl::string_view kDefaultServer = "127.0.0.1:50051";
constexpr absl::Duration kDefaultCallTimeout = absl::Seconds(60);

constexpr absl::string_view kGlobalHelp = R"(
Global flags (before the command; accepted after it too):
  --server HOST:PORT  the evod server (default $EVO_SERVER, else 127.0.0.1:50051)
  --token-file FILE   read the API token (from `evod user add`) from FILE
  --token TOKEN       the API token itself; other local users can read it in
                      the process list, so prefer $EVO_TOKEN or --token-file.
                      Sent as "authorization: Bearer TOKEN"
  --tls-ca FILE       connect with TLS, trusting the PEM certificate(s) in FILE
  --json              protobuf JSON, one object a line: one per item for
                      listings, one per message for streams (client/README.md)
  --timeout SECONDS   deadline of each call, 0 for none (default: 60 s for
                      calls and trace downloads, none for evolve/watch streams)
  --version           print evo's version and git commit and exit

POP and GENOME are resource names ("populations/7", "genomes/12") or bare ids.
Exit codes: 0 ok, 1 the server returned an error (printed as
"evo: CODE_NAME: message") or a local failure, 2 bad command line,
3 evod could not be reached (nothing answered at --server),
130 interrupted by Ctrl-C (evolve/watch detach: the run goes on).
)";

const std::vector<FlagSpec> kGlobalFlags = {
    {"server"}, {"token"},   {"token-file"},  {"tls-ca"},
    {"json", false}, {"timeout"}, {"help", false}};

client::CallOptions Context::Call() const {
  client::CallOptions options;
  options.timeout = timeout.value_or(kDefaultCallTimeout);
  options.canceller = canceller;
  return options;
}

client::CallOptions Context::StreamCall() const {
  client::CallOptions options;
  options.timeout = timeout.value_or(absl::ZeroDuration());
  options.canceller = canceller;
  return options;
}

const std::vector<Command>& AllCommands() {
  static const std::vector<Command>* const commands = [] {
    auto* all = new std::vector<Command>();
    for (auto group : {OtherCommands, PopulationCommands, GenomeCommands,
                       EvolveCommands, SessionCommands, GalleryCommands}) {
      for (Command& command : group()) all->push_back(std::move(command));
    }
    return all;
  }();
  return *commands;
}

std::string CommandUsage(const Command& command) {
  return absl::StrCat("usage: evo [global flags] ", command.path,
                      command.synopsis.empty() ? "" : " ", command.synopsis,
                      "\n  ", command.summary, "\n");
}

std::string GeneralUsage() {
  std::string usage =
      "usage: evo [--server HOST:PORT] [--token TOKEN] [--tls-ca FILE] "
      "[--json]\n           [--timeout SECONDS] COMMAND [ARGS]\n\nCommands:\n";
  for (const Command& command : AllCommands()) {
    absl::StrAppend(&usage, "  ", command.path,
                    command.synopsis.empty() ? "" : " ", command.synopsis,
                    "\n      ", command.summary, "\n");
  }
  return absl::StrCat(usage, kGlobalHelp);
}

int UsageFailure(const Context& ctx, const absl::Status& status) {
  std::fprintf(stderr, "evo: %s\n", std::string(status.message()).c_str());
  if (ctx.command != nullptr) {
    std::fprintf(stderr, "%s", CommandUsage(*ctx.command).c_str());
  } else {
    std::fprintf(stderr, "run \"evo --help\" for the commands\n");
  }
  return kExitUsage;
}

absl::Status WriteFile(const std::string& path, absl::string_view contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (out)
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  out.close();
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

namespace {

// Applies one global flag's value (from before or after the command).
absl::Status SetGlobal(absl::string_view name, const std::string& value,
                       Context* ctx) {
  if (name == "server") {
    if (value.empty()) return absl::InvalidArgumentError("--server: empty");
    ctx->server = value;
  } else if (name == "token") {
    if (value.empty()) return absl::InvalidArgumentError("--token: empty");
    ctx->token = value;
  } else if (name == "token-file") {
    std::ifstream in(value, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file: cannot read ", value));
    }
    const std::string token(absl::StripAsciiWhitespace(text.str()));
    if (token.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file: ", value, " is empty"));
    }
    ctx->token = token;
  } else if (name == "tls-ca") {
    if (value.empty()) return absl::InvalidArgumentError("--tls-ca: empty");
    ctx->tls_ca = value;
  } else if (name == "json") {
    ctx->json = true;
  } else if (name == "timeout") {
    absl::StatusOr<double> seconds = ParseDouble("timeout", value);
    if (!seconds.ok()) return seconds.status();
    if (*seconds < 0) return absl::InvalidArgumentError("--timeout: negative");
    ctx->timeout = absl::Seconds(*seconds);
  }
  return absl::OkStatus();
}

// Sets the context from the global flags that `args` holds.
absl::Status ApplyGlobals(const Args& args, Context* ctx) {
  for (const FlagSpec& flag : kGlobalFlags) {
    if (flag.name == "help" || !args.Has(flag.name)) continue;
    absl::Status set = SetGlobal(flag.name, *args.String(flag.name), ctx);
    if (!set.ok()) return set;
  }
  return absl::OkStatus();
}

// The global flags before the command, parsed by Args::ParseLeading (the same
// parser as the command's own, with --version besides); returns the index of
// the command's first word, -1 for --help (or -h), -2 for --version.
absl::StatusOr<int> ParseGlobals(const std::vector<std::string>& words,
                                 Context* ctx) {
  std::vector<FlagSpec> flags = kGlobalFlags;
  flags.push_back({"version", false});
  size_t end = 0;
  absl::StatusOr<Args> args = Args::ParseLeading(words, flags, &end);
  if (!args.ok()) return args.status();
  if (end < words.size() && words[end] == "-h") return -1;
  if (args->Has("help")) return -1;
  if (args->Has("version")) return -2;
  absl::Status globals = ApplyGlobals(*args, ctx);
  if (!globals.ok()) return globals;
  return static_cast<int>(end);
}

// The command whose path the words at `first` spell (two words, or one).
const Command* FindCommand(const std::vector<std::string>& words, size_t first,
                           size_t* path_words) {
  for (const Command& command : AllCommands()) {
    const bool two = absl::StrContains(command.path, ' ');
    if (two && first + 1 < words.size() &&
        command.path == absl::StrCat(words[first], " ", words[first + 1])) {
      *path_words = 2;
      return &command;
    }
    if (!two && first < words.size() && command.path == words[first]) {
      *path_words = 1;
      return &command;
    }
  }
  return nullptr;
}

// The Levenshtein distance between a and b (short words: O(|a| |b|)).
size_t EditDistance(absl::string_view a, absl::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1,
                         diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// " (did you mean \"X\"?)" for the closest of `candidates` to `given`, when
// it is close: at most 2 edits, and fewer than half the word; else "".
std::string Suggestion(absl::string_view given,
                       const std::vector<std::string>& candidates) {
  const std::string* best = nullptr;
  size_t best_distance = 3;
  for (const std::string& candidate : candidates) {
    const size_t d = EditDistance(given, candidate);
    if (d < best_distance && 2 * d < std::max(given.size(), candidate.size())) {
      best = &candidate;
      best_distance = d;
    }
  }
  return best == nullptr ? "" : absl::StrCat("; did you mean \"", *best, "\"?");
}

// "evo: unknown command ..." naming the subcommands of a known group, with a
// suggestion for a near miss.
int UnknownCommand(const Context& ctx, const std::vector<std::string>& words,
                   size_t first) {
  std::vector<std::string> subcommands, groups;
  for (const Command& command : AllCommands()) {
    const std::string group(command.path.substr(0, command.path.find(' ')));
    if (groups.empty() || groups.back() != group) groups.push_back(group);
    if (absl::StartsWith(command.path, absl::StrCat(words[first], " "))) {
      subcommands.emplace_back(command.path.substr(words[first].size() + 1));
    }
  }
  if (subcommands.empty()) {
    return UsageFailure(ctx, absl::InvalidArgumentError(absl::StrCat(
                                 "unknown command \"", words[first], "\"",
                                 Suggestion(words[first], groups))));
  }
  std::string given = "missing subcommand";
  if (first + 1 < words.size()) {
    std::string near = Suggestion(words[first + 1], subcommands);
    if (!near.empty()) {
      near = absl::StrCat("; did you mean \"", words[first], " ",
                          near.substr(near.find('"') + 1));
    }
    given = absl::StrCat("unknown subcommand \"", words[first + 1], "\"", near);
  }
  return UsageFailure(ctx, absl::InvalidArgumentError(absl::StrCat(
                               words[first], ": ", given, " (one of ",
                               absl::StrJoin(subcommands, ", "), ")")));
}

// Parses the command's own words (and any global flags among them).
absl::StatusOr<Args> ParseCommandArgs(const Command& command,
                                      absl::Span<const std::string> words,
                                      Context* ctx) {
  std::vector<FlagSpec> flags = command.flags;
  flags.insert(flags.end(), kGlobalFlags.begin(), kGlobalFlags.end());
  absl::StatusOr<Args> args = Args::Parse(words, flags);
  if (!args.ok()) return args.status();
  absl::Status globals = ApplyGlobals(*args, ctx);
  if (!globals.ok()) return globals;
  return args;
}

// $NAME, or `fallback` when unset or empty.
std::string Env(const char* name, absl::string_view fallback) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? std::string(value)
                                            : std::string(fallback);
}

// The channel: --token, and TLS trusting --tls-ca's certificates.
absl::StatusOr<client::ChannelOptions> ChannelFor(const Context& ctx) {
  client::ChannelOptions options;
  options.bearer_token = ctx.token;
  if (!ctx.tls_ca.empty()) {
    std::ifstream in(ctx.tls_ca, std::ios::binary);
    std::string pem((std::istreambuf_iterator<char>(in)),
                    std::istreambuf_iterator<char>());
    if (pem.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--tls-ca: cannot read ", ctx.tls_ca, ", or it is empty"));
    }
    options.use_tls = true;
    options.tls_root_certificates_pem = std::move(pem);
  }
  return options;
}

int Run(const std::vector<std::string>& words) {
  Context ctx;
  ctx.server = Env("EVO_SERVER", kDefaultServer);
  ctx.token = Env("EVO_TOKEN", "");
  absl::StatusOr<int> first = ParseGlobals(words, &ctx);
  if (!first.ok()) return UsageFailure(ctx, first.status());
  if (*first == -2) {
    std::printf("evo %s (commit %s)\n", EVO_VERSION, EVO_GIT_COMMIT);
    return kExitOk;
  }
  if (*first < 0 ||
      (static_cast<size_t>(*first) < words.size() && words[*first] == "help")) {
    std::printf("%s", GeneralUsage().c_str());
    return kExitOk;
  }
  if (static_cast<size_t>(*first) >= words.size()) {
    std::fprintf(stderr, "evo: missing command\n%s", GeneralUsage().c_str());
    return kExitUsage;
  }
  size_t path_words = 0;
  ctx.command = FindCommand(words, *first, &path_words);
  if (ctx.command == nullptr) return UnknownCommand(ctx, words, *first);
  absl::StatusOr<Args> args = ParseCommandArgs(
      *ctx.command, absl::MakeConstSpan(words).subspan(*first + path_words),
      &ctx);
  if (!args.ok()) return UsageFailure(ctx, args.status());
  if (args->Has("help")) {
    std::printf("%s", CommandUsage(*ctx.command).c_str());
    return kExitOk;
  }
  absl::StatusOr<client::ChannelOptions> channel = ChannelFor(ctx);
  if (!channel.ok()) return UsageFailure(ctx, channel.status());
  absl::StatusOr<std::unique_ptr<client::EvoClient>> client =
      client::EvoClient::Connect(ctx.server, *channel);
  if (!client.ok()) return RpcFailure(client.status());
  client::CallCanceller canceller;
  StartInterruptThread(&canceller);
  ctx.client = client->get();
  ctx.canceller = &canceller;
  ctx.stdout_is_tty = isatty(STDOUT_FILENO) == 1;
  return ctx.command->run(ctx, *args);
}

}  // namespace
}  // namespace evo::cli

int main(int argc, char** argv) {
  evo::cli::BlockInterrupts();  // before any thread starts
  std::vector<std::string> words(argv + 1, argv + argc);
  const int code = evo::cli::Run(words);
  std::fflush(stdout);
  return code;
}

// One command-line parser for the server-side programs (evod, evo-sim,
// evo-gaits) and the benches, over absl flags.
//
// Each program defines its flags with ABSL_FLAG (C++ names, with underscores)
// and lists the ones it accepts in a CommandLine. Parse() then accepts each as
// --name-with-dashes (the documented form) or --name_with_underscores, as
// "--flag value" or "--flag=value", and a bool flag bare (--json) or as
// --json=true|false. It handles --help, -h and --version itself, stops at "--",
// and collects positional arguments. Usage() prints the flags from their own
// help texts, so the usage and the parser cannot disagree.
//
// Errors are INVALID_ARGUMENT and name the flag (the program adds where its
// help is): "unknown flag --wokers (did you mean --workers?)", "--db needs a
// value", "--workers is \"x\"; it must be an integer". Ranges are the program's
// to check, after parsing, with CheckRange().
//
// Flags are process-wide (absl's registry): Parse() sets them, so call it once,
// from main, before any thread reads them. Not thread-safe.
#ifndef EVO_SERVER_BASE_COMMAND_LINE_H_
#define EVO_SERVER_BASE_COMMAND_LINE_H_

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace evo::base {

// One flag a program accepts, and the name its value has in the usage
// ("N", "PATH"; empty for a bool flag, which takes no value). Borrows the
// flag, which absl keeps for the life of the process.
struct FlagInfo {
  absl::CommandLineFlag* flag;
  std::string value_name;
};

template <typename T>
FlagInfo Flag(const absl::Flag<T>& flag, absl::string_view value_name = "") {
  // The registry's handle is the mutable one that can be set.
  return {absl::FindCommandLineFlag(absl::GetFlagReflectionHandle(flag).Name()),
          std::string(value_name)};
}

struct CommandLine {
  std::string synopsis;  // the usage's first lines, after "usage: "
  std::vector<FlagInfo> flags;
  int max_positional = 0;  // positional arguments allowed
  // Printed after the flags in Usage() (exit codes, examples); may be empty.
  std::string epilogue;
};

struct ParsedCommandLine {
  enum class Action { kRun, kHelp, kVersion };
  Action action = Action::kRun;
  std::vector<std::string> positional;
  // The flags the command line gave, by their absl names (underscores).
  std::set<std::string> given;

  bool Given(absl::string_view name) const {
    return given.count(std::string(name)) > 0;
  }
};

// Sets the flags of `line` from argv[first, argc). Flags linked into the
// program but not listed in `line` are unknown. --help / -h or --version
// anywhere returns that action at once (flags before it may have been set).
absl::StatusOr<ParsedCommandLine> Parse(const CommandLine& line, int argc,
                                        char** argv, int first = 1);

// "usage: " + synopsis, then one line per flag, "  --name VALUE  help",
// with the help wrapped at 80 columns, then the epilogue.
std::string Usage(const CommandLine& line);

// OK, or INVALID_ARGUMENT "--workers is 0; it must be in [1, 256]". `name` is
// the flag's name in either form.
absl::Status CheckRange(absl::string_view name, int64_t value, int64_t low,
                        int64_t high);

// The documented form of an absl flag name: "max_queued" -> "--max-queued".
std::string DashedName(absl::string_view name);

}  // namespace evo::base

#endif  // EVO_SERVER_BASE_COMMAND_LINE_H_

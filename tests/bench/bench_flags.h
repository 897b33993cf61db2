// The benches' command lines, through the programs' shared parser
// (server/base/command_line.h): --help prints the usage, a bad flag exits 2.
#ifndef EVO_TESTS_BENCH_BENCH_FLAGS_H_
#define EVO_TESTS_BENCH_BENCH_FLAGS_H_

#include <cstdio>
#include <cstdlib>
#include <string>

#include "server/base/command_line.h"

namespace evo::bench {

// Parses argv into `line`'s flags, or exits: 0 after printing the usage for
// --help, 2 with the error for a bad command line. Returns the parse.
inline base::ParsedCommandLine ParseBenchFlags(const base::CommandLine& line,
                                               int argc, char** argv,
                                               const char* program) {
  absl::StatusOr<base::ParsedCommandLine> parsed =
      base::Parse(line, argc, argv);
  if (!parsed.ok()) {
    std::fprintf(stderr, "%s: %s (%s --help)\n", program,
                 std::string(parsed.status().message()).c_str(), program);
    std::exit(2);
  }
  if (parsed->action != base::ParsedCommandLine::Action::kRun) {
    std::fputs(base::Usage(line).c_str(), stdout);
    std::exit(0);
  }
  return *std::move(parsed);
}

// CheckRange, or exits 2 with its message.
inline void RequireRange(const char* program, const char* name, int64_t value,
                         int64_t low, int64_t high) {
  const absl::Status status = base::CheckRange(name, value, low, high);
  if (status.ok()) return;
  std::fprintf(stderr, "%s: %s\n", program,
               std::string(status.message()).c_str());
  std::exit(2);
}

}  // namespace evo::bench

#endif  // EVO_TESTS_BENCH_BENCH_FLAGS_H_

// `--fitness-path FILE`: a path for the head to follow (FOLLOW_PATH), read
// from a small text file that a person can write by hand or a script can
// print:
//
//   # a hop: x y (standing heights), one point per line
//   0 1
//   1 1.5
//   2 1
//
// Numbers are separated by spaces, tabs or commas; '#' starts a comment;
// blank lines are skipped. Every line has dims numbers (2D: x y; 3D: x y z,
// z up), or every line has dims + 1 with a time first (t x y [z]): when the
// head should pass the point, in any unit. The server checks the ranges
// (evo.proto, FitnessPath).
#ifndef EVO_CLIENT_CLI_PATH_FILE_H_
#define EVO_CLIENT_CLI_PATH_FILE_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "evo/v1/evo.pb.h"

namespace evo::cli {

// Parses the text for a species of `dims` (2 or 3). INVALID_ARGUMENT naming
// `name` and the line for a value that is not a number or a line of the wrong
// count.
absl::StatusOr<v1::FitnessPath> ParsePathText(absl::string_view text, int dims,
                                              absl::string_view name);

// Reads and parses a file; an unreadable file is an error naming it.
absl::StatusOr<v1::FitnessPath> ReadPathFile(const std::string& file, int dims);

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_PATH_FILE_H_

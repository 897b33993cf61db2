// A small command-line parser for evo's subcommands.
//
// Words are flags ("--name value" or "--name=value"; a boolean flag takes no
// value) or positional arguments; "--" ends the flags. Typed accessors parse
// on demand and remember the first problem, so a command reads every flag and
// then checks status() once:
//
//   std::optional<int64_t> size = args.Int("size", 2, 100000);
//   std::optional<double> rate = args.Double("mutation-rate");
//   if (!args.status().ok()) return UsageFailure(ctx, args.status());
#ifndef EVO_CLIENT_CLI_ARGS_H_
#define EVO_CLIENT_CLI_ARGS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"

namespace evo::cli {

struct FlagSpec {
  absl::string_view name;  // without the leading "--"
  bool takes_value = true;
  bool repeatable = false;
};

class Args {
 public:
  // Parses `words` against `flags`. INVALID_ARGUMENT, with a message for the
  // user, on an unknown flag, a missing value, a value given to a boolean flag
  // or a second use of a flag that is not repeatable.
  static absl::StatusOr<Args> Parse(absl::Span<const std::string> words,
                                    absl::Span<const FlagSpec> flags);
  // Parses the flags at the front of `words` (and their values), as Parse
  // does, up to the first word that is not a flag: evo's global flags, before
  // the command ("--" ends them too, and is consumed). *consumed is how many
  // words they took.
  static absl::StatusOr<Args> ParseLeading(absl::Span<const std::string> words,
                                           absl::Span<const FlagSpec> flags,
                                           size_t* consumed);

  const std::vector<std::string>& positional() const { return positional_; }
  bool Has(absl::string_view flag) const;

  // The first problem met by the accessors below (OK when none).
  const absl::Status& status() const { return status_; }

  // Positional argument `index`, named `what` in the error when missing.
  std::string Positional(size_t index, absl::string_view what);
  // Records an error when there are more than `count` positional arguments.
  void AtMostPositionals(size_t count);
  // Records an error when `flag` is not given.
  void Require(absl::string_view flag);

  // The flag's (last) value, or nullopt when not given.
  std::optional<std::string> String(absl::string_view flag) const;
  // Every value of a repeatable flag, in order.
  std::vector<std::string> Strings(absl::string_view flag) const;
  std::optional<int64_t> Int(absl::string_view flag, int64_t min, int64_t max);
  std::optional<uint64_t> Uint(absl::string_view flag);
  std::optional<double> Double(absl::string_view flag);
  // One of `choices` (name -> value), e.g. {{"uniform", 1}, {"one_point", 2}}.
  std::optional<int> Choice(
      absl::string_view flag,
      absl::Span<const std::pair<absl::string_view, int>> choices);

  // Records `error` unless an earlier one was recorded.
  void Fail(absl::Status error);

 private:
  // Parse and ParseLeading: with `leading`, stops before the first positional
  // word and sets *consumed.
  static absl::StatusOr<Args> ParseWords(absl::Span<const std::string> words,
                                         absl::Span<const FlagSpec> flags,
                                         bool leading, size_t* consumed);

  std::vector<std::string> positional_;
  std::map<std::string, std::vector<std::string>, std::less<>> values_;
  absl::Status status_;
};

// Text to numbers, with "--flag: ..." messages.
absl::StatusOr<int64_t> ParseInt(absl::string_view flag, absl::string_view text,
                                 int64_t min, int64_t max);
absl::StatusOr<double> ParseDouble(absl::string_view flag,
                                   absl::string_view text);
// "0.8,0.1,..." (comma-separated finite numbers; spaces around them allowed).
absl::StatusOr<std::vector<double>> ParseGenes(absl::string_view text);

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_ARGS_H_

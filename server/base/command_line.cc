#include "server/base/command_line.h"

#include <algorithm>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"

namespace evo::base {
namespace {

// Levenshtein distance, for "did you mean". (evo has its own copy in
// client/cli/main.cc: clients depend only on proto/, not on server/.)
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

std::string UnknownFlag(const CommandLine& line, absl::string_view name) {
  std::string error = absl::StrCat("unknown flag --", name);
  const std::string wanted = absl::StrReplaceAll(name, {{"_", "-"}});
  size_t best = wanted.size() / 3 + 1;  // farther than this is no hint
  std::string hint;
  for (const FlagInfo& f : line.flags) {
    const std::string candidate = DashedName(f.flag->Name()).substr(2);
    const size_t d = EditDistance(wanted, candidate);
    if (d < best) {
      best = d;
      hint = candidate;
    }
  }
  if (!hint.empty()) absl::StrAppend(&error, " (did you mean --", hint, "?)");
  return error;
}

// What a value of the flag's type looks like, for a bad value's message.
std::string Expected(const absl::CommandLineFlag& flag) {
  if (flag.IsOfType<int>() || flag.IsOfType<int64_t>()) return "an integer";
  if (flag.IsOfType<double>()) return "a number";
  if (flag.IsOfType<bool>()) return "true or false";
  return "valid";
}

absl::Status SetFlag(const FlagInfo& info, absl::string_view dashed,
                     absl::string_view value) {
  absl::CommandLineFlag& flag = *info.flag;
  std::string error;
  if (!flag.ParseFrom(value, &error)) {
    return absl::InvalidArgumentError(absl::StrCat(
        dashed, " is \"", value, "\"; it must be ", Expected(flag)));
  }
  return absl::OkStatus();
}

const FlagInfo* Find(const CommandLine& line, absl::string_view name) {
  const std::string canonical = absl::StrReplaceAll(name, {{"-", "_"}});
  for (const FlagInfo& f : line.flags) {
    if (f.flag->Name() == canonical) return &f;
  }
  return nullptr;
}

}  // namespace

std::string DashedName(absl::string_view name) {
  return absl::StrCat("--", absl::StrReplaceAll(name, {{"_", "-"}}));
}

absl::Status CheckRange(absl::string_view name, int64_t value, int64_t low,
                        int64_t high) {
  if (value >= low && value <= high) return absl::OkStatus();
  const std::string dashed =
      absl::StartsWith(name, "--") ? std::string(name) : DashedName(name);
  return absl::InvalidArgumentError(absl::StrCat(
      dashed, " is ", value, "; it must be in [", low, ", ", high, "]"));
}

absl::StatusOr<ParsedCommandLine> Parse(const CommandLine& line, int argc,
                                        char** argv, int first) {
  ParsedCommandLine parsed;
  for (int i = first; i < argc; ++i) {
    const absl::string_view arg = argv[i];
    if (arg == "--") {
      for (++i; i < argc; ++i) parsed.positional.emplace_back(argv[i]);
      break;
    }
    if (arg == "--help" || arg == "-h") {
      parsed.action = ParsedCommandLine::Action::kHelp;
      return parsed;
    }
    if (arg == "--version") {
      parsed.action = ParsedCommandLine::Action::kVersion;
      return parsed;
    }
    if (!absl::StartsWith(arg, "--") || arg.size() == 2) {
      parsed.positional.emplace_back(arg);
      continue;
    }
    const size_t eq = arg.find('=');
    const absl::string_view name =
        arg.substr(2, eq == arg.npos ? arg.npos : eq - 2);
    const FlagInfo* info = Find(line, name);
    if (info == nullptr)
      return absl::InvalidArgumentError(UnknownFlag(line, name));
    const std::string dashed = DashedName(info->flag->Name());
    absl::string_view value;
    if (eq != arg.npos) {
      value = arg.substr(eq + 1);
    } else if (info->flag->IsOfType<bool>()) {
      value = "true";
    } else if (i + 1 < argc) {
      value = argv[++i];
    } else {
      return absl::InvalidArgumentError(absl::StrCat(dashed, " needs a value"));
    }
    absl::Status set = SetFlag(*info, dashed, value);
    if (!set.ok()) return set;
    parsed.given.insert(std::string(info->flag->Name()));
  }
  if (static_cast<int>(parsed.positional.size()) > line.max_positional) {
    return absl::InvalidArgumentError(
        line.max_positional == 0 ? absl::StrCat("unexpected argument \"",
                                                parsed.positional.front(), "\"")
                                 : absl::StrCat("too many arguments (at most ",
                                                line.max_positional, ")"));
  }
  return parsed;
}

std::string Usage(const CommandLine& line) {
  constexpr size_t kColumn = 26;  // where the help texts start
  constexpr size_t kWidth = 80;
  std::string out = absl::StrCat("usage: ", line.synopsis);
  if (!absl::EndsWith(out, "\n")) out += "\n";
  for (const FlagInfo& f : line.flags) {
    std::string head = absl::StrCat("  ", DashedName(f.flag->Name()));
    if (!f.value_name.empty()) absl::StrAppend(&head, " ", f.value_name);
    // The help on the same line when it fits after the name, else below.
    std::string text = std::move(head);
    if (text.size() + 2 > kColumn) {
      absl::StrAppend(&text, "\n", std::string(kColumn, ' '));
    } else {
      text.append(kColumn - text.size(), ' ');
    }
    size_t used = kColumn;
    bool first_word = true;
    for (absl::string_view word :
         absl::StrSplit(f.flag->Help(), ' ', absl::SkipEmpty())) {
      if (!first_word && used + 1 + word.size() > kWidth) {
        absl::StrAppend(&text, "\n", std::string(kColumn, ' '));
        used = kColumn;
      } else if (!first_word) {
        text += ' ';
        ++used;
      }
      absl::StrAppend(&text, word);
      used += word.size();
      first_word = false;
    }
    absl::StrAppend(&out, text, "\n");
  }
  absl::StrAppend(&out, "  --help", std::string(kColumn - 8, ' '),
                  "show this help and exit\n", "  --version",
                  std::string(kColumn - 11, ' '),
                  "print the version and git commit and exit\n");
  if (!line.epilogue.empty()) absl::StrAppend(&out, "\n", line.epilogue);
  return out;
}

}  // namespace evo::base

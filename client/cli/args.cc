#include "client/cli/args.h"

#include <cmath>
#include <limits>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace evo::cli {
namespace {

const FlagSpec* FindFlag(absl::Span<const FlagSpec> flags,
                         absl::string_view name) {
  for (const FlagSpec& flag : flags) {
    if (flag.name == name) return &flag;
  }
  return nullptr;
}

}  // namespace

absl::StatusOr<Args> Args::Parse(absl::Span<const std::string> words,
                                 absl::Span<const FlagSpec> flags) {
  return ParseWords(words, flags, /*leading=*/false, nullptr);
}

absl::StatusOr<Args> Args::ParseLeading(absl::Span<const std::string> words,
                                        absl::Span<const FlagSpec> flags,
                                        size_t* consumed) {
  return ParseWords(words, flags, /*leading=*/true, consumed);
}

absl::StatusOr<Args> Args::ParseWords(absl::Span<const std::string> words,
                                      absl::Span<const FlagSpec> flags,
                                      bool leading, size_t* consumed) {
  Args args;
  if (leading) *consumed = words.size();
  for (size_t i = 0; i < words.size(); ++i) {
    const absl::string_view word = words[i];
    const bool flag_word = absl::StartsWith(word, "--") && word.size() > 2;
    if (leading && !flag_word) {
      *consumed = word == "--" ? i + 1 : i;  // "--" ends them, consumed
      break;
    }
    if (word == "--") {
      args.positional_.insert(args.positional_.end(), words.begin() + i + 1,
                              words.end());
      break;
    }
    if (!flag_word) {
      args.positional_.emplace_back(word);
      continue;
    }
    absl::string_view name = word.substr(2);
    std::optional<std::string> value;
    if (const size_t eq = name.find('='); eq != absl::string_view::npos) {
      value = std::string(name.substr(eq + 1));
      name = name.substr(0, eq);
    }
    const FlagSpec* flag = FindFlag(flags, name);
    if (flag == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat("unknown flag --", name));
    }
    if (!flag->takes_value && value.has_value()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", name, " takes no value"));
    }
    if (flag->takes_value && !value.has_value()) {
      if (i + 1 >= words.size() || absl::StartsWith(words[i + 1], "--")) {
        return absl::InvalidArgumentError(
            absl::StrCat("--", name, " needs a value"));
      }
      value = words[++i];
    }
    std::vector<std::string>& values = args.values_[std::string(name)];
    if (!values.empty() && !flag->repeatable) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", name, " given more than once"));
    }
    values.push_back(value.value_or(""));
  }
  return args;
}

bool Args::Has(absl::string_view flag) const {
  return values_.find(flag) != values_.end();
}

void Args::Fail(absl::Status error) {
  if (status_.ok()) status_ = std::move(error);
}

std::string Args::Positional(size_t index, absl::string_view what) {
  if (index < positional_.size()) return positional_[index];
  Fail(absl::InvalidArgumentError(absl::StrCat("missing ", what)));
  return "";
}

void Args::AtMostPositionals(size_t count) {
  if (positional_.size() > count) {
    Fail(absl::InvalidArgumentError(
        absl::StrCat("unexpected argument \"", positional_[count], "\"")));
  }
}

void Args::Require(absl::string_view flag) {
  if (!Has(flag)) {
    Fail(absl::InvalidArgumentError(absl::StrCat("missing --", flag)));
  }
}

std::optional<std::string> Args::String(absl::string_view flag) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return std::nullopt;
  return it->second.back();
}

std::vector<std::string> Args::Strings(absl::string_view flag) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return {};
  return it->second;
}

std::optional<int64_t> Args::Int(absl::string_view flag, int64_t min,
                                 int64_t max) {
  std::optional<std::string> text = String(flag);
  if (!text.has_value()) return std::nullopt;
  absl::StatusOr<int64_t> value = ParseInt(flag, *text, min, max);
  if (!value.ok()) {
    Fail(value.status());
    return std::nullopt;
  }
  return *value;
}

std::optional<uint64_t> Args::Uint(absl::string_view flag) {
  std::optional<std::string> text = String(flag);
  if (!text.has_value()) return std::nullopt;
  uint64_t value = 0;
  if (!absl::SimpleAtoi(*text, &value) || absl::StrContains(*text, '-')) {
    Fail(absl::InvalidArgumentError(absl::StrCat(
        "--", flag, ": not a non-negative integer: \"", *text, "\"")));
    return std::nullopt;
  }
  return value;
}

std::optional<double> Args::Double(absl::string_view flag) {
  std::optional<std::string> text = String(flag);
  if (!text.has_value()) return std::nullopt;
  absl::StatusOr<double> value = ParseDouble(flag, *text);
  if (!value.ok()) {
    Fail(value.status());
    return std::nullopt;
  }
  return *value;
}

std::optional<int> Args::Choice(
    absl::string_view flag,
    absl::Span<const std::pair<absl::string_view, int>> choices) {
  std::optional<std::string> text = String(flag);
  if (!text.has_value()) return std::nullopt;
  std::string names;
  for (const auto& [name, value] : choices) {
    if (absl::EqualsIgnoreCase(name, *text)) return value;
    absl::StrAppend(&names, names.empty() ? "" : "|", name);
  }
  Fail(absl::InvalidArgumentError(
      absl::StrCat("--", flag, ": \"", *text, "\" is not one of ", names)));
  return std::nullopt;
}

absl::StatusOr<int64_t> ParseInt(absl::string_view flag, absl::string_view text,
                                 int64_t min, int64_t max) {
  int64_t value = 0;
  if (!absl::SimpleAtoi(text, &value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", flag, ": not an integer: \"", text, "\""));
  }
  if (value < min || value > max) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--", flag, ": ", value, " is outside [", min, ", ", max, "]"));
  }
  return value;
}

absl::StatusOr<double> ParseDouble(absl::string_view flag,
                                   absl::string_view text) {
  double value = 0;
  if (!absl::SimpleAtod(text, &value) || !std::isfinite(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", flag, ": not a number: \"", text, "\""));
  }
  return value;
}

absl::StatusOr<std::vector<double>> ParseGenes(absl::string_view text) {
  std::vector<double> genes;
  int index = 0;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    part = absl::StripAsciiWhitespace(part);
    double value = 0;
    if (!absl::SimpleAtod(part, &value) || !std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--genes: gene ", index, " is not a number: \"", part, "\""));
    }
    genes.push_back(value);
    ++index;
  }
  return genes;
}

}  // namespace evo::cli

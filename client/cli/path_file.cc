#include "client/cli/path_file.h"

#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace evo::cli {

absl::StatusOr<v1::FitnessPath> ParsePathText(absl::string_view text, int dims,
                                              absl::string_view name) {
  v1::FitnessPath path;
  int columns = 0;  // of the first line; every line must match it
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != line.npos) {
      line = line.substr(0, hash);
    }
    std::vector<double> values;
    for (absl::string_view field :
         absl::StrSplit(line, absl::ByAnyChar(" \t,\r"), absl::SkipEmpty())) {
      double value = 0;
      if (!absl::SimpleAtod(field, &value)) {
        return absl::InvalidArgumentError(absl::StrCat(
            name, " line ", line_number, ": \"", field, "\" is not a number"));
      }
      values.push_back(value);
    }
    if (values.empty()) continue;
    const int count = static_cast<int>(values.size());
    if (columns == 0) {
      if (count != dims && count != dims + 1) {
        return absl::InvalidArgumentError(absl::StrCat(
            name, " line ", line_number, ": ", count, " numbers; a ", dims,
            "D point is ", dims == 2 ? "x y" : "x y z", ", or ",
            dims == 2 ? "t x y" : "t x y z", " with its time first"));
      }
      columns = count;
    } else if (count != columns) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " line ", line_number, ": ", count,
                       " numbers where the lines before have ", columns));
    }
    const bool timed = columns == dims + 1;
    if (timed) path.add_times(values[0]);
    for (size_t i = timed ? 1 : 0; i < values.size(); ++i) {
      path.add_points(values[i]);
    }
  }
  if (columns == 0) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": no points"));
  }
  return path;
}

absl::StatusOr<v1::FitnessPath> ReadPathFile(const std::string& file,
                                             int dims) {
  std::ifstream in(file);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat("--fitness-path: cannot read ", file));
  }
  std::stringstream text;
  text << in.rdbuf();
  return ParsePathText(text.str(), dims, file);
}

}  // namespace evo::cli

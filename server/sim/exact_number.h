// A double as text for error messages: absl::StrCat's six significant digits
// when they read back as the same value, otherwise the shortest text that does
// (std::to_chars). So a message never shows an out-of-range value as an
// in-range one ("genes[5] is 1.0000001", not "genes[5] is 1").
#ifndef EVO_SERVER_SIM_EXACT_NUMBER_H_
#define EVO_SERVER_SIM_EXACT_NUMBER_H_

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "absl/strings/str_cat.h"

namespace evo::sim {

inline std::string ExactNumber(double value) {
  std::string text = absl::StrCat(value);
  if (!std::isfinite(value) || std::strtod(text.c_str(), nullptr) == value) {
    return text;
  }
  char buffer[32];
  const std::to_chars_result end =
      std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, end.ptr);
}

}  // namespace evo::sim

#endif  // EVO_SERVER_SIM_EXACT_NUMBER_H_

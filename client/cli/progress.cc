#include "client/cli/progress.h"

#include <algorithm>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli/output.h"

namespace evo::cli {

std::string ProgressLine(const v1::EvolutionProgress& p) {
  std::string line = absl::StrCat(
      p.population(), " generation ", p.generation(), "/",
      p.target_generation(), " evaluated ", p.evaluated(), "/", p.members());
  if (p.evaluated() > 0) {
    absl::StrAppend(&line, " best ", FormatFitness(p.best_fitness()), " mean ",
                    FormatFitness(p.mean_fitness()));
  }
  absl::StrAppend(&line, " state ", v1::EvolutionState_Name(p.state()));
  if (!p.best_genome().empty()) {
    absl::StrAppend(&line, " best_genome ", p.best_genome());
  }
  return line;
}

std::string ProgressBar(const v1::EvolutionProgress& p,
                        int64_t start_generation, int width) {
  const int64_t start = std::min(start_generation, p.generation());
  const double units = static_cast<double>(p.target_generation() - start + 1);
  const double share =
      p.members() > 0 ? static_cast<double>(p.evaluated()) / p.members() : 0;
  double done = static_cast<double>(p.generation() - start) + share;
  double fraction = units > 0 ? std::clamp(done / units, 0.0, 1.0) : 1.0;
  if (p.state() == v1::IDLE) fraction = 1.0;
  const int filled = static_cast<int>(fraction * width + 0.5);
  std::string bar = absl::StrCat(
      "generation ", p.generation(), "/", p.target_generation(), " [",
      std::string(filled, '#'), std::string(width - filled, '.'), "] ",
      p.evaluated(), "/", p.members(), " evaluated");
  if (p.evaluated() > 0) {
    absl::StrAppend(&bar, absl::StrFormat("  best %.4f  mean %.4f",
                                          p.best_fitness(), p.mean_fitness()));
  }
  return bar;
}

void ProgressPrinter::Show(const v1::EvolutionProgress& progress) {
  if (!start_generation_.has_value()) {
    start_generation_ = progress.generation();
  }
  last_ = progress;
  switch (mode_) {
    case Mode::kJson:
      PrintJson(progress);
      return;
    case Mode::kLines:
      std::printf("%s\n", ProgressLine(progress).c_str());
      break;
    case Mode::kBar:
      // Back to the line's start, draw, erase what an older, longer bar left.
      std::printf("\r%s\x1b[K",
                  ProgressBar(progress, *start_generation_, 30).c_str());
      bar_drawn_ = true;
      break;
  }
  std::fflush(stdout);
}

void ProgressPrinter::Finish() {
  if (bar_drawn_) {
    std::printf("\n");
    std::fflush(stdout);
    bar_drawn_ = false;
  }
}

}  // namespace evo::cli

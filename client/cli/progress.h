// Evolution progress as `evo evolve` and `evo watch` show it: a live bar on a
// terminal, otherwise one plain line (or, with --json, one JSON object) per
// progress message.
#ifndef EVO_CLIENT_CLI_PROGRESS_H_
#define EVO_CLIENT_CLI_PROGRESS_H_

#include <cstdint>
#include <optional>
#include <string>

#include "evo/v1/evo.pb.h"

namespace evo::cli {

// "populations/7 generation 3/10 evaluated 12/20 best 1.234567 mean 0.345678
// state EVOLVING best_genome genomes/77" (best and mean only once something
// is evaluated).
std::string ProgressLine(const v1::EvolutionProgress& progress);

// "generation 3/10 [#########...........] 12/20 evaluated  best 1.2346  mean
// 0.3457". The bar fills from `start_generation` (the first message's) to the
// target: each generation to evaluate is one unit of work, the current one
// counted by its evaluated share.
std::string ProgressBar(const v1::EvolutionProgress& progress,
                        int64_t start_generation, int width);

class ProgressPrinter {
 public:
  enum class Mode { kJson, kBar, kLines };
  explicit ProgressPrinter(Mode mode) : mode_(mode) {}

  // Shows one message (redraws the bar in kBar mode).
  void Show(const v1::EvolutionProgress& progress);
  // Ends the bar's line (kBar), so that what follows starts on a new line.
  void Finish();

  const std::optional<v1::EvolutionProgress>& last() const { return last_; }

 private:
  Mode mode_;
  std::optional<int64_t> start_generation_;
  std::optional<v1::EvolutionProgress> last_;
  bool bar_drawn_ = false;
};

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_PROGRESS_H_

// Generation summaries (Store::SummarizeGeneration, SummarizeGenerations):
// one query streams the asked generations' genomes, each generation's done
// ones in ascending order of fitness, and the summaries are accumulated from
// the stream. SQLite has no percentile function, and its window functions
// (ROW_NUMBER and friends over the same order) took 3 to 5 times as long as
// this single ordered scan for 100,000 genomes.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "server/base/status_macros.h"
#include "server/storage/sqlite_statements.h"

namespace evo::storage::internal {

// One generation's summary, from its rows in kGenerationRows' order.
class Accumulator;

namespace {

// The rows of generations ?2..?3 of population ?1, generation by generation;
// within one, those without a fitness (NULL: not done) first, then the done
// ones by ascending fitness, ties by descending id (so the last is the best
// with the lowest id). A range of genomes_by_generation: just those
// generations, sorted one generation at a time.
constexpr char kGenerationRows[] =
    "SELECT generation, id, state, fitness FROM genomes "
    "INDEXED BY genomes_by_generation "
    "WHERE population_id = ?1 AND generation BETWEEN ?2 AND ?3 "
    "ORDER BY generation, fitness, id DESC";

}  // namespace

class Accumulator {
 public:
  explicit Accumulator(int64_t generation) { summary_.generation = generation; }

  int64_t generation() const { return summary_.generation; }

  void Add(int64_t id, int state, double fitness) {
    ++summary_.members;
    if (state == kFailed) {
      ++summary_.failed;
    } else if (state != kDone) {
      ++summary_.unfinished;
    } else {
      done_.push_back(fitness);
      sum_ += fitness;  // in ascending order
      summary_.best_genome_id = id;  // the last one is the best
    }
  }

  GenerationSummary Finish() && {
    summary_.done = static_cast<int64_t>(done_.size());
    if (done_.empty()) return summary_;
    summary_.best_fitness = done_.back();
    summary_.worst_fitness = done_.front();
    summary_.mean_fitness = sum_ / static_cast<double>(done_.size());
    summary_.q1_fitness = Quantile(done_, 0.25);
    summary_.median_fitness = Quantile(done_, 0.5);
    summary_.q3_fitness = Quantile(done_, 0.75);
    return summary_;
  }

 private:
  GenerationSummary summary_;
  std::vector<double> done_;  // ascending
  double sum_ = 0;
};

double Quantile(const std::vector<double>& sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const size_t low = static_cast<size_t>(h);  // floor, as h >= 0
  const double fraction = h - static_cast<double>(low);
  if (fraction == 0) return sorted[low];
  // fraction > 0: h < n - 1, so low + 1 is a rank.
  return sorted[low] + fraction * (sorted[low + 1] - sorted[low]);
}

SummaryBuilder::SummaryBuilder(int64_t first, int64_t last)
    : last_(last), current_(std::make_unique<Accumulator>(first)) {
  summaries_.reserve(static_cast<size_t>(last - first + 1));
}

SummaryBuilder::~SummaryBuilder() = default;

// Finishes the current generation and starts the next (a generation without
// rows, if there were one, is summarised as empty).
void SummaryBuilder::Next() {
  const int64_t generation = current_->generation();
  summaries_.push_back(std::move(*current_).Finish());
  current_ = std::make_unique<Accumulator>(generation + 1);
}

void SummaryBuilder::Add(int64_t generation, int64_t id, int state,
                         double fitness) {
  while (current_->generation() < generation) Next();
  current_->Add(id, state, state == kDone ? fitness : 0.0);
}

std::vector<GenerationSummary> SummaryBuilder::Finish() && {
  while (current_->generation() <= last_) Next();
  return std::move(summaries_);
}

absl::StatusOr<std::vector<GenerationSummary>> SummarizeGenerationRows(
    Connection& db, int64_t population_id, int64_t first, int64_t last) {
  EVO_ASSIGN_OR_RETURN(Statement s, db.Prepare(kGenerationRows));
  s.BindInt(1, population_id);
  s.BindInt(2, first);
  s.BindInt(3, last);
  SummaryBuilder builder(first, last);
  while (true) {
    EVO_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    const int state = static_cast<int>(s.Int(2));
    builder.Add(s.Int(0), s.Int(1), state, state == kDone ? s.Double(3) : 0.0);
  }
  return std::move(builder).Finish();
}

}  // namespace evo::storage::internal

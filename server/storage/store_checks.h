// Internal to server/storage: what every backend shares around its SQL
// (store_logic.h): checks, errors, encodings and summaries, so that SQLite
// and PostgreSQL refuse the same input with the same message and give the
// same answers.
#ifndef EVO_SERVER_STORAGE_STORE_CHECKS_H_
#define EVO_SERVER_STORAGE_STORE_CHECKS_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/storage/records.h"

namespace evo::storage::internal {

// GenomeState values as stored (the genomes.state column).
inline constexpr int kDone = static_cast<int>(GenomeState::kDone);
inline constexpr int kFailed = static_cast<int>(GenomeState::kFailed);

// The wall clock in Unix ms: create and event times.
inline int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// INVALID_ARGUMENT "NAME is NaN, which cannot be stored" for a NaN.
absl::Status NotNaN(double value, absl::string_view name);
// INVALID_ARGUMENT unless 1 <= limit <= 10000.
absl::Status CheckLimit(int limit);
// INVALID_ARGUMENT for a NaN setting (named) or an unknown visibility.
absl::Status CheckPopulation(const PopulationRecord& p);
// INVALID_ARGUMENT unless `visibility` is one of Visibility's values.
absl::Status CheckVisibility(Visibility visibility);
// A generation given whole (generation 0, a bred one): indexes >= 0, distinct.
absl::Status CheckIndexes(const std::vector<NewGenome>& genomes);
// NaN cannot be stored. An ok outcome with a NaN measure becomes a failure
// saying so, rather than failing the whole call: the genome must not stay
// unfinished.
EvaluationOutcome Storable(const EvaluationOutcome& o);

// NOT_FOUND "population 7 does not exist", "genome 12 does not exist",
// "session 3 does not exist", "gallery entry 3 does not exist".
absl::Status PopulationNotFound(int64_t id);
absl::Status GenomeNotFound(int64_t id);
absl::Status SessionNotFound(int64_t id);
absl::Status GalleryEntryNotFound(int64_t id);

// INVALID_ARGUMENT for a user name that is not 1-64 of [A-Za-z0-9_.-], or a
// token hash that is not 64 lowercase hex digits.
absl::Status CheckUserName(const std::string& name);
absl::Status CheckTokenHash(const std::string& hash);

// Genes as a BLOB: 8 bytes per gene, the IEEE bits little-endian.
std::string EncodeGenes(const std::vector<double>& genes);
// INTERNAL naming the genome when the size is not a multiple of 8.
absl::StatusOr<std::vector<double>> DecodeGenes(absl::string_view blob,
                                                int64_t genome_id);

// Doubles stored the same way (a population's fitness path). INTERNAL naming
// the column and population when the size is not a multiple of 8.
absl::StatusOr<std::vector<double>> DecodeDoubles(absl::string_view blob,
                                                  absl::string_view column,
                                                  int64_t population_id);

// A MAP-Elites grid as a BLOB (8 doubles: x measure, min, max, bins, then
// y's; EncodeGenes' bytes) and back: empty for none. INTERNAL naming the
// population for a BLOB that is neither empty nor 64 bytes.
std::string EncodeMapElites(const std::optional<MapElitesGrid>& grid);
absl::StatusOr<std::optional<MapElitesGrid>> DecodeMapElites(
    absl::string_view blob, int64_t population_id);

// The p-quantile (p in [0, 1]) of `sorted` (ascending, not empty), linearly
// interpolated between closest ranks: GenerationSummary's quartiles.
double Quantile(const std::vector<double>& sorted, double p);

// The record of a genome about to be inserted, pending, without its id.
GenomeRecord PendingRecord(int64_t population_id, int64_t generation, int index,
                           const NewGenome& genome, int64_t create_time_ms);

// Adds each ballot's vote to its genome's points and sets picked (ballots on
// genomes not in `genomes` are skipped).
void AddBallots(const std::vector<Ballot>& ballots,
                std::vector<GenomeRecord>* genomes);

// Store::SummarizeGenerations of generations first..last, from their genomes'
// rows: generation by generation ascending; within one, those not done first,
// then the done ones by ascending fitness, ties by descending id (so the last
// is the best with the lowest id). generation_stats.cc.
class Accumulator;
class SummaryBuilder {
 public:
  SummaryBuilder(int64_t first, int64_t last);
  ~SummaryBuilder();
  // `state` is GenomeState's value; `fitness` is read only when done.
  void Add(int64_t generation, int64_t id, int state, double fitness);
  // One summary per generation first..last, in order.
  std::vector<GenerationSummary> Finish() &&;

 private:
  void Next();
  int64_t last_;
  std::vector<GenerationSummary> summaries_;
  std::unique_ptr<Accumulator> current_;
};

// Departures (SQLite's migrations/0006_session_departures.sql): the role a
// user had when it left, and whether the owner removed it.
struct Departure {
  SessionRole role = SessionRole::kBreeder;
  bool removed = false;
};

}  // namespace evo::storage::internal

#endif  // EVO_SERVER_STORAGE_STORE_CHECKS_H_

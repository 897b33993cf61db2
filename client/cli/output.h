// What `evo` prints: JSON (--json: protobuf's JSON form, one object per line)
// or aligned human-readable lines and tables; and its error lines.
#ifndef EVO_CLIENT_CLI_OUTPUT_H_
#define EVO_CLIENT_CLI_OUTPUT_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "evo/v1/evo.pb.h"
#include "google/protobuf/message.h"
#include "google/protobuf/repeated_ptr_field.h"
#include "google/protobuf/timestamp.pb.h"

namespace evo::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;  // the server said no, or a local failure
inline constexpr int kExitUsage = 2;  // a bad command line
// evod could not be reached at all (nothing answered at --server).
inline constexpr int kExitUnreachable = 3;
inline constexpr int kExitInterrupted = 130;  // Ctrl-C (128 + SIGINT)

// --- Errors (to stderr)

// "evo: CODE_NAME: message"; returns kExitError. An unreachable server
// (client::IsUnreachable) is "evo: cannot reach evod at HOST:PORT (is it
// running? --server, $EVO_SERVER)" with gRPC's detail below; kExitUnreachable.
int RpcFailure(const absl::Status& status);
// "evo: message"; returns kExitError.
int LocalFailure(absl::string_view message);

// --- JSON

// The message in protobuf's JSON form on one line: proto field names, every
// field printed (defaults too).
std::string ToJson(const google::protobuf::Message& message);
// ToJson(message) and a newline on stdout.
void PrintJson(const google::protobuf::Message& message);

// --- Human-readable building blocks

// "key  value" lines with the values aligned.
class KeyValues {
 public:
  KeyValues& Add(absl::string_view key, absl::string_view value);
  void Print() const;

 private:
  std::vector<std::pair<std::string, std::string>> rows_;
};

// Columns separated by two spaces, each as wide as its widest cell.
class Table {
 public:
  explicit Table(std::vector<std::string> headers);
  void AddRow(std::vector<std::string> cells);
  void Print() const;
  size_t rows() const { return rows_.size() - 1; }

 private:
  std::vector<std::vector<std::string>> rows_;  // rows_[0]: the headers
};

std::string FormatFitness(double fitness);  // "1.234567"
std::string FormatMetres(double metres);    // "1.2346 m"
// Shortest text that reads back as the same double ("0.1",
// "0.30000000000000004").
std::string FormatDouble(double value);
// Comma-separated, each FormatDouble: fit for --genes.
std::string FormatGenes(absl::Span<const double> genes);
std::string FormatTime(const google::protobuf::Timestamp& time);  // RFC 3339
std::string FormatBytes(int64_t bytes);                           // "1.5 MB"

// --- Human-readable messages

void PrintPopulation(const v1::Population& population);
void PrintPopulationTable(absl::Span<const v1::Population> populations);
// One row per generation: members, evaluated and the fitness statistics
// ("-" while none is done).
void PrintGenerationStatsTable(
    absl::Span<const v1::GenerationStats> generations);
void PrintGenome(const v1::Genome& genome);
void PrintGenomeTable(const std::vector<v1::Genome>& genomes);
void PrintGenomeTable(
    const google::protobuf::RepeatedPtrField<v1::Genome>& genomes);
void PrintMetrics(const v1::Metrics& metrics, KeyValues* out);
void PrintServerStatus(const v1::ServerStatus& status);
void PrintTraceHeader(const v1::TraceHeader& header, int frames_received);

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_OUTPUT_H_

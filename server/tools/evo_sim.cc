// evo-sim: evaluates one genome in-process, without a server, and prints its
// fitness figures (or one JSON object); optionally writes its motion trace as
// JSON.
//
//   evo-sim                                   # the built-in demo walker
//   evo-sim --species morph3d --genes 0.5,... --duration 20 --json
//   evo-sim --trace walker.json --frame-rate 60
//   evo-sim --physics 1 --gait               # version 1, with gait statistics
//   evo-sim --list-species
//
// Exit codes: 0 success, 2 bad command line or invalid input (genes, settings,
// species), 1 the evaluation or writing the trace failed.
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "evo_version.h"
#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "server/base/command_line.h"
#include "server/base/status_macros.h"
#include "server/sim/evaluate.h"
#include "server/sim/settings.h"
#include "server/sim/species.h"

ABSL_FLAG(std::string, species, "walker2d",
          "species to evaluate (default walker2d; see --list-species)");
ABSL_FLAG(std::string, genes, "",
          "comma-separated genes in [0, 1] (default for walker2d: a built-in "
          "demo walker; required for every other species)");
ABSL_FLAG(double, duration, 10, "simulated seconds, (0, 120] (default 10)");
ABSL_FLAG(double, frame_rate, 30,
          "motion-trace frames per second (default 30)");
ABSL_FLAG(int, physics, evo::sim::kLatestPhysicsVersion,
          "physics version (default 2; docs/model.md 4 and 7)");
ABSL_FLAG(double, strength, 0,
          "muscle strength in body weights (version 1: 3 per contact; version "
          "2: 2 in all)");
ABSL_FLAG(double, power, 0,
          "version 2's muscle power, body weights x m/s (default 1)");
ABSL_FLAG(double, upright, 0,
          "UPRIGHT_DISPLACEMENT's fraction of standing height (default 0.5)");
ABSL_FLAG(bool, gait, false,
          "also report gait statistics and the energy audit");
ABSL_FLAG(bool, json, false, "print one JSON object instead of aligned lines");
ABSL_FLAG(std::string, trace, "", "write the motion trace to FILE as JSON");
ABSL_FLAG(bool, list_species, false, "list the species and exit");

namespace evo::sim {
namespace {

constexpr int kExitEvaluationError = 1;
constexpr int kExitUsage = 2;

constexpr absl::string_view kDefaultSpecies = "walker2d";

// The built-in demo walker2d genome: the default when --genes is not given. The
// best forward walker among 20,000 random genomes that stays on its feet
// (airborne under half a second of the ten, never higher than 0.9 m): about 7 m
// forward in 10 s.
constexpr double kDemoWalker[] = {
    0.16183033582283757, 0.0050531590795009906, 0.35031233913164062,
    0.92217265319812725, 0.78194446433469489,   0.46058474956497675,
    0.77206988995700632, 0.48401833438983932,   0.9862470367523809,
    0.20597018471955353, 0.55971056624334292,   0.91333584734527162,
    0.76577863258858558, 0.91341598343732822,   0.60222087139268765,
    0.66615706207331948, 0.25972601609571511,
};

struct Options {
  bool version = false;  // --version: print it and exit
  std::string species{kDefaultSpecies};
  std::optional<std::vector<double>> genes;
  // DefaultSettings(physics) with the flags applied (FinishSettings).
  Settings settings;
  int physics = kLatestPhysicsVersion;
  bool gait = false;
  bool json = false;
  std::optional<std::string> trace_path;
  bool list_species = false;
  bool help = false;
};

// An error and the exit code it calls for.
struct Failure {
  absl::Status status;
  int exit_code;
};

absl::StatusOr<std::vector<double>> ParseGenes(absl::string_view text) {
  std::vector<double> genes;
  int index = 0;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    double value = 0;
    if (!absl::SimpleAtod(absl::StripAsciiWhitespace(part), &value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--genes: gene ", index, " (\"", part, "\") is not a number"));
    }
    genes.push_back(value);
    ++index;
  }
  return genes;
}

const base::CommandLine& SimCommandLine() {
  using base::Flag;
  static const base::CommandLine* line = new base::CommandLine{
      .synopsis = "evo-sim [flags]\n\n"
                  "Evaluates one genome in-process (no server) and prints its "
                  "fitness figures.\n\n",
      .flags = {Flag(FLAGS_species, "NAME"), Flag(FLAGS_genes, "a,b,..."),
                Flag(FLAGS_duration, "S"), Flag(FLAGS_frame_rate, "F"),
                Flag(FLAGS_physics, "1|2"), Flag(FLAGS_strength, "S"),
                Flag(FLAGS_power, "P"), Flag(FLAGS_upright, "F"),
                Flag(FLAGS_gait), Flag(FLAGS_json), Flag(FLAGS_trace, "FILE"),
                Flag(FLAGS_list_species)},
      .max_positional = 0,
      .epilogue = "Exit codes: 0 ok, 2 bad command line or invalid input, 1 "
                  "evaluation failed.\n",
  };
  return *line;
}

// The options from the parsed flags: DefaultSettings(physics), then every
// settings flag the command line gave.
absl::StatusOr<Options> ReadOptions(const base::ParsedCommandLine& parsed) {
  Options o;
  o.help = parsed.action == base::ParsedCommandLine::Action::kHelp;
  o.version = parsed.action == base::ParsedCommandLine::Action::kVersion;
  o.species = absl::GetFlag(FLAGS_species);
  if (parsed.Given("genes")) {
    absl::StatusOr<std::vector<double>> genes =
        ParseGenes(absl::GetFlag(FLAGS_genes));
    if (!genes.ok()) return genes.status();
    o.genes = *std::move(genes);
  }
  o.physics = absl::GetFlag(FLAGS_physics);
  EVO_RETURN_IF_ERROR(base::CheckRange("physics", o.physics, 1, 2));
  if (parsed.Given("trace")) {
    if (absl::GetFlag(FLAGS_trace).empty()) {
      return absl::InvalidArgumentError("--trace: empty file name");
    }
    o.trace_path = absl::GetFlag(FLAGS_trace);
  }
  o.gait = absl::GetFlag(FLAGS_gait);
  o.json = absl::GetFlag(FLAGS_json);
  o.list_species = absl::GetFlag(FLAGS_list_species);
  Settings& s = o.settings;
  s = DefaultSettings(o.physics);
  if (parsed.Given("duration")) s.duration_s = absl::GetFlag(FLAGS_duration);
  if (parsed.Given("frame_rate")) s.frame_rate = absl::GetFlag(FLAGS_frame_rate);
  if (parsed.Given("strength")) {
    s.muscle_strength = absl::GetFlag(FLAGS_strength);
  }
  if (parsed.Given("power")) s.muscle_power = absl::GetFlag(FLAGS_power);
  if (parsed.Given("upright")) {
    s.upright_fraction = absl::GetFlag(FLAGS_upright);
  }
  return o;
}

absl::StatusOr<Options> ParseArgs(int argc, char** argv) {
  absl::StatusOr<base::ParsedCommandLine> parsed =
      base::Parse(SimCommandLine(), argc, argv);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(parsed.status().message(), " (evo-sim --help)"));
  }
  return ReadOptions(*parsed);
}

// The shortest decimal form that reads back as exactly `value` (finite values
// only, as every metric and trace coordinate is).
void AppendDouble(double value, std::string* out) {
  char buffer[32];
  const std::to_chars_result r =
      std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, r.ptr);
}

std::string HashHex(uint64_t hash) {
  return absl::StrCat(absl::Hex(hash, absl::kZeroPad16));
}

// `species` has been accepted by Evaluate, so it is a registered name that
// needs no JSON escaping.
std::string EvaluationJson(absl::string_view species, int physics,
                           const Evaluation& e, const GaitReport* gait) {
  std::string out = absl::StrCat("{\"species\":\"", species,
                                 "\",\"physics_version\":", physics);
  const std::pair<const char*, double> fields[] = {
      {"displacement", e.displacement},
      {"distance", e.distance},
      {"head_height", e.head_height},
      {"upright_displacement", e.upright_displacement},
      {"motor_clock", e.motor_clock},
  };
  for (const auto& [name, value] : fields) {
    absl::StrAppend(&out, ",\"", name, "\":");
    AppendDouble(value, &out);
  }
  absl::StrAppend(&out, ",\"trace_hash\":\"", HashHex(e.trace_hash),
                  "\",\"steps\":", e.steps);
  if (gait != nullptr) {
    const std::pair<const char*, double> stats[] = {
        {"standing_height", gait->standing_height},
        {"airborne_fraction", gait->airborne_fraction},
        {"mean_speed", gait->mean_speed},
        {"peak_speed", gait->peak_speed},
        {"froude", gait->froude},
        {"ground_energy_gain", gait->ground_energy_gain},
        {"muscle_work", gait->muscle_work},
        {"largest_excess", gait->largest_excess},
        {"deepest", gait->deepest},
        {"yielded_fraction", gait->yielded_fraction},
    };
    out += ",\"gait\":{";
    bool first = true;
    for (const auto& [name, value] : stats) {
      absl::StrAppend(&out, first ? "" : ",", "\"", name, "\":");
      AppendDouble(value, &out);
      first = false;
    }
    absl::StrAppend(&out, ",\"excess_steps\":", gait->excess_steps, "}");
  }
  out += "}\n";
  return out;
}

void AppendDoubleArray(const std::vector<double>& values, std::string* out) {
  out->push_back('[');
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out->push_back(',');
    AppendDouble(values[i], out);
  }
  out->push_back(']');
}

std::string TraceJson(const MotionTrace& trace) {
  std::string out =
      absl::StrCat("{\"dims\":", trace.dims,
                   ",\"node_count\":", trace.node_count, ",\"limbs\":[");
  for (size_t i = 0; i < trace.limbs.size(); ++i) {
    absl::StrAppend(&out, i > 0 ? "," : "", "[", trace.limbs[i].first, ",",
                    trace.limbs[i].second, "]");
  }
  out += "],\"frame_rate\":";
  AppendDouble(trace.frame_rate, &out);
  out += ",\"times\":";
  AppendDoubleArray(trace.times, &out);
  out += ",\"positions\":";
  AppendDoubleArray(trace.positions, &out);
  out += "}\n";
  return out;
}

absl::Status WriteFile(const std::string& path, absl::string_view contents) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return absl::UnavailableError(
        absl::StrCat("cannot open ", path, ": ", std::strerror(errno)));
  }
  const bool written =
      std::fwrite(contents.data(), 1, contents.size(), file) == contents.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) {
    return absl::UnavailableError(
        absl::StrCat("cannot write ", path, ": ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

void PrintGait(const GaitReport& g) {
  std::printf("standing      %.3f m (highest node at t = 0)\n",
              g.standing_height);
  std::printf("airborne      %.1f %% of steps\n", 100 * g.airborne_fraction);
  std::printf("speed         %.3f m/s mean, %.3f m/s peak (0.5 s)\n",
              g.mean_speed, g.peak_speed);
  std::printf("froude        %.3f\n", g.froude);
  std::printf("ground energy %.3f J gained, muscles' work %.3f J; %lld steps "
              "gained more (largest excess %.3g J)\n",
              g.ground_energy_gain, g.muscle_work,
              static_cast<long long>(g.excess_steps), g.largest_excess);
  std::printf("deepest       %.4f m below ground\n", g.deepest);
  std::printf("yielded       %.1f %% of steps (motor clock slowed)\n",
              100 * g.yielded_fraction);
}

void PrintHuman(absl::string_view species, const Evaluation& e,
                const Options& options) {
  std::printf("species       %.*s\n", static_cast<int>(species.size()),
              species.data());
  std::printf("physics       version %d\n", options.physics);
  std::printf("displacement  %.3f m\n", e.displacement);
  std::printf("upright       %.3f m (displacement while node 0 is above %g of "
              "standing height)\n",
              e.upright_displacement, options.settings.upright_fraction);
  std::printf("distance      %.3f m\n", e.distance);
  std::printf("head height   %.3f m\n", e.head_height);
  std::printf("motor clock   %.3f of real time\n", e.motor_clock);
  std::printf("trace hash    %s\n", HashHex(e.trace_hash).c_str());
  std::printf("steps         %lld (%.3f s simulated)\n",
              static_cast<long long>(e.steps),
              static_cast<double>(e.steps) / options.settings.steps_per_second);
  if (options.trace_path.has_value() && e.trace.has_value()) {
    std::printf("trace         %s (%d frames at %g fps)\n",
                options.trace_path->c_str(), e.trace->frame_count(),
                e.trace->frame_rate);
  }
}

void PrintSpecies() {
  for (const Species* s : AllSpecies()) {
    std::printf("%-10.*s %3d genes  %dD  %.*s\n",
                static_cast<int>(s->name.size()), s->name.data(), s->gene_count,
                s->dims, static_cast<int>(s->description.size()),
                s->description.data());
  }
}

// The genes to evaluate: --genes, or the demo walker for walker2d.
absl::StatusOr<std::vector<double>> ChooseGenes(const Options& options) {
  if (options.genes.has_value()) return *options.genes;
  absl::StatusOr<const Species*> species = FindSpecies(options.species);
  if (!species.ok()) {
    return absl::InvalidArgumentError(species.status().message());
  }
  if (options.species == kDefaultSpecies) {
    return std::vector<double>(std::begin(kDemoWalker), std::end(kDemoWalker));
  }
  return absl::InvalidArgumentError(
      absl::StrCat("species ", options.species,
                   " has no built-in genome; give one with --genes a,b,c,..."));
}

std::optional<Failure> EvaluateAndReport(const Options& options) {
  absl::StatusOr<std::vector<double>> genes = ChooseGenes(options);
  if (!genes.ok()) return Failure{genes.status(), kExitUsage};
  EvaluationOptions evaluation_options;
  evaluation_options.record_trace = options.trace_path.has_value();
  absl::StatusOr<Evaluation> e =
      Evaluate(options.species, *genes, options.settings, evaluation_options);
  if (!e.ok()) {
    const bool bad_input = absl::IsInvalidArgument(e.status());
    return Failure{e.status(), bad_input ? kExitUsage : kExitEvaluationError};
  }
  if (options.trace_path.has_value()) {
    absl::Status written = WriteFile(*options.trace_path, TraceJson(*e->trace));
    if (!written.ok()) return Failure{written, kExitEvaluationError};
  }
  std::optional<GaitReport> gait;
  if (options.gait) {
    absl::StatusOr<Phenotype> phenotype = Express(options.species, *genes);
    absl::StatusOr<Model> model =
        phenotype.ok() ? Compile(*phenotype, options.settings)
                       : absl::StatusOr<Model>(phenotype.status());
    absl::StatusOr<GaitReport> report =
        model.ok() ? AnalyzeGait(*model) : model.status();
    if (!report.ok()) return Failure{report.status(), kExitEvaluationError};
    gait = *report;
  }
  if (options.json) {
    std::fputs(EvaluationJson(options.species, options.physics, *e,
                              gait ? &*gait : nullptr)
                   .c_str(),
               stdout);
  } else {
    PrintHuman(options.species, *e, options);
    if (gait) PrintGait(*gait);
  }
  return std::nullopt;
}

int Main(int argc, char** argv) {
  absl::StatusOr<Options> options = ParseArgs(argc, argv);
  std::optional<Failure> failure;
  if (!options.ok()) {
    failure = Failure{options.status(), kExitUsage};
  } else if (options->help) {
    std::fputs(base::Usage(SimCommandLine()).c_str(), stdout);
    return 0;
  } else if (options->version) {
    std::printf("evo-sim %s (commit %s)\n", EVO_VERSION, EVO_GIT_COMMIT);
    return 0;
  } else if (options->list_species) {
    PrintSpecies();
    return 0;
  } else {
    failure = EvaluateAndReport(*options);
  }
  if (!failure.has_value()) return 0;
  const absl::string_view message = failure->status.message();
  std::fprintf(stderr, "evo-sim: %.*s\n", static_cast<int>(message.size()),
               message.data());
  return failure->exit_code;
}

}  // namespace
}  // namespace evo::sim

int main(int argc, char** argv) { return evo::sim::Main(argc, argv); }

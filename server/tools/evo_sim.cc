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
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "server/sim/evaluate.h"
#include "server/sim/settings.h"
#include "server/sim/species.h"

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

constexpr absl::string_view kUsage =
    R"(usage: evo-sim [flags]

Evaluates one genome in-process (no server) and prints its fitness figures.

  --species NAME    species to evaluate (default walker2d; see --list-species)
  --genes a,b,...   comma-separated genes in [0, 1] (default for walker2d: a
                    built-in demo walker; required for every other species)
  --duration S      simulated seconds, (0, 120] (default 10)
  --frame-rate F    motion-trace frames per second (default 30)
  --physics 1|2     physics version (default 2; docs/model.md 4 and 7)
  --strength S      muscle strength in body weights (version 1: 3 per
                    contact; version 2: 2 in all)
  --power P         version 2's muscle power, body weights x m/s (default 1)
  --upright F       UPRIGHT_DISPLACEMENT's fraction of standing height
                    (default 0.5)
  --gait            also report gait statistics and the energy audit
  --json            print one JSON object instead of aligned lines
  --trace FILE      write the motion trace to FILE as JSON
  --list-species    list the species and exit
  --help            show this help and exit
  --version         print the version and git commit and exit

Exit codes: 0 ok, 2 bad command line or invalid input, 1 evaluation failed.
)";

struct Options {
  bool version = false;  // --version: print it and exit
  std::string species{kDefaultSpecies};
  std::optional<std::vector<double>> genes;
  // DefaultSettings(physics) with the flags applied (FinishSettings).
  Settings settings;
  int physics = kLatestPhysicsVersion;
  std::optional<double> duration, frame_rate, strength, power, upright;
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

absl::StatusOr<double> ParseDouble(absl::string_view flag,
                                   absl::string_view text) {
  double value = 0;
  if (!absl::SimpleAtod(text, &value)) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": \"", text, "\" is not a number"));
  }
  return value;
}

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

// Where a numeric settings flag goes, or null for another flag.
std::optional<double>* NumberFlag(absl::string_view name, Options* options) {
  if (name == "--duration") return &options->duration;
  if (name == "--frame-rate") return &options->frame_rate;
  if (name == "--strength") return &options->strength;
  if (name == "--power") return &options->power;
  if (name == "--upright") return &options->upright;
  return nullptr;
}

// The settings: the physics version's defaults, then the flags.
void FinishSettings(Options* o) {
  Settings& s = o->settings;
  s = DefaultSettings(o->physics);
  if (o->duration) s.duration_s = *o->duration;
  if (o->frame_rate) s.frame_rate = *o->frame_rate;
  if (o->strength) s.muscle_strength = *o->strength;
  if (o->power) s.muscle_power = *o->power;
  if (o->upright) s.upright_fraction = *o->upright;
}

// Applies one flag that takes a value.
absl::Status ApplyValueFlag(absl::string_view name, absl::string_view value,
                            Options* options) {
  if (name == "--species") {
    options->species = std::string(value);
  } else if (name == "--genes") {
    absl::StatusOr<std::vector<double>> genes = ParseGenes(value);
    if (!genes.ok()) return genes.status();
    options->genes = *std::move(genes);
  } else if (name == "--physics") {
    if (value != "1" && value != "2") {
      return absl::InvalidArgumentError(
          absl::StrCat("--physics: \"", value, "\" is not 1 or 2"));
    }
    options->physics = value == "1" ? 1 : 2;
  } else if (std::optional<double>* slot = NumberFlag(name, options)) {
    absl::StatusOr<double> d = ParseDouble(name, value);
    if (!d.ok()) return d.status();
    *slot = *d;
  } else if (name == "--trace") {
    if (value.empty()) {
      return absl::InvalidArgumentError("--trace: empty file name");
    }
    options->trace_path = std::string(value);
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unknown flag ", name));
  }
  return absl::OkStatus();
}

bool IsSwitch(absl::string_view name) {
  return name == "--json" || name == "--list-species" || name == "--help" ||
         name == "-h" || name == "--gait" || name == "--version";
}

// Applies one flag that takes no value. Precondition: IsSwitch(name).
void ApplySwitch(absl::string_view name, Options* options) {
  if (name == "--json") options->json = true;
  if (name == "--gait") options->gait = true;
  if (name == "--list-species") options->list_species = true;
  if (name == "--help" || name == "-h") options->help = true;
  if (name == "--version") options->version = true;
}

bool TakesValue(absl::string_view name) {
  return name == "--species" || name == "--genes" || name == "--duration" ||
         name == "--frame-rate" || name == "--trace" || name == "--physics" ||
         name == "--strength" || name == "--power" || name == "--upright";
}

// Accepts "--flag value" and "--flag=value".
absl::StatusOr<Options> ParseArgs(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    absl::string_view arg = argv[i];
    std::optional<absl::string_view> value;
    if (const size_t eq = arg.find('=');
        absl::StartsWith(arg, "--") && eq != arg.npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    }
    if (IsSwitch(arg)) {
      if (value.has_value()) {
        return absl::InvalidArgumentError(absl::StrCat(arg, " takes no value"));
      }
      ApplySwitch(arg, &options);
      continue;
    }
    if (!TakesValue(arg)) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown argument \"", arg, "\" (try --help)"));
    }
    if (!value.has_value()) {
      if (i + 1 >= argc) {
        return absl::InvalidArgumentError(absl::StrCat(arg, " needs a value"));
      }
      value = argv[++i];
    }
    absl::Status status = ApplyValueFlag(arg, *value, &options);
    if (!status.ok()) return status;
  }
  FinishSettings(&options);
  return options;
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
    std::fputs(std::string(kUsage).c_str(), stdout);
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

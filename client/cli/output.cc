#include "client/cli/output.h"

#include <algorithm>
#include <charconv>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "client/evo_client.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"

namespace evo::cli {

// ---------------------------------------------------------------------------
// Errors

int RpcFailure(const absl::Status& status) {
  if (client::IsUnreachable(status)) {
    const std::string address = client::UnreachableAddress(status);
    // The library's message is "cannot reach evod at ADDRESS (DETAIL)".
    const absl::string_view detail = absl::StripSuffix(
        absl::StripPrefix(status.message(),
                          absl::StrCat("cannot reach evod at ", address, " (")),
        ")");
    std::fprintf(stderr,
                 "evo: cannot reach evod at %s (is it running? --server, "
                 "$EVO_SERVER)\n  detail: %s\n",
                 address.c_str(), std::string(detail).c_str());
    return kExitUnreachable;
  }
  std::fprintf(stderr, "evo: %s: %s\n",
               absl::StatusCodeToString(status.code()).c_str(),
               std::string(status.message()).c_str());
  return kExitError;
}

int LocalFailure(absl::string_view message) {
  std::fprintf(stderr, "evo: %s\n", std::string(message).c_str());
  return kExitError;
}

// ---------------------------------------------------------------------------
// JSON

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(message, &json, options)
           .ok()) {
    return "{}";  // only for messages that JSON cannot express (none here)
  }
  return json;
}

void PrintJson(const google::protobuf::Message& message) {
  std::printf("%s\n", ToJson(message).c_str());
  std::fflush(stdout);
}

// ---------------------------------------------------------------------------
// Building blocks

KeyValues& KeyValues::Add(absl::string_view key, absl::string_view value) {
  rows_.emplace_back(std::string(key), std::string(value));
  return *this;
}

void KeyValues::Print() const {
  size_t width = 0;
  for (const auto& row : rows_) width = std::max(width, row.first.size());
  for (const auto& [key, value] : rows_) {
    std::printf("%-*s  %s\n", static_cast<int>(width), key.c_str(),
                value.c_str());
  }
}

Table::Table(std::vector<std::string> headers) {
  rows_.push_back(std::move(headers));
}

void Table::AddRow(std::vector<std::string> cells) {
  cells.resize(rows_[0].size());
  rows_.push_back(std::move(cells));
}

void Table::Print() const {
  std::vector<size_t> widths(rows_[0].size(), 0);
  for (const auto& row : rows_) {
    for (size_t i = 0; i < row.size(); ++i) {
      widths[i] = std::max(widths[i], row[i].size());
    }
  }
  for (const auto& row : rows_) {
    std::string line;
    for (size_t i = 0; i < row.size(); ++i) {
      if (i + 1 == row.size()) {
        line += row[i];  // no padding after the last column
      } else {
        absl::StrAppend(&line, row[i],
                        std::string(widths[i] - row[i].size() + 2, ' '));
      }
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::printf("%s\n", line.c_str());
  }
}

std::string FormatFitness(double fitness) {
  return absl::StrFormat("%.6f", fitness);
}

std::string FormatMetres(double metres) {
  return absl::StrFormat("%.4f m", metres);
}

std::string FormatDouble(double value) {
  char buffer[64];
  auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (error != std::errc()) return absl::StrFormat("%.17g", value);
  return std::string(buffer, end);
}

std::string FormatGenes(absl::Span<const double> genes) {
  return absl::StrJoin(genes, ",", [](std::string* out, double gene) {
    out->append(FormatDouble(gene));
  });
}

std::string FormatTime(const google::protobuf::Timestamp& time) {
  if (time.seconds() == 0 && time.nanos() == 0) return "-";
  return google::protobuf::util::TimeUtil::ToString(time);
}

std::string FormatBytes(int64_t bytes) {
  if (bytes < 1000) return absl::StrCat(bytes, " B");
  if (bytes < 1000 * 1000) return absl::StrFormat("%.1f kB", bytes / 1e3);
  if (bytes < 1000LL * 1000 * 1000)
    return absl::StrFormat("%.1f MB", bytes / 1e6);
  return absl::StrFormat("%.2f GB", bytes / 1e9);
}

// ---------------------------------------------------------------------------
// Messages

namespace {

std::string SettingsLine(const v1::SimulationSettings& s) {
  return absl::StrFormat(
      "duration %g s, %g frames/s, %d steps/s, gravity %g, restitution %g "
      "(above %g m/s), friction %g, damping %g/%g, %d impulse iterations, "
      "physics version %d, muscle strength %g, muscle power %g, upright "
      "fraction %g",
      s.duration_s(), s.frame_rate(), s.steps_per_second(), s.gravity(),
      s.restitution(), s.restitution_threshold(), s.friction(),
      s.linear_damping(), s.angular_damping(), s.impulse_iterations(),
      s.physics_version(), s.muscle_strength(), s.muscle_power(),
      s.upright_fraction());
}

std::string BreedingLine(const v1::BreedingSettings& b) {
  return absl::StrFormat(
      "%s, %s crossover, %s selection (tournament size %d), mutation rate %g "
      "sigma %g, elitism %d, vote weight %g",
      v1::ReproductionMode_Name(b.reproduction()),
      v1::CrossoverMode_Name(b.crossover()),
      v1::SelectionMode_Name(b.selection()), b.tournament_size(),
      b.mutation_rate(), b.mutation_sigma(), b.elitism(), b.vote_weight());
}

std::string StatsLine(const v1::GenerationStats& s) {
  std::string line =
      absl::StrCat("generation ", s.generation(), ": ", s.evaluated(), "/",
                   s.members(), " evaluated, ", s.failed(), " failed");
  if (s.evaluated() > s.failed()) {
    absl::StrAppend(&line, ", best ", FormatFitness(s.best_fitness()), " (",
                    s.best_genome(), "), mean ",
                    FormatFitness(s.mean_fitness()));
  }
  return line;
}

std::string Best(const v1::Population& p) {
  if (p.latest().evaluated() <= p.latest().failed()) return "-";
  return FormatFitness(p.latest().best_fitness());
}

// "private", "public" or "members", as `population create --visibility`
// takes them.
std::string VisibilityWord(v1::Visibility visibility) {
  switch (visibility) {
    case v1::PUBLIC:
      return "public";
    case v1::MEMBERS:
      return "members";
    default:
      return "private";
  }
}

}  // namespace

void PrintPopulation(const v1::Population& p) {
  KeyValues kv;
  kv.Add("name", p.name())
      .Add("display_name", p.display_name())
      .Add("species", p.species())
      .Add("size", absl::StrCat(p.size()))
      .Add("seed", absl::StrCat(p.seed()))
      .Add("fitness", v1::FitnessMetric_Name(p.fitness()))
      .Add("owner", p.owner().empty() ? "-" : p.owner())
      .Add("visibility", VisibilityWord(p.visibility()));
  if (p.has_fitness_path()) {
    const v1::FitnessPath& path = p.fitness_path();
    kv.Add("fitness_path",
           absl::StrCat(path.points_size(), " coordinates",
                        path.times_size() > 0
                            ? absl::StrCat(", ", path.times_size(), " times")
                            : ", untimed"));
  }
  if (p.has_map_elites()) {
    const auto axis = [](const v1::GaitMapAxis& a) {
      return absl::StrFormat("%s [%g, %g] in %d bins",
                             v1::GaitMeasure_Name(a.measure()), a.min(),
                             a.max(), a.bins());
    };
    kv.Add("map_elites", absl::StrCat("x ", axis(p.map_elites().x()), ", y ",
                                      axis(p.map_elites().y())));
  }
  kv.Add("generation",
         absl::StrCat(p.generation(), " (target ", p.target_generation(), ")"))
      .Add("state", v1::EvolutionState_Name(p.state()))
      .Add("latest", StatsLine(p.latest()))
      .Add("settings", SettingsLine(p.settings()))
      .Add("breeding", BreedingLine(p.breeding()))
      .Add("created", FormatTime(p.create_time()));
  kv.Print();
}

void PrintPopulationTable(absl::Span<const v1::Population> populations) {
  Table table({"NAME", "SPECIES", "SIZE", "GEN", "TARGET", "STATE", "BEST",
               "OWNER", "VISIBILITY", "DISPLAY NAME"});
  for (const v1::Population& p : populations) {
    table.AddRow({p.name(), p.species(), absl::StrCat(p.size()),
                  absl::StrCat(p.generation()),
                  absl::StrCat(p.target_generation()),
                  v1::EvolutionState_Name(p.state()), Best(p),
                  p.owner().empty() ? "-" : p.owner(),
                  VisibilityWord(p.visibility()), p.display_name()});
  }
  table.Print();
}

void PrintGenerationStatsTable(
    absl::Span<const v1::GenerationStats> generations) {
  Table table({"GEN", "MEMBERS", "EVALUATED", "BEST", "MEAN", "Q1", "MEDIAN",
               "Q3", "WORST"});
  for (const v1::GenerationStats& s : generations) {
    std::vector<std::string> row = {absl::StrCat(s.generation()),
                                    absl::StrCat(s.members()),
                                    absl::StrCat(s.evaluated())};
    const bool any_done = s.evaluated() > s.failed();
    for (double fitness : {s.best_fitness(), s.mean_fitness(), s.q1_fitness(),
                           s.median_fitness(), s.q3_fitness(),
                           s.worst_fitness()}) {
      row.push_back(any_done ? FormatFitness(fitness) : "-");
    }
    table.AddRow(std::move(row));
  }
  table.Print();
}

void PrintGenome(const v1::Genome& g) {
  KeyValues kv;
  kv.Add("name", g.name())
      .Add("population", g.population())
      .Add("generation",
           absl::StrCat(g.generation(), " (index ", g.index(), ")"))
      .Add("species", g.species())
      .Add("origin", v1::Origin_Name(g.origin()))
      .Add("parents",
           g.parents().empty() ? "-" : absl::StrJoin(g.parents(), " "))
      .Add("seed", absl::StrCat(g.seed()))
      .Add("creator", g.creator().empty() ? "-" : g.creator())
      .Add("state", v1::EvaluationState_Name(g.state()));
  if (g.state() == v1::DONE) {
    kv.Add("fitness", FormatFitness(g.fitness()));
    PrintMetrics(g.metrics(), &kv);
  }
  if (g.state() == v1::FAILED) kv.Add("error", g.error());
  kv.Add("created", FormatTime(g.create_time()))
      .Add("genes", FormatGenes(g.genes()));
  kv.Print();
}

template <typename Genomes>
void GenomeTable(const Genomes& genomes) {
  Table table(
      {"NAME", "GEN", "INDEX", "ORIGIN", "STATE", "FITNESS", "PARENTS"});
  for (const v1::Genome& g : genomes) {
    table.AddRow({g.name(), absl::StrCat(g.generation()),
                  absl::StrCat(g.index()), v1::Origin_Name(g.origin()),
                  v1::EvaluationState_Name(g.state()),
                  g.state() == v1::DONE ? FormatFitness(g.fitness()) : "-",
                  g.parents().empty() ? "-" : absl::StrJoin(g.parents(), " ")});
  }
  table.Print();
}

void PrintGenomeTable(const std::vector<v1::Genome>& genomes) {
  GenomeTable(genomes);
}

void PrintGenomeTable(
    const google::protobuf::RepeatedPtrField<v1::Genome>& genomes) {
  GenomeTable(genomes);
}

void PrintMetrics(const v1::Metrics& m, KeyValues* out) {
  out->Add("displacement", FormatMetres(m.displacement()))
      .Add("distance", FormatMetres(m.distance()))
      .Add("head_height", FormatMetres(m.head_height()))
      .Add("upright", FormatMetres(m.upright_displacement()))
      .Add("motor_clock", absl::StrFormat("%.3f", m.motor_clock()));
  // Only evaluations scored against a path have one (FOLLOW_PATH).
  if (m.path_error() != 0) {
    out->Add("path_error",
             absl::StrFormat("%.6f standing heights", m.path_error()));
  }
  out->Add("trace_hash", absl::StrFormat("%016x", m.trace_hash()))
      .Add("steps", absl::StrCat(m.steps()));
}

void PrintServerStatus(const v1::ServerStatus& s) {
  KeyValues kv;
  kv.Add("version", s.version())
      .Add("uptime", absl::StrFormat("%.1f s", s.uptime_s()))
      .Add("workers", absl::StrCat(s.busy_workers(), " busy of ", s.workers()))
      .Add("queue_depth", absl::StrCat(s.queue_depth()))
      .Add("evaluations",
           absl::StrFormat("%d total, %.1f/s (last 10 s)",
                           s.evaluations_total(), s.evaluations_per_second()))
      .Add("evolving", absl::StrCat(s.evolving_populations(), " populations"))
      .Add("database", FormatBytes(s.database_bytes()));
  if (s.has_fleet()) {
    const v1::EvaluatorFleet& f = s.fleet();
    kv.Add("evaluators",
           absl::StrCat(f.ready() ? "ready" : "none ready (batches wait)", ", ",
                        f.batches_total(), " batches, ", f.retries_total(),
                        " retried, ", f.failed_attempts_total(),
                        " failed attempts"));
  }
  if (s.has_shared()) {
    kv.Add("coordinator",
           absl::StrCat(s.shared().coordinator(), ", driving ",
                        s.shared().leases_held(),
                        " populations (the database is shared)"));
  }
  kv.Print();
}

void PrintTraceHeader(const v1::TraceHeader& h, int frames_received) {
  KeyValues kv;
  kv.Add("genome", h.genome())
      .Add("dims", absl::StrCat(h.dims()))
      .Add("nodes", absl::StrCat(h.node_count()))
      .Add("limbs", absl::StrCat(h.limbs_size()))
      .Add("frame_rate", absl::StrFormat("%g frames/s", h.frame_rate()))
      .Add("frames",
           absl::StrCat(frames_received, " received of ", h.frame_count()));
  PrintMetrics(h.metrics(), &kv);
  kv.Print();
}

}  // namespace evo::cli

// evo population create | list | show | stats | delete
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli/commands.h"
#include "client/cli/distinct.h"
#include "client/cli/output.h"
#include "client/svg.h"

namespace evo::cli {
namespace {

constexpr int64_t kInt32Min = std::numeric_limits<int32_t>::min();
constexpr int64_t kInt32Max = std::numeric_limits<int32_t>::max();

constexpr std::pair<absl::string_view, int> kFitness[] = {
    {"displacement", v1::DISPLACEMENT},
    {"distance", v1::DISTANCE},
    {"head_height", v1::HEAD_HEIGHT},
    {"upright", v1::UPRIGHT_DISPLACEMENT},
    {"path", v1::FOLLOW_PATH}};
constexpr std::pair<absl::string_view, int> kVisibility[] = {
    {"private", v1::PRIVATE}, {"public", v1::PUBLIC}, {"members", v1::MEMBERS}};
constexpr std::pair<absl::string_view, int> kCrossover[] = {
    {"uniform", v1::UNIFORM}, {"one_point", v1::ONE_POINT}};
constexpr std::pair<absl::string_view, int> kReproduction[] = {
    {"sexual", v1::SEXUAL}, {"asexual", v1::ASEXUAL}};
constexpr std::pair<absl::string_view, int> kSelection[] = {
    {"tournament", v1::TOURNAMENT}, {"proportional", v1::FITNESS_PROPORTIONAL}};

constexpr std::pair<absl::string_view, int> kMeasures[] = {
    {"displacement", v1::MEASURE_DISPLACEMENT},
    {"distance", v1::MEASURE_DISTANCE},
    {"head_height", v1::MEASURE_HEAD_HEIGHT},
    {"upright", v1::MEASURE_UPRIGHT_DISPLACEMENT},
    {"motor_clock", v1::MEASURE_MOTOR_CLOCK}};

// The breeding flags of `population create`; unset flags stay unset (the
// server's defaults).
void ReadBreeding(Args& args, v1::BreedingSettings* b) {
  if (auto v = args.Double("mutation-rate")) b->set_mutation_rate(*v);
  if (auto v = args.Double("mutation-sigma")) b->set_mutation_sigma(*v);
  if (auto v = args.Choice("crossover", kCrossover)) {
    b->set_crossover(static_cast<v1::CrossoverMode>(*v));
  }
  if (auto v = args.Choice("reproduction", kReproduction)) {
    b->set_reproduction(static_cast<v1::ReproductionMode>(*v));
  }
  if (auto v = args.Choice("selection", kSelection)) {
    b->set_selection(static_cast<v1::SelectionMode>(*v));
  }
  if (auto v = args.Int("tournament-size", kInt32Min, kInt32Max)) {
    b->set_tournament_size(static_cast<int32_t>(*v));
  }
  if (auto v = args.Int("elitism", kInt32Min, kInt32Max)) {
    b->set_elitism(static_cast<int32_t>(*v));
  }
  if (auto v = args.Double("vote-weight")) b->set_vote_weight(*v);
}

int RunCreate(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  args.Require("species");
  args.Require("size");
  args.Require("seed");
  v1::CreatePopulationRequest request;
  request.set_species(args.String("species").value_or(""));
  if (auto v = args.Int("size", kInt32Min, kInt32Max)) {
    request.set_size(static_cast<int32_t>(*v));
  }
  if (auto v = args.Uint("seed")) request.set_seed(*v);
  if (auto v = args.String("name")) request.set_display_name(*v);
  if (auto v = args.Choice("fitness", kFitness)) {
    request.set_fitness(static_cast<v1::FitnessMetric>(*v));
  }
  if (auto v = args.Double("duration")) {
    request.mutable_settings()->set_duration_s(*v);
  }
  ReadPhysicsFlags(args, request.mutable_settings());
  if (auto v = args.Choice("visibility", kVisibility)) {
    request.set_visibility(static_cast<v1::Visibility>(*v));
  }
  ReadBreeding(args, request.mutable_breeding());
  // --map-elites: breed as a map of gaits; --map-x/--map-y/--map-bins shape it.
  if (args.Has("map-elites") || args.Has("map-x") || args.Has("map-y") ||
      args.Has("map-bins")) {
    v1::MapElitesSettings* grid = request.mutable_map_elites();
    if (auto v = args.Choice("map-x", kMeasures)) {
      grid->mutable_x()->set_measure(static_cast<v1::GaitMeasure>(*v));
    }
    if (auto v = args.Choice("map-y", kMeasures)) {
      grid->mutable_y()->set_measure(static_cast<v1::GaitMeasure>(*v));
    }
    if (auto v = args.Int("map-bins", kInt32Min, kInt32Max)) {
      grid->mutable_x()->set_bins(static_cast<int32_t>(*v));
      grid->mutable_y()->set_bins(static_cast<int32_t>(*v));
    }
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  // --fitness-path FILE means --fitness path; another --fitness with it is
  // a contradiction.
  absl::StatusOr<std::optional<v1::FitnessPath>> path =
      ReadFitnessPathFlag(ctx, args, request.species());
  if (absl::IsInvalidArgument(path.status())) {
    return UsageFailure(ctx, path.status());
  }
  if (!path.ok()) return RpcFailure(path.status());
  if (path->has_value()) {
    if (request.fitness() != v1::FITNESS_METRIC_UNSPECIFIED &&
        request.fitness() != v1::FOLLOW_PATH) {
      return UsageFailure(
          ctx,
          absl::InvalidArgumentError(
              "--fitness-path goes with --fitness path (or no --fitness)"));
    }
    request.set_fitness(v1::FOLLOW_PATH);
    *request.mutable_fitness_path() = **path;
  }
  absl::StatusOr<v1::Population> population =
      ctx.client->CreatePopulation(request, ctx.Call());
  if (!population.ok()) return RpcFailure(population.status());
  if (ctx.json) {
    PrintJson(*population);
  } else {
    PrintPopulation(*population);
  }
  return kExitOk;
}

int RunList(Context& ctx, Args& args) {
  args.AtMostPositionals(0);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  v1::ListPopulationsRequest request;
  request.set_page_size(200);
  std::vector<v1::Population> populations;
  do {
    absl::StatusOr<v1::ListPopulationsResponse> page =
        ctx.client->ListPopulations(request, ctx.Call());
    if (!page.ok()) return RpcFailure(page.status());
    if (ctx.json) {
      for (const v1::Population& population : page->populations()) {
        PrintJson(population);
      }
    }
    populations.insert(populations.end(), page->populations().begin(),
                       page->populations().end());
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  if (ctx.json) return kExitOk;
  if (populations.empty()) {
    std::printf("no populations\n");
  } else {
    PrintPopulationTable(populations);
  }
  return kExitOk;
}

// Genomes of a generation read to choose a grid's figures from.
constexpr int kGridCandidates = 200;

// The best (up to kGridMaxFigures) evaluated genomes of the newest generation
// that are not near-duplicates of a better one (distinct.h); when it has none
// evaluated yet (it was just bred), those of the one before. *skipped: the
// near-duplicates passed over.
absl::StatusOr<std::vector<v1::Genome>> BestOfNewest(
    const Context& ctx, const v1::Population& population, int64_t* generation,
    int* skipped) {
  const int64_t oldest = std::max<int64_t>(0, population.generation() - 1);
  for (int64_t g = population.generation(); g >= oldest; --g) {
    v1::ListGenomesRequest request;
    request.set_population(population.name());
    request.set_generation(g);
    request.set_order(v1::BY_FITNESS);
    request.set_page_size(kGridCandidates);
    absl::StatusOr<v1::ListGenomesResponse> page =
        ctx.client->ListGenomes(request, ctx.Call());
    if (!page.ok()) return page.status();
    if (page->genomes_size() > 0) {
      *generation = g;
      const std::vector<v1::Genome> candidates(page->genomes().begin(),
                                               page->genomes().end());
      std::vector<v1::Genome> best;
      for (int i : PickDistinct(candidates, client::kGridMaxFigures,
                                kNearDuplicateGenes, skipped)) {
        best.push_back(candidates[static_cast<size_t>(i)]);
      }
      return best;
    }
  }
  return absl::FailedPreconditionError(absl::StrCat(
      population.name(), " has no evaluated genomes in generation ",
      population.generation(), " yet"));
}

// `population show --svg`: the best of the newest generation side by side.
int WriteBestSvg(const Context& ctx, const v1::Population& population,
                 const std::string& path, std::optional<double> frame_rate) {
  int64_t generation = 0;
  int skipped = 0;
  absl::StatusOr<std::vector<v1::Genome>> best =
      BestOfNewest(ctx, population, &generation, &skipped);
  if (!best.ok()) return RpcFailure(best.status());
  std::vector<client::GridFigure> figures;
  for (const v1::Genome& genome : *best) {
    v1::GetTraceRequest request;
    request.set_genome(genome.name());
    if (frame_rate.has_value()) request.set_frame_rate(*frame_rate);
    absl::StatusOr<client::Trace> trace =
        ctx.client->FetchTrace(request, ctx.Call());
    if (!trace.ok()) return RpcFailure(trace.status());
    figures.push_back(
        {std::move(trace->motion), genome.name(), genome.fitness()});
  }
  std::string title = population.name();
  if (!population.display_name().empty()) {
    absl::StrAppend(&title, " (", population.display_name(), ")");
  }
  absl::StrAppend(&title, ", generation ", generation, ": the best ",
                  figures.size(), " by ",
                  v1::FitnessMetric_Name(population.fitness()),
                  skipped > 0 ? absl::StrCat(" (", skipped,
                                             " near-duplicates skipped)")
                              : "");
  absl::StatusOr<std::string> svg = client::RenderGrid(figures, title);
  if (!svg.ok()) return LocalFailure(svg.status().message());
  if (absl::Status written = WriteFile(path, *svg); !written.ok()) {
    return LocalFailure(written.message());
  }
  if (!ctx.json) {
    std::printf("wrote %s: %zu figures of generation %lld (%d near-duplicates "
                "skipped)\n",
                path.c_str(), figures.size(), static_cast<long long>(generation),
                skipped);
  }
  return kExitOk;
}

// `population show --chart`: fitness per generation, every generation.
int WriteChart(const Context& ctx, const v1::Population& population,
               const std::string& path) {
  v1::ListGenerationStatsRequest request;
  request.set_population(population.name());
  absl::StatusOr<std::vector<v1::GenerationStats>> generations =
      ctx.client->ListAllGenerationStats(request, ctx.Call());
  if (!generations.ok()) return RpcFailure(generations.status());
  std::string title = population.name();
  if (!population.display_name().empty()) {
    absl::StrAppend(&title, " (", population.display_name(), ")");
  }
  absl::StrAppend(&title, ": ", v1::FitnessMetric_Name(population.fitness()),
                  " per generation");
  absl::StatusOr<std::string> svg =
      client::RenderFitnessChart(*generations, title);
  if (!svg.ok()) return LocalFailure(svg.status().message());
  if (absl::Status written = WriteFile(path, *svg); !written.ok()) {
    return LocalFailure(written.message());
  }
  if (!ctx.json) {
    std::printf("wrote %s: %zu generations\n", path.c_str(),
                generations->size());
  }
  return kExitOk;
}

int RunShow(Context& ctx, Args& args) {
  v1::GetPopulationRequest request;
  request.set_name(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  const std::optional<std::string> svg = args.String("svg");
  const std::optional<std::string> chart = args.String("chart");
  const std::optional<double> frame_rate = args.Double("frame-rate");
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::Population> population =
      ctx.client->GetPopulation(request, ctx.Call());
  if (!population.ok()) return RpcFailure(population.status());
  if (ctx.json) {
    PrintJson(*population);
  } else {
    PrintPopulation(*population);
  }
  if (chart.has_value()) {
    if (int code = WriteChart(ctx, *population, *chart); code != kExitOk) {
      return code;
    }
  }
  if (svg.has_value()) {
    return WriteBestSvg(ctx, *population, *svg, frame_rate);
  }
  return kExitOk;
}

absl::string_view MeasureWord(v1::GaitMeasure measure) {
  for (const auto& [word, value] : kMeasures) {
    if (value == measure) return word;
  }
  return "?";
}

// The map as text: y rising up the page, x to the right, each occupied cell
// its best fitness, then the list of cells with their best genomes.
void PrintGaitMap(const v1::GaitMap& map) {
  const int nx = map.x().bins(), ny = map.y().bins();
  std::vector<std::vector<std::string>> grid(
      static_cast<size_t>(ny),
      std::vector<std::string>(static_cast<size_t>(nx), "."));
  for (const v1::GaitMapCell& c : map.cells()) {
    grid[static_cast<size_t>(c.y())][static_cast<size_t>(c.x())] =
        absl::StrFormat("%.2f", c.best_fitness());
  }
  std::printf(
      "%s: %lld evaluated genomes in %d of %d cells (best fitness each)\n",
      map.population().c_str(), static_cast<long long>(map.genomes()),
      map.cells_size(), nx * ny);
  std::printf("y: %s %.3g .. %.3g\n",
              std::string(MeasureWord(map.y().measure())).c_str(),
              map.y().min(), map.y().max());
  for (int y = ny - 1; y >= 0; --y) {
    std::string line = absl::StrFormat("%3d |", y);
    for (const std::string& cell : grid[static_cast<size_t>(y)]) {
      absl::StrAppend(&line, absl::StrFormat("%7s", cell));
    }
    std::printf("%s\n", line.c_str());
  }
  std::string axis = "     ";
  for (int x = 0; x < nx; ++x)
    absl::StrAppend(&axis, absl::StrFormat("%7d", x));
  std::printf("%s\n", axis.c_str());
  std::printf("x: %s %.3g .. %.3g\n\n",
              std::string(MeasureWord(map.x().measure())).c_str(),
              map.x().min(), map.x().max());
  Table table({"CELL", "GENOMES", "BEST", "FITNESS", "X", "Y"});
  for (const v1::GaitMapCell& c : map.cells()) {
    table.AddRow({absl::StrCat(c.x(), ",", c.y()), absl::StrCat(c.count()),
                  c.best_genome(), absl::StrFormat("%.6f", c.best_fitness()),
                  absl::StrFormat("%.4g", c.best_x()),
                  absl::StrFormat("%.4g", c.best_y())});
  }
  table.Print();
}

int RunMap(Context& ctx, Args& args) {
  v1::GetGaitMapRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (auto v = args.Choice("x", kMeasures)) {
    request.mutable_x()->set_measure(static_cast<v1::GaitMeasure>(*v));
  }
  if (auto v = args.Choice("y", kMeasures)) {
    request.mutable_y()->set_measure(static_cast<v1::GaitMeasure>(*v));
  }
  if (auto v = args.Int("x-bins", kInt32Min, kInt32Max)) {
    request.mutable_x()->set_bins(static_cast<int32_t>(*v));
  }
  if (auto v = args.Int("y-bins", kInt32Min, kInt32Max)) {
    request.mutable_y()->set_bins(static_cast<int32_t>(*v));
  }
  if (auto v = args.Int("through", std::numeric_limits<int64_t>::min(),
                        std::numeric_limits<int64_t>::max())) {
    request.set_through_generation(*v);
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::GaitMap> map = ctx.client->GetGaitMap(request, ctx.Call());
  if (!map.ok()) return RpcFailure(map.status());
  if (ctx.json) {
    PrintJson(*map);
  } else {
    PrintGaitMap(*map);
  }
  return kExitOk;
}

int RunStats(Context& ctx, Args& args) {
  v1::ListGenerationStatsRequest request;
  request.set_population(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (auto v = args.Int("from", 0, std::numeric_limits<int64_t>::max())) {
    request.set_start_generation(*v);
  }
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  std::vector<v1::GenerationStats> generations;
  for (;;) {
    absl::StatusOr<v1::ListGenerationStatsResponse> page =
        ctx.client->ListGenerationStats(request, ctx.Call());
    if (!page.ok()) return RpcFailure(page.status());
    if (ctx.json) {
      for (const v1::GenerationStats& stats : page->generations()) {
        PrintJson(stats);
      }
    }
    generations.insert(generations.end(), page->generations().begin(),
                       page->generations().end());
    if (page->next_start_generation() == 0) break;
    request.set_start_generation(page->next_start_generation());
  }
  if (ctx.json) return kExitOk;
  if (generations.empty()) {
    std::printf("no generations from %lld on\n",
                static_cast<long long>(request.start_generation()));
  } else {
    PrintGenerationStatsTable(generations);
  }
  return kExitOk;
}

int RunDelete(Context& ctx, Args& args) {
  v1::DeletePopulationRequest request;
  request.set_name(args.Positional(0, "POP"));
  args.AtMostPositionals(1);
  if (!args.status().ok()) return UsageFailure(ctx, args.status());
  absl::StatusOr<v1::DeletePopulationResponse> response =
      ctx.client->DeletePopulation(request, ctx.Call());
  if (!response.ok()) return RpcFailure(response.status());
  if (ctx.json) {
    PrintJson(*response);
  } else {
    std::printf("deleted %s\n", request.name().c_str());
  }
  return kExitOk;
}

}  // namespace

std::vector<Command> PopulationCommands() {
  return {
      {"population create",
       "--species S --size N --seed K [--name TEXT] "
       "[--fitness displacement|distance|head_height|upright|path] "
       "[--fitness-path FILE] [--map-elites [--map-x MEASURE] [--map-y "
       "MEASURE] [--map-bins N]] "
       "[--mutation-rate R] [--mutation-sigma S] "
       "[--crossover uniform|one_point] [--reproduction sexual|asexual] "
       "[--selection tournament|proportional] [--tournament-size N] "
       "[--elitism N] [--vote-weight W] [--duration S] "
       "[--visibility private|members|public] [--physics 1|2] "
       "[--strength S] [--power P] [--upright F]",
       "create a population and its random generation 0 (private: only you "
       "see it; public: everyone reads it, only you change it). "
       "--fitness-path: breed heads that follow the path drawn in FILE "
       "(lines of x y, or x y z in 3D, in standing heights; a time first "
       "on every line to set the pace). --map-elites: breed a map of gaits "
       "(MAP-Elites: the best of every cell of a MEASURE x MEASURE grid, "
       "default displacement by head_height, 10 bins each)",
       {{"species"},
        {"size"},
        {"seed"},
        {"name"},
        {"fitness"},
        {"mutation-rate"},
        {"mutation-sigma"},
        {"crossover"},
        {"reproduction"},
        {"selection"},
        {"tournament-size"},
        {"elitism"},
        {"vote-weight"},
        {"duration"},
        {"visibility"},
        {"physics"},
        {"strength"},
        {"power"},
        {"upright"},
        {"fitness-path"},
        {"map-elites", false},
        {"map-x"},
        {"map-y"},
        {"map-bins"}},
       RunCreate},
      {"population list", "", "list the populations you can see", {}, RunList},
      {"population show",
       "POP [--svg FILE [--frame-rate F]] [--chart FILE]",
       "show a population; --svg: the best 12 distinct genomes of its newest "
       "generation, "
       "animated side by side (--frame-rate: of the traces; lower for "
       "smaller files); --chart: fitness per generation as an SVG chart",
       {{"svg"}, {"frame-rate"}, {"chart"}},
       RunShow},
      {"population stats",
       "POP [--from N]",
       "fitness per generation (best, mean, quartiles, worst over the "
       "evaluated members), from generation N (default 0) to the newest",
       {{"from"}},
       RunStats},
      {"population map",
       "POP [--x MEASURE] [--y MEASURE] [--x-bins N] [--y-bins N] "
       "[--through G]",
       "a map of gaits: the evaluated genomes in a grid by two measures "
       "(displacement, distance, head_height, upright, motor_clock; default "
       "displacement by head_height, 10 x 10), the best genome of each cell",
       {{"x"}, {"y"}, {"x-bins"}, {"y-bins"}, {"through"}},
       RunMap},
      {"population delete",
       "POP",
       "delete a population and all its genomes (a running evolution stops)",
       {},
       RunDelete},
  };
}

}  // namespace evo::cli

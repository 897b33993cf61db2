// The real clients against a real evod: the `evo` CLI (human and --json output,
// errors, SVG traces) and the Python example client on Debian's
// /usr/bin/python3.
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

class EvodClientsTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
  }

  CommandResult Evo(std::vector<std::string> args) {
    std::vector<std::string> argv = {EVO_CLI_PATH, "--server",
                                     server_->address()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  }

  static std::string ReadFile(const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
};

// A JSON string field's value, found by text ("name":"...").
std::string JsonField(const std::string& json, const std::string& field) {
  const std::string key = "\"" + field + "\":\"";
  const size_t at = json.find(key);
  if (at == std::string::npos) return "";
  const size_t start = at + key.size();
  return json.substr(start, json.find('"', start) - start);
}

TEST_F(EvodClientsTest, TheCliDrivesAWholeRun) {
  CommandResult created =
      Evo({"--json", "population", "create", "--species", "walker2d", "--size",
           "20", "--seed", "3", "--name", "cli \"quoted\" walkers"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  const std::string population = JsonField(created.out, "name");
  ASSERT_THAT(population, StartsWith("populations/"));
  EXPECT_THAT(created.out, HasSubstr("\\\"quoted\\\""));

  CommandResult evolved = Evo({"evolve", population, "--generations", "3"});
  ASSERT_EQ(evolved.exit_code, 0) << evolved.err;
  EXPECT_THAT(evolved.out, HasSubstr("generation 3/3"));

  CommandResult top = Evo({"--json", "genome", "list", population,
                           "--generation", "3", "--top", "2"});
  ASSERT_EQ(top.exit_code, 0) << top.err;
  const std::string best = JsonField(top.out, "name");
  ASSERT_THAT(best, StartsWith("genomes/"));
  // --json is one object per line: per item for listings, one for the rest.
  EXPECT_EQ(std::count(top.out.begin(), top.out.end(), '\n'), 2);
  CommandResult listed = Evo({"--json", "population", "list"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_EQ(std::count(listed.out.begin(), listed.out.end(), '\n'), 1);
  EXPECT_THAT(listed.out, StartsWith("{\"name\":\"populations/"));
  CommandResult traced = Evo({"--json", "trace", best});
  ASSERT_EQ(traced.exit_code, 0) << traced.err;
  EXPECT_EQ(std::count(traced.out.begin(), traced.out.end(), '\n'), 1);
  EXPECT_THAT(traced.out, StartsWith("{\"header\":{"));
  EXPECT_THAT(traced.out, HasSubstr("},\"motion\":{"));

  const std::string svg = dir_ + "/best.svg";
  CommandResult trace = Evo({"trace", best, "--svg", svg});
  ASSERT_EQ(trace.exit_code, 0) << trace.err;
  const std::string drawing = ReadFile(svg);
  EXPECT_THAT(drawing, HasSubstr("<svg"));
  EXPECT_THAT(drawing, HasSubstr("<animate"));
  EXPECT_EQ(std::count(drawing.begin(), drawing.end(), '\n') > 5, true);

  const std::string grid = dir_ + "/grid.svg", chart = dir_ + "/chart.svg";
  CommandResult show = Evo(
      {"population", "show", population, "--svg", grid, "--chart", chart});
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_THAT(ReadFile(grid), HasSubstr("<svg"));
  EXPECT_THAT(show.out, HasSubstr("wrote " + chart + ": 4 generations"));
  EXPECT_THAT(ReadFile(chart), HasSubstr("<path class=\"best\""));

  // One row per generation (a header, then 0..3), or from --from on.
  CommandResult stats = Evo({"population", "stats", population});
  ASSERT_EQ(stats.exit_code, 0) << stats.err;
  EXPECT_THAT(stats.out, StartsWith("GEN  MEMBERS  EVALUATED  BEST"));
  EXPECT_THAT(stats.out, HasSubstr("MEDIAN"));
  EXPECT_EQ(std::count(stats.out.begin(), stats.out.end(), '\n'), 5);
  CommandResult tail =
      Evo({"--json", "population", "stats", population, "--from", "2"});
  ASSERT_EQ(tail.exit_code, 0) << tail.err;
  EXPECT_THAT(tail.out, HasSubstr("\"generation\":\"2\""));
  EXPECT_THAT(tail.out, HasSubstr("\"median_fitness\":"));
  EXPECT_THAT(tail.out, Not(HasSubstr("\"generation\":\"1\"")));
  EXPECT_EQ(Evo({"population", "stats", population, "--from", "-1"}).exit_code,
            2);

  CommandResult lineage = Evo({"genome", "lineage", best, "--depth", "2"});
  EXPECT_EQ(lineage.exit_code, 0) << lineage.err;
  CommandResult status = Evo({"--json", "status"});
  EXPECT_EQ(status.exit_code, 0) << status.err;
  EXPECT_THAT(status.out, HasSubstr("\"workers\":2"));
}

// `evo species` lists what the server breeds, as a table and as JSON, and a
// vertebrate is evaluated by name from the command line.
TEST_F(EvodClientsTest, CliListsTheSpeciesAndEvaluatesAVertebrate) {
  CommandResult table = Evo({"species"});
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_THAT(table.out, HasSubstr("walker2d"));
  EXPECT_THAT(table.out,
              ::testing::ContainsRegex("vertebrate3d +93 +3  3D spine"));
  CommandResult json = Evo({"--json", "species"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out, HasSubstr("\"name\":\"vertebrate2d\",\"gene_count\":53,"
                                  "\"dims\":2"));
  std::string genes;
  for (int i = 0; i < 53; ++i) genes += i == 0 ? "0.3" : ",0.3";
  CommandResult eval = Evo({"--json", "eval", "--species", "vertebrate2d",
                            "--genes", genes, "--duration", "1"});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_THAT(eval.out, HasSubstr("\"steps\":\"120\""));
}

// --fitness-path FILE: eval scores the head against the path, and
// population create breeds towards it (FOLLOW_PATH); a bad file is a usage
// error naming its line.
TEST_F(EvodClientsTest, TheCliFollowsAPathFromAFile) {
  const std::string file = ::testing::TempDir() + "/evo_cli_hop.txt";
  std::ofstream(file) << "# a hop\n0 1\n1 1.5\n2 1\n";
  const std::string genes =
      "0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3";
  CommandResult eval = Evo({"eval", "--species", "walker2d", "--genes", genes,
                            "--duration", "2", "--fitness-path", file});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_THAT(eval.out,
              ::testing::ContainsRegex("path_error +[0-9.]+ standing heights"));
  CommandResult create =
      Evo({"--json", "population", "create", "--species", "walker2d", "--size",
           "6", "--seed", "3", "--duration", "1", "--fitness-path", file});
  ASSERT_EQ(create.exit_code, 0) << create.err;
  EXPECT_THAT(create.out, HasSubstr("\"fitness\":\"FOLLOW_PATH\""));
  EXPECT_THAT(create.out,
              HasSubstr("\"fitness_path\":{\"points\":[0,1,1,1.5,2,1],"));
  CommandResult shown =
      Evo({"population", "show", JsonField(create.out, "name")});
  EXPECT_THAT(shown.out, HasSubstr("fitness_path  6 coordinates, untimed"));

  std::ofstream(file) << "0 1\n1 one\n";
  CommandResult bad = Evo({"eval", "--species", "walker2d", "--genes", genes,
                           "--fitness-path", file});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("line 2: \"one\" is not a number"));
  std::ofstream(file) << "0 1\n1 1\n";
  CommandResult contradiction =
      Evo({"population", "create", "--species", "walker2d", "--size", "6",
           "--seed", "3", "--fitness", "distance", "--fitness-path", file});
  EXPECT_EQ(contradiction.exit_code, 2);
  EXPECT_THAT(contradiction.err, HasSubstr("--fitness-path goes with"));
}

// evo transplant BODY MOTOR: a morph3d body with a walker's motor program.
TEST_F(EvodClientsTest, TheCliTransplantsAMotorProgram) {
  const v1::Population morphs =
      CreatePopulation(client_.get(), "morph3d", 4, 3);
  const v1::Population walkers =
      CreatePopulation(client_.get(), "walker2d", 4, 4);
  const std::string morph =
      AllGenomes(client_.get(), morphs.name()).at(0).name();
  const std::string walker =
      AllGenomes(client_.get(), walkers.name()).at(0).name();
  CommandResult made = Evo({"transplant", morph, walker});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_THAT(made.out, HasSubstr("TRANSPLANT"));
  CommandResult json = Evo({"--json", "transplant", morph, walker});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out, HasSubstr("\"origin\":\"TRANSPLANT\""));
  EXPECT_THAT(json.out, HasSubstr("\"species\":\"morph3d\""));
  CommandResult usage = Evo({"transplant", morph});
  EXPECT_EQ(usage.exit_code, 2);
  EXPECT_THAT(usage.err, HasSubstr("MOTOR"));
}

// evo population map: the grid as text, and GaitMap with --json.
TEST_F(EvodClientsTest, TheCliDrawsTheMapOfGaits) {
  const v1::Population p = CreatePopulation(client_.get(), "walker2d", 12, 5);
  WaitIdle(client_.get(), p.name());
  CommandResult text = Evo({"population", "map", p.name(), "--x-bins", "4",
                            "--y", "distance", "--y-bins", "3"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("12 evaluated genomes in"));
  EXPECT_THAT(text.out, HasSubstr("of 12 cells"));
  EXPECT_THAT(text.out, HasSubstr("y: distance"));
  EXPECT_THAT(text.out, HasSubstr("x: displacement"));
  EXPECT_THAT(text.out, HasSubstr("CELL  GENOMES  BEST"));
  CommandResult json = Evo({"--json", "population", "map", p.name()});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out, HasSubstr("\"measure\":\"MEASURE_HEAD_HEIGHT\""));
  CommandResult bad = Evo({"population", "map", p.name(), "--x", "speed"});
  EXPECT_EQ(bad.exit_code, 2);
}

TEST_F(EvodClientsTest, CliErrorsAreOneLineAndNonZero) {
  CommandResult missing = Evo({"genome", "show", "genomes/424242"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, StartsWith("evo: NOT_FOUND: "));
  EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1);
  CommandResult bad =
      Evo({"eval", "--species", "walker2d", "--genes", "0.5,nan"});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err, StartsWith("evo: "));
  CommandResult usage = Evo({"population", "frobnicate"});
  EXPECT_EQ(usage.exit_code, 2);
}

// --physics chooses the physics version (unset: 2); populations keep theirs,
// and report it with the fitness they breed for.
TEST_F(EvodClientsTest, TheCliChoosesThePhysicsVersion) {
  const std::string genes =
      "0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3";
  CommandResult v2 = Evo({"--json", "eval", "--species", "walker2d", "--genes",
                          genes, "--duration", "2"});
  CommandResult v1 = Evo({"--json", "eval", "--species", "walker2d", "--genes",
                          genes, "--duration", "2", "--physics", "1"});
  ASSERT_EQ(v2.exit_code, 0) << v2.err;
  ASSERT_EQ(v1.exit_code, 0) << v1.err;
  EXPECT_NE(JsonField(v1.out, "trace_hash"), JsonField(v2.out, "trace_hash"));
  EXPECT_THAT(v1.out, HasSubstr("\"motor_clock\":1"));
  CommandResult human = Evo({"eval", "--species", "walker2d", "--genes", genes,
                             "--duration", "2", "--physics", "2"});
  EXPECT_THAT(human.out, HasSubstr("motor_clock"));
  EXPECT_THAT(human.out, HasSubstr("upright "));

  CommandResult created = Evo(
      {"--json", "population", "create", "--species", "walker2d", "--size",
       "4", "--seed", "3", "--physics", "1", "--fitness", "upright",
       "--upright", "0.25", "--strength", "2.5"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  EXPECT_THAT(created.out, HasSubstr("\"physics_version\":1"));
  EXPECT_THAT(created.out, HasSubstr("\"upright_fraction\":0.25"));
  EXPECT_THAT(created.out, HasSubstr("\"muscle_strength\":2.5"));
  EXPECT_THAT(created.out, HasSubstr("UPRIGHT_DISPLACEMENT"));
  CommandResult latest = Evo({"--json", "population", "create", "--species",
                              "walker2d", "--size", "4", "--seed", "3"});
  ASSERT_EQ(latest.exit_code, 0) << latest.err;
  EXPECT_THAT(latest.out, HasSubstr("\"physics_version\":2"));
  EXPECT_THAT(latest.out, HasSubstr("\"muscle_power\":1"));
  CommandResult shown =
      Evo({"population", "show", JsonField(created.out, "name")});
  EXPECT_THAT(shown.out, HasSubstr("physics version 1"));

  CommandResult bad = Evo({"eval", "--species", "walker2d", "--genes", genes,
                           "--physics", "3"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("--physics"));
  CommandResult weak = Evo({"eval", "--species", "walker2d", "--genes", genes,
                            "--power", "0"});
  EXPECT_NE(weak.exit_code, 0);
  EXPECT_THAT(weak.err, HasSubstr("settings.muscle_power"));
}

// evod, evo and evo-sim say which version and commit they were built from,
// all the same one.
TEST_F(EvodClientsTest, EveryProgramNamesItsVersionAndCommit) {
  std::string commit;
  for (const auto& [name, path] :
       std::vector<std::pair<std::string, std::string>>{
           {"evod", EvodPath()}, {"evo", EVO_CLI_PATH}, {"evo-sim", EVO_SIM_PATH}}) {
    CommandResult run = RunCommand({path, "--version"});
    EXPECT_EQ(run.exit_code, 0) << name << ": " << run.err;
    EXPECT_THAT(run.out, ::testing::MatchesRegex(
                             name + " [0-9]+\\.[0-9]+\\.[0-9]+ \\(commit "
                                    "([0-9a-f]{12}(-dirty)?|unknown)\\)\n"));
    const std::string this_commit = run.out.substr(run.out.find("commit "));
    if (commit.empty()) commit = this_commit;
    EXPECT_EQ(this_commit, commit) << name;
  }
}

// The programs share one flag parser (server/base/command_line.h; evo has
// its own, client/cli/args.h): a mistyped flag is named, with the flag meant,
// and exits 2 without doing anything; both spellings of a name work.
TEST_F(EvodClientsTest, EveryProgramNamesAMistypedFlagAndTheOneMeant) {
  struct Case {
    std::vector<std::string> command;
    std::string error;
  };
  const std::vector<Case> cases = {
      {{EvodPath(), "--wokers", "2"},
       "unknown flag --wokers (did you mean --workers?)"},
      {{EvodPath(), "--max-queued-per-user", "0"},
       "--max-queued-per-user is 0; it must be in [1, 1000000000]"},
      {{EvodPath(), "--workers", "two"},
       "--workers is \"two\"; it must be an integer"},
      {{EvodPath(), "user", "add", "ann", "--creat"},
       "unknown flag --creat (did you mean --create?)"},
      {{EVO_SIM_PATH, "--duratoin", "3"},
       "unknown flag --duratoin (did you mean --duration?)"},
      {{EVO_SIM_PATH, "--physics", "3"}, "--physics is 3; it must be in [1, 2]"},
      {{EVO_CLI_PATH, "--jsn", "population", "list"}, "unknown flag --jsn"},
  };
  for (const Case& c : cases) {
    CommandResult run = RunCommand(c.command);
    EXPECT_EQ(run.exit_code, 2) << c.command[1] << ": " << run.err;
    EXPECT_THAT(run.err, HasSubstr(c.error)) << c.command[1];
  }
  // The underscore spelling is the same flag.
  CommandResult sim = RunCommand({EVO_SIM_PATH, "--frame_rate=10", "--json"});
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  EXPECT_THAT(RunCommand({EvodPath(), "--help"}).out,
              HasSubstr("--max-evaluations-per-user N"));
}

TEST_F(EvodClientsTest, ThePythonExampleBreedsAndPrintsTheBest) {
  CommandResult run = RunCommand(
      {"/usr/bin/python3", EVO_SOURCE_DIR "/client/python/example.py",
       "--server", server_->address(), "--generations", "2", "--stubs",
       EVO_PY_STUBS});
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  std::vector<std::string> lines =
      absl::StrSplit(run.out, '\n', absl::SkipEmpty());
  ASSERT_FALSE(lines.empty());
  const std::vector<std::string> best = absl::StrSplit(lines.back(), ' ');
  ASSERT_EQ(best.size(), 6u) << lines.back();
  EXPECT_EQ(best[0], "best");
  EXPECT_THAT(best[1], StartsWith("genomes/"));
  EXPECT_EQ(std::vector<std::string>(absl::StrSplit(best[5], ',')).size(), 17u);
  // The genome it names exists on the server and is as good as the best of the
  // last generation (which may be its elite copy).
  v1::GetGenomeRequest get;
  get.set_name(best[1]);
  ASSERT_OK_AND_ASSIGN(genome, client_->GetGenome(get));
  EXPECT_EQ(genome.state(), v1::DONE);
  v1::GetPopulationRequest population;
  population.set_name(genome.population());
  ASSERT_OK_AND_ASSIGN(bred, client_->GetPopulation(population));
  EXPECT_EQ(bred.generation(), 2);
  EXPECT_EQ(genome.fitness(), bred.latest().best_fitness());
}

TEST_F(EvodClientsTest, ThePythonSessionExampleVotesPublishesAndBranches) {
  CommandResult run = RunCommand(
      {"/usr/bin/python3", EVO_SOURCE_DIR "/client/python/session_example.py",
       "--server", server_->address(), "--generations", "2", "--stubs",
       EVO_PY_STUBS, "--timeout", "60"});
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  EXPECT_THAT(
      run.out,
      HasSubstr("events SNAPSHOT VOTE VOTE ADVANCED VOTE VOTE ADVANCED\n"));
  EXPECT_THAT(run.out, HasSubstr("published gallery/1 "));
  EXPECT_THAT(run.out,
              HasSubstr("branched populations/2 from gallery/1, size 8"));
  // The branch exists, its generation 0 descends from the published genome.
  v1::GetGalleryEntryRequest entry;
  entry.set_entry("gallery/1");
  ASSERT_OK_AND_ASSIGN(published, client_->GetGalleryEntry(entry));
  EXPECT_EQ(published.genome().generation(), 2);
  const std::vector<v1::Genome> branch =
      AllGenomes(client_.get(), "populations/2");
  ASSERT_EQ(branch.size(), 8u);
  for (const v1::Genome& g : branch) {
    ASSERT_EQ(g.parents_size(), 1);
    EXPECT_EQ(g.parents(0), published.genome().name());
  }
}

}  // namespace
}  // namespace evo::testing

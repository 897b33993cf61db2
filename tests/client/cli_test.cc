// The evo CLI: its parser and printing as units, and the built binary
// (EVO_BINARY) run as a process against an in-process FakeEvo: exit codes,
// error lines, JSON and human output, Ctrl-C detaching.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/cli/args.h"
#include "client/cli/distinct.h"
#include "client/cli/output.h"
#include "client/cli/progress.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/fake_evo.h"

namespace evo::cli {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

const std::vector<FlagSpec> kFlags = {
    {"size"}, {"rate"}, {"genes", true, true}, {"all", false}, {"mode"}};

absl::StatusOr<Args> Parse(std::vector<std::string> words) {
  return Args::Parse(words, kFlags);
}

TEST(ArgsTest, FlagsValuesAndPositionals) {
  absl::StatusOr<Args> args =
      Parse({"populations/7", "--size", "20", "--rate=0.5", "--all", "--genes",
             "0.1", "--genes=0.2", "--", "--size"});
  ASSERT_TRUE(args.ok()) << args.status();
  EXPECT_EQ(args->positional(),
            (std::vector<std::string>{"populations/7", "--size"}));
  EXPECT_EQ(args->Int("size", 2, 100), 20);
  EXPECT_EQ(args->Double("rate"), 0.5);
  EXPECT_TRUE(args->Has("all"));
  EXPECT_EQ(args->Strings("genes"), (std::vector<std::string>{"0.1", "0.2"}));
  EXPECT_FALSE(args->Has("mode"));
  EXPECT_EQ(args->Int("mode", 0, 1), std::nullopt);
  EXPECT_TRUE(args->status().ok());
}

// The leading flags stop at the first word that is not one (the command).
TEST(ArgsTest, ParseLeadingStopsAtTheFirstPositional) {
  size_t consumed = 99;
  const std::vector<std::string> words = {"--size", "3", "--all", "population",
                                          "list", "--rate", "1"};
  absl::StatusOr<Args> args = Args::ParseLeading(words, kFlags, &consumed);
  ASSERT_TRUE(args.ok()) << args.status();
  EXPECT_EQ(consumed, 3u);
  EXPECT_EQ(args->Int("size", 2, 100), 3);
  EXPECT_TRUE(args->Has("all"));
  EXPECT_FALSE(args->Has("rate"));
  EXPECT_TRUE(args->positional().empty());
  const std::vector<std::string> dashes = {"--all", "--", "list"};
  ASSERT_TRUE(Args::ParseLeading(dashes, kFlags, &consumed).ok());
  EXPECT_EQ(consumed, 2u);
  const std::vector<std::string> only = {"--all"};
  ASSERT_TRUE(Args::ParseLeading(only, kFlags, &consumed).ok());
  EXPECT_EQ(consumed, 1u);
  const std::vector<std::string> bad = {"--nope", "list"};
  EXPECT_FALSE(Args::ParseLeading(bad, kFlags, &consumed).ok());
}

TEST(ArgsTest, ParseErrors) {
  EXPECT_THAT(std::string(Parse({"--nope"}).status().message()),
              HasSubstr("unknown flag --nope"));
  EXPECT_THAT(std::string(Parse({"--size"}).status().message()),
              HasSubstr("--size needs a value"));
  EXPECT_THAT(std::string(Parse({"--size", "--all"}).status().message()),
              HasSubstr("--size needs a value"));
  EXPECT_THAT(std::string(Parse({"--all=1"}).status().message()),
              HasSubstr("takes no value"));
  EXPECT_THAT(
      std::string(Parse({"--size", "1", "--size", "2"}).status().message()),
      HasSubstr("more than once"));
}

TEST(ArgsTest, TypedAccessorsRecordTheFirstError) {
  Args args =
      *Parse({"a", "b", "--size", "x", "--rate", "1e999", "--mode", "up"});
  EXPECT_EQ(args.Int("size", 0, 10), std::nullopt);
  EXPECT_EQ(args.Double("rate"), std::nullopt);
  EXPECT_THAT(std::string(args.status().message()), HasSubstr("--size"));
  args = *Parse({"--size", "11", "--mode", "up"});
  args.Int("size", 0, 10);
  EXPECT_THAT(std::string(args.status().message()),
              HasSubstr("outside [0, 10]"));
  args = *Parse({"--mode", "UP"});
  constexpr std::pair<absl::string_view, int> kModes[] = {{"up", 1},
                                                          {"down", 2}};
  EXPECT_EQ(args.Choice("mode", kModes), 1);
  args = *Parse({"--mode", "left"});
  EXPECT_EQ(args.Choice("mode", kModes), std::nullopt);
  EXPECT_THAT(std::string(args.status().message()),
              HasSubstr("one of up|down"));
  args = *Parse({"--size", "-1"});
  EXPECT_EQ(args.Uint("size"), std::nullopt);
  args = *Parse({"a", "b"});
  args.AtMostPositionals(1);
  EXPECT_THAT(std::string(args.status().message()), HasSubstr("\"b\""));
  args = *Parse({});
  args.Positional(0, "POP");
  args.Require("size");
  EXPECT_EQ(args.status().message(), "missing POP");
}

TEST(ArgsTest, Genes) {
  EXPECT_EQ(*ParseGenes("0.5, 0.25,1"), (std::vector<double>{0.5, 0.25, 1}));
  EXPECT_FALSE(ParseGenes("0.5,,1").ok());
  EXPECT_FALSE(ParseGenes("0.5,nan").ok());
  EXPECT_FALSE(ParseGenes("").ok());
}

TEST(OutputTest, NumbersRoundTrip) {
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(0.30000000000000004), "0.30000000000000004");
  EXPECT_EQ(FormatGenes(std::vector<double>{0.5, 1, 0.125}), "0.5,1,0.125");
  EXPECT_EQ(FormatFitness(1.5), "1.500000");
  EXPECT_EQ(FormatBytes(49152), "49.2 kB");
}

TEST(OutputTest, JsonUsesProtoNamesAndPrintsDefaults) {
  v1::EvolutionProgress progress;
  progress.set_population("populations/1");
  progress.set_generation(3);
  const std::string json = ToJson(progress);
  EXPECT_THAT(json, HasSubstr("\"population\":\"populations/1\""));
  EXPECT_THAT(json, HasSubstr("\"generation\":\"3\""));  // int64 as a string
  EXPECT_THAT(json, HasSubstr("\"best_genome\":\"\""));
  EXPECT_THAT(json, HasSubstr("\"target_generation\":\"0\""));
  EXPECT_EQ(json.find('\n'), std::string::npos);
}

v1::EvolutionProgress Progress(int64_t generation, int64_t target,
                               int64_t evaluated, int64_t members) {
  v1::EvolutionProgress p;
  p.set_population("populations/1");
  p.set_generation(generation);
  p.set_target_generation(target);
  p.set_evaluated(evaluated);
  p.set_members(members);
  p.set_state(v1::EVOLVING);
  p.set_best_fitness(1.5);
  return p;
}

TEST(ProgressTest, BarFillsFromTheFirstGenerationToTheTarget) {
  // Generations 0..4 to evaluate: 5 units; 2 done and half of the third.
  EXPECT_EQ(ProgressBar(Progress(2, 4, 10, 20), 0, 10),
            "generation 2/4 [#####.....] 10/20 evaluated  best 1.5000  mean "
            "0.0000");
  EXPECT_THAT(ProgressBar(Progress(0, 4, 0, 20), 0, 10),
              HasSubstr("[..........]"));
  v1::EvolutionProgress idle = Progress(4, 4, 20, 20);
  idle.set_state(v1::IDLE);
  EXPECT_THAT(ProgressBar(idle, 0, 10), HasSubstr("[##########]"));
}

TEST(ProgressTest, Line) {
  EXPECT_EQ(ProgressLine(Progress(2, 4, 0, 20)),
            "populations/1 generation 2/4 evaluated 0/20 state EVOLVING");
  v1::EvolutionProgress p = Progress(2, 4, 5, 20);
  p.set_best_genome("genomes/9");
  EXPECT_EQ(ProgressLine(p),
            "populations/1 generation 2/4 evaluated 5/20 best 1.500000 mean "
            "0.000000 state EVOLVING best_genome genomes/9");
}

// ---------------------------------------------------------------------------
// The binary

struct Result {
  int exit_code = -1;
  std::string out, err;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs evo with `args`; with interrupt_once_out_has, sends SIGINT as soon as
// its standard output holds that text (so never before evo has started
// watching, however loaded the machine).
Result RunEvo(const std::vector<std::string>& args,
              const std::string& interrupt_once_out_has = "") {
  const std::string dir = ::testing::TempDir();
  // Unique per process and call: ctest may run the tests in parallel.
  static int calls = 0;
  const std::string stem =
      absl::StrCat(dir, "/evo_cli_test_", getpid(), "_", ++calls);
  const std::string out = stem + ".out", err = stem + ".err";
  std::vector<char*> argv = {const_cast<char*>(EVO_BINARY)};
  for (const std::string& a : args)
    argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1);
    dup2(e, 2);
    execv(EVO_BINARY, argv.data());
    _exit(127);
  }
  if (!interrupt_once_out_has.empty()) {
    // Bounded: 60 s of 10 ms polls.
    for (int i = 0; i < 6000; ++i) {
      if (ReadAll(out).find(interrupt_once_out_has) != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, SIGINT);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  Result result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadAll(out);
  result.err = ReadAll(err);
  std::remove(out.c_str());
  std::remove(err.c_str());
  return result;
}

v1::Genome WithGenes(std::vector<double> genes) {
  v1::Genome g;
  for (double x : genes) g.add_genes(x);
  return g;
}

TEST(DistinctTest, GeneDistanceIsTheRootMeanSquare) {
  EXPECT_DOUBLE_EQ(GeneDistance({0.0, 0.0, 0.0, 0.0}, {0.2, 0.0, 0.0, 0.0}), 0.1);
  EXPECT_EQ(GeneDistance({0.5}, {0.5}), 0.0);
  EXPECT_EQ(GeneDistance({0.5}, {0.5, 0.5}),
            std::numeric_limits<double>::infinity());
}

TEST(DistinctTest, NearDuplicatesOfABetterGenomeAreSkipped) {
  // Best first: an elite, its mutant (one gene of 17 moved by 0.1: RMS
  // 0.024), a genuinely different genome, a copy of that one, and another.
  std::vector<double> elite(17, 0.5), mutant = elite, other(17, 0.9),
      third(17, 0.1);
  mutant[3] += 0.1;
  const std::vector<v1::Genome> best = {WithGenes(elite), WithGenes(mutant),
                                        WithGenes(other), WithGenes(other),
                                        WithGenes(third)};
  int skipped = 0;
  EXPECT_EQ(PickDistinct(best, 12, kNearDuplicateGenes, &skipped),
            (std::vector<int>{0, 2, 4}));
  EXPECT_EQ(skipped, 2);
  EXPECT_EQ(PickDistinct(best, 2, kNearDuplicateGenes, &skipped),
            (std::vector<int>{0, 2}));
  EXPECT_EQ(PickDistinct(best, 12, 0.0, &skipped).size(), 5u);
  EXPECT_EQ(skipped, 0);
}

TEST(EvoBinaryTest, HelpAndUsageErrors) {
  Result help = RunEvo({"--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr("population create"));
  EXPECT_EQ(RunEvo({}).exit_code, 2);
  Result unknown = RunEvo({"frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_THAT(unknown.err, StartsWith("evo: unknown command \"frobnicate\""));
  Result missing = RunEvo({"population", "create", "--species", "walker2d"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, StartsWith("evo: missing --size\nusage: evo"));
  EXPECT_EQ(RunEvo({"genome", "show"}).exit_code, 2);
  EXPECT_EQ(RunEvo({"--timeout", "x", "status"}).exit_code, 2);
  Result command_help = RunEvo({"evolve", "--help"});
  EXPECT_EQ(command_help.exit_code, 0);
  EXPECT_THAT(command_help.out, HasSubstr("--generations N"));
}

// Nothing listening, or no such host: exit 3 (not 1, a server's answer) and
// one line that says what to check, then gRPC's detail.
TEST(EvoBinaryTest, UnreachableServer) {
  for (const std::string server : {"127.0.0.1:1", "nosuchhost.invalid:50051"}) {
    Result result = RunEvo({"--server", server, "status"});
    EXPECT_EQ(result.exit_code, 3) << result.err;
    EXPECT_THAT(result.err,
                StartsWith(absl::StrCat("evo: cannot reach evod at ", server,
                                        " (is it running? --server, "
                                        "$EVO_SERVER)\n  detail: ")));
    EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 2);
  }
}

TEST(EvoBinaryTest, VersionNamesTheCommit) {
  Result result = RunEvo({"--version"});
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.out, ::testing::MatchesRegex(
                              "evo [0-9]+\\.[0-9]+\\.[0-9]+ \\(commit "
                              "([0-9a-f]{12}(-dirty)?|unknown)\\)\n"));
}

TEST(EvoBinaryTest, AMistypedCommandGetsASuggestion) {
  Result typo = RunEvo({"populaton", "list"});
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_THAT(typo.err, HasSubstr("did you mean \"population\"?"));
  Result sub = RunEvo({"population", "lst"});
  EXPECT_EQ(sub.exit_code, 2);
  EXPECT_THAT(sub.err, HasSubstr("did you mean \"population list\"?"));
  Result far = RunEvo({"frobnicate"});
  EXPECT_THAT(far.err, Not(HasSubstr("did you mean")));
}

class EvoAgainstFakeTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(server_.ok()); }
  Result Evo(std::vector<std::string> args,
             const std::string& interrupt_once_out_has = "") {
    args.insert(args.begin(), {"--server", server_.address()});
    return RunEvo(args, interrupt_once_out_has);
  }
  client::FakeServer server_;
};

TEST_F(EvoAgainstFakeTest, JsonIsOneObjectPerLine) {
  Result result =
      Evo({"--json", "eval", "--species", "walker2d", "--genes", "0.25,0.5"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.out, StartsWith("{\"tag\":\"0\",\"metrics\":{"));
  EXPECT_THAT(result.out, HasSubstr("\"displacement\":0.75"));
  EXPECT_EQ(std::count(result.out.begin(), result.out.end(), '\n'), 1);
  // Global flags are accepted after the command too.
  Result after = Evo({"status", "--json"});
  EXPECT_THAT(after.out, HasSubstr("\"version\":\"fake\""));
}

TEST_F(EvoAgainstFakeTest, ServerErrorsAreOneLine) {
  Result result = Evo({"eval", "--species", "", "--genes", "0.1"});
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.err, "evo: INVALID_ARGUMENT: species: empty\n");
  Result missing = Evo({"population", "show", "9"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(missing.err, "evo: NOT_FOUND: name: no population 9\n");
}

TEST_F(EvoAgainstFakeTest, HumanOutput) {
  Result eval = Evo({"eval", "--species", "walker2d", "--genes", "0.25,0.5"});
  EXPECT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_THAT(eval.out, HasSubstr("displacement  0.7500 m\n"));
  Result status = Evo({"status"});
  EXPECT_THAT(status.out, HasSubstr("version      fake\n"));
}

TEST_F(EvoAgainstFakeTest, GenomeListPages) {
  Result one = Evo({"genome", "list", "1"});
  EXPECT_EQ(one.exit_code, 0) << one.err;
  EXPECT_THAT(one.out, HasSubstr("--all"));
  Result all = Evo({"genome", "list", "1", "--all"});
  const std::vector<std::string> lines =
      absl::StrSplit(all.out, '\n', absl::SkipEmpty());
  EXPECT_EQ(lines.size(), 11u);  // the header and 10 genomes
  // --json: one object per genome, over every page.
  Result json = Evo({"--json", "genome", "list", "1", "--all"});
  EXPECT_EQ(std::count(json.out.begin(), json.out.end(), '\n'), 10);
  EXPECT_THAT(json.out, StartsWith("{\"name\":\"genomes/"));
}

TEST_F(EvoAgainstFakeTest, EvolvePrintsALinePerProgressWithoutATerminal) {
  Result result = Evo({"evolve", "populations/1", "--generations", "3"});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  const std::vector<std::string> lines =
      absl::StrSplit(result.out, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0],
            "populations/1 generation 1/3 evaluated 0/0 state "
            "EVOLUTION_STATE_UNSPECIFIED");
  EXPECT_THAT(lines[3], StartsWith("stream ended: populations/1"));
}

TEST_F(EvoAgainstFakeTest, CtrlCDetachesWithExitCode130) {
  Result result =
      Evo({"watch", "populations/1"}, "populations/1 generation 0/0");
  EXPECT_EQ(result.exit_code, 130);
  EXPECT_EQ(result.err,
            "detached; the run goes on (evo watch populations/1)\n");
  EXPECT_THAT(result.out, StartsWith("populations/1 generation 0/0"));
}

TEST_F(EvoAgainstFakeTest, TraceToSvg) {
  const std::string path =
      absl::StrCat(::testing::TempDir(), "/evo_cli_test_", getpid(), ".svg");
  Result result = Evo({"trace", "genomes/3", "--svg", path});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_THAT(result.out, HasSubstr("frames        25 received of 25\n"));
  EXPECT_THAT(ReadAll(path), HasSubstr("<title>genomes/3  displacement 0 m"));
  std::remove(path.c_str());
  Result bad = Evo({"trace", "bad"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, StartsWith("evo: INTERNAL: malformed trace stream"));
}

}  // namespace
}  // namespace evo::cli

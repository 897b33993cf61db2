// The shared command-line parser (command_line.h), on flags of its own.
#include "server/base/command_line.h"

#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

ABSL_FLAG(std::string, test_db, "evo.db", "SQLite database file");
ABSL_FLAG(int, test_workers, 0, "evaluation threads (default: one per core)");
ABSL_FLAG(double, test_duration, 10, "seconds of motion");
ABSL_FLAG(bool, test_json, false, "one JSON object per line");
ABSL_FLAG(int, test_unlisted, 0, "linked into the program but not accepted");

namespace evo::base {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class CommandLineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::SetFlag(&FLAGS_test_db, "evo.db");
    absl::SetFlag(&FLAGS_test_workers, 0);
    absl::SetFlag(&FLAGS_test_duration, 10);
    absl::SetFlag(&FLAGS_test_json, false);
  }

  absl::StatusOr<ParsedCommandLine> Run(std::vector<std::string> args) {
    args.insert(args.begin(), "prog");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    return Parse(line_, static_cast<int>(argv.size()), argv.data());
  }

  CommandLine line_{
      .synopsis = "prog [flags] [NAME]",
      .flags = {Flag(FLAGS_test_db, "PATH"), Flag(FLAGS_test_workers, "N"),
                Flag(FLAGS_test_duration, "SECONDS"), Flag(FLAGS_test_json)},
      .max_positional = 1,
      .epilogue = "",
  };
};

TEST_F(CommandLineTest, AcceptsDashesUnderscoresSpacesAndEquals) {
  absl::StatusOr<ParsedCommandLine> p =
      Run({"--test-db", "a.db", "--test_workers=3", "--test-duration=2.5",
           "--test-json", "alice"});
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->action, ParsedCommandLine::Action::kRun);
  EXPECT_EQ(absl::GetFlag(FLAGS_test_db), "a.db");
  EXPECT_EQ(absl::GetFlag(FLAGS_test_workers), 3);
  EXPECT_EQ(absl::GetFlag(FLAGS_test_duration), 2.5);
  EXPECT_TRUE(absl::GetFlag(FLAGS_test_json));
  EXPECT_THAT(p->positional, ElementsAre("alice"));
  EXPECT_TRUE(p->Given("test_db"));
  EXPECT_FALSE(Run({})->Given("test_db"));
}

TEST_F(CommandLineTest, ABoolTakesAnExplicitValueOnlyAfterEquals) {
  ASSERT_TRUE(Run({"--test-json=false"}).ok());
  EXPECT_FALSE(absl::GetFlag(FLAGS_test_json));
  EXPECT_EQ(Run({"--test-json=maybe"}).status().message(),
            "--test-json is \"maybe\"; it must be true or false");
}

TEST_F(CommandLineTest, ErrorsNameTheFlag) {
  EXPECT_EQ(Run({"--test-wokers", "2"}).status().message(),
            "unknown flag --test-wokers (did you mean --test-workers?)");
  EXPECT_EQ(Run({"--zzz"}).status().message(), "unknown flag --zzz");
  EXPECT_EQ(Run({"--test-db"}).status().message(), "--test-db needs a value");
  EXPECT_EQ(Run({"--test-workers", "two"}).status().message(),
            "--test-workers is \"two\"; it must be an integer");
  EXPECT_EQ(Run({"--test-duration=fast"}).status().message(),
            "--test-duration is \"fast\"; it must be a number");
  EXPECT_EQ(Run({"a", "b"}).status().message(),
            "too many arguments (at most 1)");
  for (const auto& bad : {Run({"--zzz"}), Run({"--test-db"})}) {
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST_F(CommandLineTest, AFlagTheProgramDoesNotListIsUnknown) {
  EXPECT_THAT(Run({"--test-unlisted", "1"}).status().message(),
              HasSubstr("unknown flag --test-unlisted"));
  EXPECT_EQ(absl::GetFlag(FLAGS_test_unlisted), 0);
}

TEST_F(CommandLineTest, HelpAndVersionStopTheParse) {
  EXPECT_EQ(Run({"--test-workers", "1", "-h", "--zzz"})->action,
            ParsedCommandLine::Action::kHelp);
  EXPECT_EQ(Run({"--version"})->action, ParsedCommandLine::Action::kVersion);
}

TEST_F(CommandLineTest, DoubleDashEndsTheFlags) {
  line_.max_positional = 2;
  absl::StatusOr<ParsedCommandLine> p = Run({"--", "--test-json", "x"});
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_THAT(p->positional, ElementsAre("--test-json", "x"));
  EXPECT_FALSE(absl::GetFlag(FLAGS_test_json));
}

TEST_F(CommandLineTest, UsageListsEveryFlagFromItsHelp) {
  const std::string usage = Usage(line_);
  EXPECT_THAT(usage, HasSubstr("usage: prog [flags] [NAME]\n"));
  EXPECT_THAT(usage,
              HasSubstr("  --test-db PATH          SQLite database file\n"));
  EXPECT_THAT(
      usage, HasSubstr("  --test-json             one JSON object per line\n"));
  EXPECT_THAT(usage, HasSubstr("  --version"));
  EXPECT_THAT(usage, ::testing::Not(HasSubstr("unlisted")));
}

TEST(CheckRangeTest, NamesTheFlagAndTheRange) {
  EXPECT_TRUE(CheckRange("workers", 3, 1, 256).ok());
  EXPECT_EQ(CheckRange("max_queued", 0, 1, 10).message(),
            "--max-queued is 0; it must be in [1, 10]");
  EXPECT_EQ(CheckRange("--workers", 300, 1, 256).message(),
            "--workers is 300; it must be in [1, 256]");
}

}  // namespace
}  // namespace evo::base

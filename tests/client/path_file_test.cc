#include "client/cli/path_file.h"

#include <cstdio>
#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::cli {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(PathFileTest, ReadsPointsCommentsAndSeparators) {
  absl::StatusOr<v1::FitnessPath> path = ParsePathText(
      "# a hop\n0 1\n\n1,1.5   # the top\n2\t1\r\n", 2, "hop.txt");
  ASSERT_TRUE(path.ok()) << path.status();
  EXPECT_THAT(path->points(), ElementsAre(0, 1, 1, 1.5, 2, 1));
  EXPECT_EQ(path->times_size(), 0);
}

TEST(PathFileTest, ATimeFirstOnEveryLineSetsThePace) {
  absl::StatusOr<v1::FitnessPath> path =
      ParsePathText("0 0 0 0.5\n250 1 0 0.5\n1000 1 1 0.8\n", 3, "turn.txt");
  ASSERT_TRUE(path.ok()) << path.status();
  EXPECT_THAT(path->times(), ElementsAre(0, 250, 1000));
  EXPECT_THAT(path->points(), ElementsAre(0, 0, 0.5, 1, 0, 0.5, 1, 1, 0.8));
}

TEST(PathFileTest, ErrorsNameTheFileAndLine) {
  EXPECT_THAT(ParsePathText("0 1\n1 x\n", 2, "f").status().message(),
              HasSubstr("f line 2: \"x\" is not a number"));
  EXPECT_THAT(ParsePathText("0 1 2 3 4\n", 3, "f").status().message(),
              HasSubstr("f line 1: 5 numbers; a 3D point is x y z"));
  EXPECT_THAT(ParsePathText("0 1\n# c\n0 1 2\n", 2, "f").status().message(),
              HasSubstr("f line 3: 3 numbers where the lines before have 2"));
  EXPECT_THAT(ParsePathText("# nothing\n\n", 2, "f").status().message(),
              HasSubstr("f: no points"));
  EXPECT_THAT(ReadPathFile("/nonexistent/evo-path", 2).status().message(),
              HasSubstr("cannot read /nonexistent/evo-path"));
}

TEST(PathFileTest, ReadsAFile) {
  const std::string file = ::testing::TempDir() + "/evo_path_file_test.txt";
  std::ofstream(file) << "0 1\n4 1\n";
  absl::StatusOr<v1::FitnessPath> path = ReadPathFile(file, 2);
  ASSERT_TRUE(path.ok()) << path.status();
  EXPECT_THAT(path->points(), ElementsAre(0, 1, 4, 1));
  std::remove(file.c_str());
}

}  // namespace
}  // namespace evo::cli

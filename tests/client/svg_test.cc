#include "client/svg.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace evo::client {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A walking chain: `nodes` nodes in a row along x, 0.2 m apart, moving 0.1 m
// forward per frame and bobbing; y (2D) or z (3D) is up, 3D has a large depth
// (y = 5) that the side view must ignore.
v1::MotionTrace Walker(int dims, int nodes, int frames) {
  v1::MotionTrace motion;
  motion.set_dims(dims);
  motion.set_node_count(nodes);
  motion.set_frame_rate(30);
  for (int n = 0; n + 1 < nodes; ++n) {
    v1::Limb* limb = motion.add_limbs();
    limb->set_from_node(n);
    limb->set_to_node(n + 1);
  }
  for (int f = 0; f < frames; ++f) {
    motion.add_times(f / 30.0);
    for (int p = 0; p <= nodes; ++p) {  // the nodes, then the centre of mass
      const double x = 0.1 * f + 0.2 * p;
      const double up = 0.3 + 0.1 * std::sin(f + p);
      motion.add_positions(x);
      if (dims == 3) motion.add_positions(5.0);
      motion.add_positions(up);
    }
  }
  return motion;
}

// Element names in order of appearance: "svg", "/svg", "line/" (self-closed).
// Fails the test on a malformed tag.
std::vector<std::string> Tags(const std::string& svg) {
  std::vector<std::string> tags;
  size_t i = 0;
  while ((i = svg.find('<', i)) != std::string::npos) {
    const size_t end = svg.find('>', i);
    EXPECT_NE(end, std::string::npos) << "unterminated tag at " << i;
    if (end == std::string::npos) break;
    const std::string tag = svg.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.front() == '?') continue;  // <?xml ...?>
    EXPECT_EQ(std::count(tag.begin(), tag.end(), '"') % 2, 0) << tag;
    const size_t name_end = tag.find_first_of(" /", tag.front() == '/' ? 1 : 0);
    std::string name = tag.substr(0, name_end);
    if (tag.back() == '/') name += "/";
    tags.push_back(name);
  }
  return tags;
}

// True when every element is closed in order.
bool Balanced(const std::string& svg) {
  std::vector<std::string> stack;
  for (const std::string& tag : Tags(svg)) {
    if (tag.back() == '/') continue;
    if (tag.front() != '/') {
      stack.push_back(tag);
      continue;
    }
    if (stack.empty() || stack.back() != tag.substr(1)) return false;
    stack.pop_back();
  }
  return stack.empty();
}

int Count(const std::string& text, const std::string& what) {
  int count = 0;
  for (size_t i = text.find(what); i != std::string::npos;
       i = text.find(what, i + 1)) {
    ++count;
  }
  return count;
}

// The value of the first `attribute="..."` at or after `from`.
std::string Attribute(const std::string& svg, absl::string_view attribute,
                      size_t from = 0) {
  const std::string key = std::string(" ") + std::string(attribute) + "=\"";
  const size_t start = svg.find(key, from);
  if (start == std::string::npos) return "";
  const size_t value = start + key.size();
  return svg.substr(value, svg.find('"', value) - value);
}

std::vector<double> Numbers(absl::string_view text, char separator) {
  std::vector<double> numbers;
  for (absl::string_view part : absl::StrSplit(text, separator)) {
    double v = 0;
    EXPECT_TRUE(absl::SimpleAtod(part, &v)) << part;
    numbers.push_back(v);
  }
  return numbers;
}

TEST(FormatNumberTest, AtMostFourDecimalsAndNoTrailingZeros) {
  EXPECT_EQ(FormatNumber(1.5), "1.5");
  EXPECT_EQ(FormatNumber(3.0), "3");
  EXPECT_EQ(FormatNumber(2.718281828), "2.7183");
  EXPECT_EQ(FormatNumber(-0.25), "-0.25");
  EXPECT_EQ(FormatNumber(-0.00001), "0");
  EXPECT_EQ(FormatNumber(1234.0), "1234");
  EXPECT_EQ(FormatNumber(12.345678, 0), "12");
}

TEST(XmlEscapeTest, EscapesMarkup) {
  EXPECT_EQ(XmlEscape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(XmlEscape("genomes/12"), "genomes/12");
}

TEST(RenderTraceSvgTest, WellFormedWithOneLinePerLimb) {
  const v1::MotionTrace motion = Walker(2, 6, 31);
  absl::StatusOr<std::string> svg = RenderTraceSvg(motion, "genomes/12", 3.0);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_TRUE(Balanced(*svg));
  EXPECT_EQ(svg->rfind("<?xml", 0), 0u);
  EXPECT_EQ(Count(*svg, "<line class=\"limb\""), motion.limbs_size());
  EXPECT_EQ(Count(*svg, "<line "), motion.limbs_size() + 1);  // and the ground
  EXPECT_EQ(Count(*svg, "<circle class=\"head\""), 1);
  EXPECT_THAT(*svg, HasSubstr("stroke-linecap=\"round\""));
}

TEST(RenderTraceSvgTest, OneAnimateValuePerFrame) {
  const v1::MotionTrace motion = Walker(2, 4, 31);
  const std::string svg = *RenderTraceSvg(motion, "genomes/1", 0);
  // x1, y1, x2, y2 of each limb, cx and cy of the head, and the camera (the
  // 3 m walk is wider than the view); the clock's are discrete.
  EXPECT_EQ(Count(svg, "<animate "), 4 * motion.limbs_size() + 2 + 1 + 11);
  int linear = 0;
  for (size_t at = svg.find("<animate "); at != std::string::npos;
       at = svg.find("<animate ", at + 1)) {
    EXPECT_EQ(Attribute(svg, "dur", at), "1s");  // frames 0 .. 30 at 30/s
    EXPECT_EQ(Attribute(svg, "repeatCount", at), "indefinite");
    if (Attribute(svg, "calcMode", at) != "linear") continue;
    ++linear;
    const std::vector<std::string> values =
        absl::StrSplit(Attribute(svg, "values", at), ';');
    EXPECT_EQ(values.size(), 31u);
  }
  EXPECT_EQ(linear, 4 * motion.limbs_size() + 3);
}

// The scene's windows, one per frame: the camera's, or the fixed viewBox.
std::vector<std::vector<double>> Windows(const std::string& svg, int frames) {
  const size_t scene = svg.find("<svg class=\"scene\"");
  const size_t camera = svg.find("<animate attributeName=\"viewBox\"", scene);
  std::vector<std::vector<double>> windows;
  if (camera == std::string::npos) {
    windows.assign(frames, Numbers(Attribute(svg, "viewBox", scene), ' '));
    return windows;
  }
  for (absl::string_view w : absl::StrSplit(Attribute(svg, "values", camera), ';'))
    windows.push_back(Numbers(w, ' '));
  return windows;
}

// Every node of every frame is inside that frame's window, and so is the
// ground (y = 0).
void ExpectEveryFrameInView(const std::string& svg,
                            const v1::MotionTrace& motion) {
  const std::vector<std::vector<double>> windows =
      Windows(svg, motion.times_size());
  ASSERT_EQ(windows.size(), static_cast<size_t>(motion.times_size()));
  for (int f = 0; f < motion.times_size(); ++f) {
    const std::vector<double>& box = windows[static_cast<size_t>(f)];
    ASSERT_EQ(box.size(), 4u);
    for (int n = 0; n < motion.node_count(); ++n) {
      const int base = (f * (motion.node_count() + 1) + n) * 2;
      const double x = motion.positions(base), y = -motion.positions(base + 1);
      EXPECT_GE(x, box[0]) << "frame " << f;
      EXPECT_LE(x, box[0] + box[2]) << "frame " << f;
      EXPECT_GE(y, box[1]);
      EXPECT_LE(y, box[1] + box[3]);
    }
    EXPECT_LE(box[1], 0);
    EXPECT_GE(box[1] + box[3], 0);
  }
}

TEST(RenderTraceSvgTest, TheViewFollowsALongWalk) {
  const v1::MotionTrace motion = Walker(2, 6, 90);  // 9 m of walking
  const std::string svg = *RenderTraceSvg(motion, "genomes/3", 9.0);
  EXPECT_EQ(Count(svg, "<animate attributeName=\"viewBox\""), 1);
  ExpectEveryFrameInView(svg, motion);
  EXPECT_LT(Windows(svg, 90)[0][2], 4.0);  // a window, not the whole 9 m
}

TEST(RenderTraceSvgTest, AShortWalkIsShownWhole) {
  const v1::MotionTrace motion = Walker(2, 3, 4);  // 0.3 m
  const std::string svg = *RenderTraceSvg(motion, "genomes/3", 0.3);
  EXPECT_EQ(Count(svg, "<animate attributeName=\"viewBox\""), 0);
  ExpectEveryFrameInView(svg, motion);
}

// The scene is 320 px tall and spans the figure's height over the run plus
// the margins, so a figure 0.6 m tall (a walker standing) is over 200 px.
TEST(RenderTraceSvgTest, TheFigureIsDrawnLarge) {
  v1::MotionTrace motion = Walker(2, 2, 10);
  for (int f = 0; f < 10; ++f) {  // node 1 at 0.6 m
    motion.set_positions(f * 6 + 3, 0.6);
    motion.set_positions(f * 6 + 1, 0.0);
  }
  const std::string svg = *RenderTraceSvg(motion, "genomes/3", 0);
  const size_t scene = svg.find("<svg class=\"scene\"");
  const double height_px = Numbers(Attribute(svg, "height", scene), ' ')[0];
  const double height_m = Windows(svg, 10)[0][3];
  EXPECT_GE(0.6 * height_px / height_m, 200.0);
}

TEST(RenderTraceSvgTest, MetreLabelsAndAClock) {
  const v1::MotionTrace motion = Walker(2, 4, 31);  // 1 s, x from 0 to 3.6
  const std::string svg = *RenderTraceSvg(motion, "genomes/1", 0);
  EXPECT_THAT(svg, HasSubstr(">1 m</text>"));
  EXPECT_THAT(svg, HasSubstr(">3 m</text>"));
  // One text per 0.1 s, shown only in its own tenth of the animation.
  EXPECT_EQ(Count(svg, ">t = "), 11);
  EXPECT_THAT(svg, HasSubstr(">t = 0 s<animate attributeName=\"display\""));
  EXPECT_THAT(svg, HasSubstr(">t = 0.5 s<"));
  EXPECT_THAT(svg, HasSubstr("values=\"none;inline;none\" keyTimes=\"0;0.5;0.6\""));
  EXPECT_THAT(svg, HasSubstr(">t = 1 s<"));
}

// 3D: the oblique view (x + 0.4 y across, z + 0.25 y up) over a band of
// ground with its metre lines.
TEST(RenderTraceSvgTest, ThreeDimensionsUseAnObliqueViewOverTheGround) {
  const v1::MotionTrace motion = Walker(3, 5, 20);
  const std::string svg = *RenderTraceSvg(motion, "genomes/4", 1.0);
  EXPECT_TRUE(Balanced(svg));
  EXPECT_THAT(svg, HasSubstr("<path class=\"ground\" d=\"M"));
  EXPECT_THAT(svg, HasSubstr("fill=\"#f2f2ee\""));
  // Node 0 at frame 0: (0, 5, 0.3) is drawn at (2, -1.55).
  const size_t head = svg.find("<circle class=\"head\"");
  EXPECT_EQ(Attribute(svg, "cx", head), "2");
  EXPECT_EQ(Attribute(svg, "cy", head), "-1.55");
}

TEST(RenderTraceSvgTest, TitleAndCaptionNameTheGenomeAndDisplacement) {
  const std::string svg =
      *RenderTraceSvg(Walker(2, 3, 10), "genomes/12", 1.23456);
  EXPECT_THAT(svg,
              HasSubstr("<title>genomes/12  displacement 1.2346 m</title>"));
  EXPECT_THAT(svg, HasSubstr(">genomes/12  displacement 1.2346 m</text>"));
}

TEST(RenderTraceSvgTest, Deterministic) {
  const v1::MotionTrace motion = Walker(2, 6, 60);
  EXPECT_EQ(*RenderTraceSvg(motion, "g", 1), *RenderTraceSvg(motion, "g", 1));
}

TEST(RenderTraceSvgTest, OneFrameIsStatic) {
  const std::string svg = *RenderTraceSvg(Walker(2, 3, 1), "genomes/5", 0);
  EXPECT_TRUE(Balanced(svg));
  EXPECT_EQ(Count(svg, "<animate"), 0);
  EXPECT_THAT(svg, HasSubstr(">t = 0 s</text>"));
  EXPECT_EQ(Count(svg, "<line class=\"limb\""), 2);
}

TEST(RenderTraceSvgTest, RejectsMalformedTraces) {
  v1::MotionTrace motion = Walker(2, 3, 5);
  motion.add_positions(1.0);
  EXPECT_EQ(RenderTraceSvg(motion, "g", 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  motion = Walker(2, 3, 5);
  motion.mutable_limbs(0)->set_to_node(3);
  EXPECT_EQ(RenderTraceSvg(motion, "g", 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  motion = Walker(2, 3, 5);
  motion.set_dims(4);
  EXPECT_FALSE(RenderTraceSvg(motion, "g", 0).ok());
  motion = Walker(2, 3, 5);
  motion.set_positions(2, std::nan(""));
  EXPECT_FALSE(RenderTraceSvg(motion, "g", 0).ok());
  EXPECT_FALSE(RenderTraceSvg(Walker(2, 3, 0), "g", 0).ok());
}

std::vector<GridFigure> Figures(int count) {
  std::vector<GridFigure> figures;
  for (int i = 0; i < count; ++i) {
    figures.push_back({Walker(i % 2 == 0 ? 2 : 3, 3 + i % 4, 20 + i),
                       "genomes/" + std::to_string(100 + i), 10.0 - i});
  }
  return figures;
}

TEST(RenderGridTest, TwelveCellsEachWithItsOwnAnimationAndLabel) {
  const std::vector<GridFigure> figures = Figures(12);
  absl::StatusOr<std::string> svg = RenderGrid(figures, "populations/7 <best>");
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_TRUE(Balanced(*svg));
  EXPECT_EQ(Count(*svg, "<g class=\"cell\">"), 12);
  EXPECT_EQ(Count(*svg, "<svg "), 13);  // the picture and one per cell
  EXPECT_EQ(Count(*svg, "<svg class=\"scene\""), 12);
  int limbs = 0, animates = 0;
  for (const GridFigure& figure : figures) {
    limbs += figure.motion.limbs_size();
    animates += 4 * figure.motion.limbs_size() + 2;
    EXPECT_THAT(*svg, HasSubstr(">" + figure.genome + "  fitness " +
                                FormatNumber(figure.fitness) + "</text>"));
  }
  EXPECT_EQ(Count(*svg, "<line class=\"limb\""), limbs);
  EXPECT_EQ(Count(*svg, "<animate ") -
                Count(*svg, "<animate attributeName=\"viewBox\""),
            animates);
  EXPECT_THAT(*svg, HasSubstr("<title>populations/7 &lt;best&gt;</title>"));
  // 4 columns of 280 px, 3 rows.
  EXPECT_EQ(Attribute(*svg, "width"), "1120");
}

TEST(RenderGridTest, EachCellHasItsOwnDurationAndValues) {
  const std::vector<GridFigure> figures = Figures(3);
  const std::string svg = *RenderGrid(figures, "t");
  size_t cell = 0;
  for (const GridFigure& figure : figures) {
    cell = svg.find("<g class=\"cell\">", cell + 1);
    ASSERT_NE(cell, std::string::npos);
    const size_t animate = svg.find("<animate ", cell);
    EXPECT_EQ(Numbers(Attribute(svg, "values", animate), ';').size(),
              static_cast<size_t>(figure.motion.times_size()));
  }
  EXPECT_EQ(Attribute(svg, "width"), "840");  // 3 columns for 3 figures
}

TEST(RenderGridTest, LongWalksGetACameraThatFollowsTheFigure) {
  // 0.1 m a frame for 200 frames: 20 m, far wider than the 3-node figure.
  const std::vector<GridFigure> figures = {{Walker(2, 3, 200), "genomes/1", 20},
                                           {Walker(2, 3, 5), "genomes/2", 1}};
  const std::string svg = *RenderGrid(figures, "t");
  EXPECT_TRUE(Balanced(svg));
  ASSERT_EQ(Count(svg, "<animate attributeName=\"viewBox\""), 1);  // only 1
  const size_t camera = svg.find("<animate attributeName=\"viewBox\"");
  const std::vector<std::string> windows =
      absl::StrSplit(Attribute(svg, "values", camera), ';');
  ASSERT_EQ(windows.size(), 200u);
  const v1::MotionTrace& motion = figures[0].motion;
  for (int f = 0; f < 200; ++f) {
    const std::vector<double> box = Numbers(windows[f], ' ');
    ASSERT_EQ(box.size(), 4u);
    EXPECT_LT(box[2], 5.0);  // a window, not the whole 20 m
    for (int n = 0; n < motion.node_count(); ++n) {
      const int base = (f * (motion.node_count() + 1) + n) * 2;
      EXPECT_GE(motion.positions(base), box[0]);
      EXPECT_LE(motion.positions(base), box[0] + box[2]);
      EXPECT_GE(-motion.positions(base + 1), box[1]);
      EXPECT_LE(-motion.positions(base + 1), box[1] + box[3]);
    }
  }
}

TEST(RenderGridTest, RejectsNoneTooManyAndBadFigures) {
  EXPECT_FALSE(RenderGrid({}, "t").ok());
  EXPECT_FALSE(RenderGrid(Figures(13), "t").ok());
  std::vector<GridFigure> figures = Figures(2);
  figures[1].motion.set_node_count(0);
  absl::StatusOr<std::string> svg = RenderGrid(figures, "t");
  EXPECT_EQ(svg.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(svg.status().message()), HasSubstr("genomes/101"));
}

std::vector<v1::GenerationStats> Stats(int count) {
  std::vector<v1::GenerationStats> stats;
  for (int g = 0; g < count; ++g) {
    v1::GenerationStats s;
    s.set_generation(g);
    s.set_members(10);
    s.set_evaluated(10);
    s.set_best_fitness(1.0 + g);
    s.set_q3_fitness(0.8 + g);
    s.set_median_fitness(0.5 + g);
    s.set_mean_fitness(0.4 + g);
    s.set_q1_fitness(0.2 + g);
    s.set_worst_fitness(0.1 * g);
    stats.push_back(s);
  }
  return stats;
}

TEST(RenderFitnessChartTest, BestMedianMeanAndTheQuartileBand) {
  const std::string svg = *RenderFitnessChart(Stats(11), "populations/7");
  EXPECT_TRUE(Balanced(svg));
  EXPECT_THAT(svg, HasSubstr("<title>populations/7</title>"));
  for (const char* series : {"best", "median", "mean"}) {
    const size_t at = svg.find(absl::StrCat("<path class=\"", series, "\""));
    ASSERT_NE(at, std::string::npos) << series;
    const std::string d = Attribute(svg, "d", at);
    EXPECT_EQ(Count(d, "M"), 1) << series;
    EXPECT_EQ(Count(d, "L"), 10) << series;
  }
  EXPECT_THAT(svg, HasSubstr("<path class=\"quartiles\""));
  EXPECT_THAT(svg, HasSubstr(">generation</text>"));
  EXPECT_THAT(svg, HasSubstr(">fitness</text>"));
  EXPECT_THAT(svg, HasSubstr(">10</text>"));  // the last generation's tick
  EXPECT_EQ(*RenderFitnessChart(Stats(11), "t"), *RenderFitnessChart(Stats(11), "t"));
}

TEST(RenderFitnessChartTest, AGenerationWithoutResultsLeavesAGap) {
  std::vector<v1::GenerationStats> stats = Stats(6);
  stats[3].set_evaluated(0);
  const std::string svg = *RenderFitnessChart(stats, "t");
  const std::string best =
      Attribute(svg, "d", svg.find("<path class=\"best\""));
  EXPECT_EQ(Count(best, "M"), 2);  // generations 0-2, then 4-5
  EXPECT_EQ(Count(best, "L"), 3);
}

TEST(RenderFitnessChartTest, RejectsNothingAndNonFiniteFigures) {
  EXPECT_FALSE(RenderFitnessChart({}, "t").ok());
  std::vector<v1::GenerationStats> stats = Stats(3);
  stats[1].set_mean_fitness(std::nan(""));
  EXPECT_EQ(RenderFitnessChart(stats, "t").status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace evo::client

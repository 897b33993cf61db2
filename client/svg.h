// Motion traces as animated SVG: one figure (RenderTraceSvg), or a grid of up
// to 12 figures (RenderGrid, for `evo population show --svg`). The files open
// in any browser; the animation is SMIL, so no script is needed.
//
// Drawing: the ground (y = 0) as a grey line with a tick and a label ("2 m")
// every metre, each limb as a round-capped line, the head (node 0) as a
// small circle. Each limb's x1/y1/x2/y2 and the head's cx/cy get an
// <animate> with one value per frame (calcMode linear, implicit evenly spaced
// keyTimes, dur the trace's length: last time minus first, repeatCount
// indefinite).
//
// Coordinates: a picture is sized in pixels and each scene is a nested <svg>
// whose user units are metres. 2D traces: x to the right, y up (flipped,
// since SVG's y points down). 3D traces: an oblique view, (x, y, z) drawn at
// x + 0.4 y across and z + 0.25 y up, so that depth recedes up and to the
// right, over a band of ground (z = 0) spanning the motion's depths with a
// line across it every metre.
//
// RenderTraceSvg draws the figure large: the scene is 320 pixels tall for
// the figure's height over the run plus margins (a 0.6 m walker is over 200
// pixels), and the view, 800 pixels wide (wider for a wide figure, up to
// 1200), follows the centre of mass with an animated viewBox when the walk
// goes beyond it. A clock under the scene shows the time ("t = 3.2 s", every
// 0.1 s; every 0.5 s or 1 s for runs over 20 s or 60 s). Stroke widths, the
// head's radius and label sizes are fixed in pixels as drawn.
//
// The output is deterministic (the same trace gives the same bytes) and
// numbers have at most 4 decimals (0.1 mm), which keeps files small: a 10 s,
// 30 frames/s walker2d trace is about 80 KB.
#ifndef EVO_CLIENT_SVG_H_
#define EVO_CLIENT_SVG_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "evo/v1/evo.pb.h"

namespace evo::client {

// The most figures RenderGrid draws: 4 columns by 3 rows.
inline constexpr int kGridColumns = 4;
inline constexpr int kGridMaxFigures = 12;

// OK when `motion` can be drawn: dims 2 or 3, at least one node and one
// frame, (node_count + 1) * dims finite coordinates per frame, limbs between
// existing nodes. INVALID_ARGUMENT otherwise.
absl::Status ValidateMotion(const v1::MotionTrace& motion);

// One figure. `genome` names it (e.g. "genomes/12", or any text such as
// "walker2d (not stored)"); the title and the caption below the ground show it
// and `displacement` (metres).
absl::StatusOr<std::string> RenderTraceSvg(const v1::MotionTrace& motion,
                                           absl::string_view genome,
                                           double displacement);

struct GridFigure {
  v1::MotionTrace motion;
  std::string genome;  // label, e.g. "genomes/12"
  double fitness = 0;
};

// Up to kGridMaxFigures figures, left to right and top to bottom, kGridColumns
// to a row (fewer columns and rows when there are fewer figures). Each figure
// has its own cell (a nested <svg>), animation and label (genome name and
// fitness). A cell shows the whole motion when it is less than twice as wide
// as the figure needs; a longer walk would shrink the figure to a speck, so
// there the cell's viewBox is animated too: a window sized for the figure
// follows its centre of mass (the ground's metre ticks show the progress).
// `title` heads the picture. INVALID_ARGUMENT for no figures, too many, or a
// figure that fails ValidateMotion.
absl::StatusOr<std::string> RenderGrid(absl::Span<const GridFigure> figures,
                                       absl::string_view title);

// A chart of fitness per generation (`evo population show --chart`): the
// interquartile band (q1 to q3) shaded, and lines for the best, the median
// and the mean, over the generations that have evaluated members (one with
// none leaves a gap); axes with labelled ticks (generations across, fitness
// up), a legend and `title`. 720 by 400 pixels; static. INVALID_ARGUMENT for
// no generations or a non-finite figure.
absl::StatusOr<std::string> RenderFitnessChart(
    absl::Span<const v1::GenerationStats> generations, absl::string_view title);

// `value` with at most `decimals` decimals and no trailing zeros ("1.5",
// "-0.25", "3"; never "-0"). Exposed for tests.
std::string FormatNumber(double value, int decimals = 4);

// `text` with &, <, >, " and ' escaped for XML text and attribute values.
std::string XmlEscape(absl::string_view text);

}  // namespace evo::client

#endif  // EVO_CLIENT_SVG_H_

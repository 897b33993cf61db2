#include "client/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"

namespace evo::client {
namespace {

constexpr double kMarginMetres = 0.15;  // around the motion
// Drawing sizes in pixels as shown, whatever the scene's scale: a long walk
// fitted into view keeps visible limbs.
constexpr double kLimbPixels = 3.5;
constexpr double kHeadPixels = 5;  // radius
constexpr double kGroundPixels = 1.5;
constexpr double kTickPixels = 5;
constexpr char kLimbColour[] = "#1f4e79";
constexpr char kHeadColour[] = "#c0392b";
constexpr char kGroundColour[] = "#888888";
// Single figure: pixels per metre, reduced to fit the maximum size.
constexpr double kPixelsPerMetre = 150;
constexpr double kMinWidthPixels = 320;  // room for the caption
constexpr double kMaxWidthPixels = 1200;
constexpr double kMaxHeightPixels = 800;
constexpr double kCaptionPixels = 28;  // the band under the scene
// Grid, in pixels.
constexpr int kCellWidth = 280;
constexpr int kCellHeight = 180;
constexpr int kLabelHeight = 24;
constexpr int kTitleHeight = 32;

// A rectangle in SVG coordinates (metres, y down).
struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
};

// The nodes' positions in SVG coordinates, frame-major: [frame * nodes + node].
struct Projected {
  int frames = 0;
  int nodes = 0;
  std::vector<double> x, y;
  std::vector<double> com_x;  // the centre of mass's x, per frame
  double X(int frame, int node) const { return x[frame * nodes + node]; }
  double Y(int frame, int node) const { return y[frame * nodes + node]; }
};

// A view that follows the figure: a window just big enough for the figure
// (at the drawing's aspect ratio), its x following the centre of mass.
struct Camera {
  double width = 0, height = 0, y0 = 0;
  std::vector<double> x0;  // per frame
};

// Everything one scene (a figure and its ground) needs.
struct Scene {
  Projected points;
  Box box;                       // the whole motion
  std::optional<Camera> camera;  // set: the view follows the figure
  std::string dur;               // "10s"
  double pixels_per_metre = 1;   // as drawn
  // A size in pixels as a length in the scene's metres.
  std::string Pixels(double pixels) const {
    return FormatNumber(pixels / pixels_per_metre);
  }
};

Projected Project(const v1::MotionTrace& motion) {
  Projected p;
  p.frames = motion.times_size();
  p.nodes = motion.node_count();
  const int dims = motion.dims();
  const int points = motion.node_count() + 1;  // the nodes, then the COM
  const int up = dims == 2 ? 1 : 2;            // 3D: z is up (side view)
  p.x.reserve(static_cast<size_t>(p.frames) * p.nodes);
  p.y.reserve(p.x.capacity());
  for (int f = 0; f < p.frames; ++f) {
    for (int n = 0; n < p.nodes; ++n) {
      const int64_t base = (static_cast<int64_t>(f) * points + n) * dims;
      p.x.push_back(motion.positions(static_cast<int>(base)));
      p.y.push_back(-motion.positions(static_cast<int>(base + up)));
    }
    const int64_t com = (static_cast<int64_t>(f) * points + p.nodes) * dims;
    p.com_x.push_back(motion.positions(static_cast<int>(com)));
  }
  return p;
}

// The nodes over all frames, and the ground (y = 0), plus the margin.
Box Bounds(const Projected& p) {
  Box box{p.x[0], 0, p.x[0], 0};
  for (size_t i = 0; i < p.x.size(); ++i) {
    box.x0 = std::min(box.x0, p.x[i]);
    box.x1 = std::max(box.x1, p.x[i]);
    box.y0 = std::min(box.y0, p.y[i]);
    box.y1 = std::max(box.y1, p.y[i]);
  }
  box.x0 -= kMarginMetres;
  box.y0 -= kMarginMetres;
  box.x1 += kMarginMetres;
  box.y1 += kMarginMetres;
  return box;
}

// The animation's length: the trace's time span (frames are evenly spaced, so
// implicit keyTimes put every frame at its time).
double DurationSeconds(const v1::MotionTrace& motion) {
  const double span = motion.times(motion.times_size() - 1) - motion.times(0);
  if (span > 0) return span;
  if (motion.frame_rate() > 0) return motion.times_size() / motion.frame_rate();
  return 1;
}

// The camera for a scene drawn `width` by `height` pixels, unless the whole
// motion is less than twice as wide as the camera's window (then showing it
// all is about as good).
std::optional<Camera> FollowCamera(const Projected& p, const Box& box,
                                   double width, double height) {
  if (p.frames < 2) return std::nullopt;
  double half = 0;  // the figure's widest reach from its centre of mass
  for (int f = 0; f < p.frames; ++f) {
    for (int n = 0; n < p.nodes; ++n) {
      half = std::max(half, std::abs(p.X(f, n) - p.com_x[f]));
    }
  }
  Camera camera;
  camera.width = 2 * (half + kMarginMetres);
  camera.height = box.height();
  camera.width = std::max(camera.width, camera.height * width / height);
  camera.height = std::max(camera.height, camera.width * height / width);
  if (box.width() < 2 * camera.width) return std::nullopt;
  camera.y0 = box.y1 - camera.height;  // the ground stays at the bottom
  for (int f = 0; f < p.frames; ++f) {
    camera.x0.push_back(p.com_x[f] - camera.width / 2);
  }
  return camera;
}

// The scene of `motion`, to be drawn at most `width` by `height` pixels and
// at most `max_pixels_per_metre`; with `follow`, through a FollowCamera.
Scene MakeScene(const v1::MotionTrace& motion, double width, double height,
                double max_pixels_per_metre, bool follow) {
  Scene scene;
  scene.points = Project(motion);
  scene.box = Bounds(scene.points);
  scene.dur = absl::StrCat(FormatNumber(DurationSeconds(motion)), "s");
  if (follow)
    scene.camera = FollowCamera(scene.points, scene.box, width, height);
  const double view_width =
      scene.camera ? scene.camera->width : scene.box.width();
  const double view_height =
      scene.camera ? scene.camera->height : scene.box.height();
  scene.pixels_per_metre = std::min(
      {max_pixels_per_metre, width / view_width, height / view_height});
  return scene;
}

std::string CameraBox(const Camera& camera, int frame) {
  return absl::StrCat(FormatNumber(camera.x0[frame]), " ",
                      FormatNumber(camera.y0), " ", FormatNumber(camera.width),
                      " ", FormatNumber(camera.height));
}

// The camera's viewBox over the frames.
void AppendCameraAnimation(const Scene& scene, std::string* out) {
  absl::StrAppend(
      out, "<animate attributeName=\"viewBox\" dur=\"", scene.dur,
      "\" calcMode=\"linear\" repeatCount=\"indefinite\" values=\"");
  for (int f = 0; f < scene.points.frames; ++f) {
    if (f > 0) out->push_back(';');
    out->append(CameraBox(*scene.camera, f));
  }
  out->append("\"/>\n");
}

std::string ViewBox(const Box& box) {
  return absl::StrCat(FormatNumber(box.x0), " ", FormatNumber(box.y0), " ",
                      FormatNumber(box.width()), " ",
                      FormatNumber(box.height()));
}

// <animate> of `attribute` through one node's x (or y) in every frame.
void AppendAnimate(const Scene& scene, absl::string_view attribute, int node,
                   bool x, std::string* out) {
  absl::StrAppend(
      out, "<animate attributeName=\"", attribute, "\" dur=\"", scene.dur,
      "\" calcMode=\"linear\" repeatCount=\"indefinite\" values=\"");
  for (int f = 0; f < scene.points.frames; ++f) {
    if (f > 0) out->push_back(';');
    const double v = x ? scene.points.X(f, node) : scene.points.Y(f, node);
    out->append(FormatNumber(v));
  }
  out->append("\"/>\n");
}

void AppendBackground(const Box& b, std::string* out) {
  absl::StrAppend(out, "<rect class=\"background\" x=\"", FormatNumber(b.x0),
                  "\" y=\"", FormatNumber(b.y0), "\" width=\"",
                  FormatNumber(b.width()), "\" height=\"",
                  FormatNumber(b.height()), "\" fill=\"#ffffff\"/>\n");
}

void AppendGround(const Scene& scene, std::string* out) {
  Box b = scene.box;  // wide enough for every camera window too
  if (scene.camera) {
    const Camera& c = *scene.camera;
    b.x0 = std::min(b.x0, *std::min_element(c.x0.begin(), c.x0.end()));
    b.x1 =
        std::max(b.x1, *std::max_element(c.x0.begin(), c.x0.end()) + c.width);
  }
  const std::string width = scene.Pixels(kGroundPixels);
  absl::StrAppend(out, "<line class=\"ground\" x1=\"", FormatNumber(b.x0),
                  "\" y1=\"0\" x2=\"", FormatNumber(b.x1),
                  "\" y2=\"0\" stroke=\"", kGroundColour, "\" stroke-width=\"",
                  width, "\"/>\n");
  std::string ticks;
  const std::string tick = scene.Pixels(kTickPixels);
  for (double m = std::ceil(b.x0); m <= b.x1; m += 1) {
    absl::StrAppend(&ticks, "M", FormatNumber(m), " 0v", tick);
  }
  if (!ticks.empty()) {
    absl::StrAppend(out, "<path class=\"ticks\" d=\"", ticks, "\" stroke=\"",
                    kGroundColour, "\" stroke-width=\"", width, "\"/>\n");
  }
}

void AppendFigure(const v1::MotionTrace& motion, const Scene& scene,
                  std::string* out) {
  const Projected& p = scene.points;
  const bool animate = p.frames > 1;
  absl::StrAppend(out, "<g class=\"figure\" stroke=\"", kLimbColour,
                  "\" stroke-width=\"", scene.Pixels(kLimbPixels),
                  "\" stroke-linecap=\"round\" fill=\"none\">\n");
  for (const v1::Limb& limb : motion.limbs()) {
    const int a = limb.from_node(), b = limb.to_node();
    absl::StrAppend(out, "<line class=\"limb\" x1=\"", FormatNumber(p.X(0, a)),
                    "\" y1=\"", FormatNumber(p.Y(0, a)), "\" x2=\"",
                    FormatNumber(p.X(0, b)), "\" y2=\"",
                    FormatNumber(p.Y(0, b)), animate ? "\">\n" : "\"/>\n");
    if (!animate) continue;
    AppendAnimate(scene, "x1", a, true, out);
    AppendAnimate(scene, "y1", a, false, out);
    AppendAnimate(scene, "x2", b, true, out);
    AppendAnimate(scene, "y2", b, false, out);
    out->append("</line>\n");
  }
  out->append("</g>\n");
  absl::StrAppend(out, "<circle class=\"head\" cx=\"", FormatNumber(p.X(0, 0)),
                  "\" cy=\"", FormatNumber(p.Y(0, 0)), "\" r=\"",
                  scene.Pixels(kHeadPixels), "\" fill=\"", kHeadColour,
                  animate ? "\">\n" : "\"/>\n");
  if (!animate) return;
  AppendAnimate(scene, "cx", 0, true, out);
  AppendAnimate(scene, "cy", 0, false, out);
  out->append("</circle>\n");
}

std::string SvgOpen(double width_px, double height_px,
                    absl::string_view view_box) {
  return absl::StrCat(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"",
      FormatNumber(width_px, 0), "\" height=\"", FormatNumber(height_px, 0),
      "\" viewBox=\"", view_box, "\">\n");
}

// The scene in a nested <svg> at (x, y), `width` by `height` pixels, its
// viewBox in metres.
void AppendScene(const v1::MotionTrace& motion, const Scene& scene, double x,
                 double y, double width, double height, std::string* out) {
  absl::StrAppend(
      out, "<svg class=\"scene\" x=\"", FormatNumber(x), "\" y=\"",
      FormatNumber(y), "\" width=\"", FormatNumber(width), "\" height=\"",
      FormatNumber(height), "\" viewBox=\"",
      scene.camera ? CameraBox(*scene.camera, 0) : ViewBox(scene.box),
      "\" preserveAspectRatio=\"xMidYMid meet\">\n");
  if (scene.camera) AppendCameraAnimation(scene, out);
  AppendGround(scene, out);
  AppendFigure(motion, scene, out);
  out->append("</svg>\n");
}

// One grid cell: a border, the scene and the label.
void AppendCell(const GridFigure& figure, double x, double y,
                std::string* out) {
  const Scene scene = MakeScene(figure.motion, kCellWidth, kCellHeight,
                                /*max_pixels_per_metre=*/1e9, /*follow=*/true);
  absl::StrAppend(out, "<g class=\"cell\">\n<rect x=\"", FormatNumber(x),
                  "\" y=\"", FormatNumber(y), "\" width=\"", kCellWidth,
                  "\" height=\"", kCellHeight,
                  "\" fill=\"none\" stroke=\"#dddddd\"/>\n");
  AppendScene(figure.motion, scene, x, y, kCellWidth, kCellHeight, out);
  absl::StrAppend(out, "<text class=\"label\" x=\"", FormatNumber(x + 8),
                  "\" y=\"", FormatNumber(y + kCellHeight + 17),
                  "\" font-family=\"sans-serif\" font-size=\"13\">",
                  XmlEscape(figure.genome), "  fitness ",
                  FormatNumber(figure.fitness), "</text>\n</g>\n");
}

}  // namespace

std::string FormatNumber(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string text(buffer);
  if (text.find('.') != std::string::npos) {
    while (text.back() == '0') text.pop_back();
    if (text.back() == '.') text.pop_back();
  }
  if (text == "-0") text = "0";
  return text;
}

std::string XmlEscape(absl::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out.push_back(c);
    }
  }
  return out;
}

absl::Status ValidateMotion(const v1::MotionTrace& motion) {
  if (motion.dims() != 2 && motion.dims() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("trace dims ", motion.dims(), ", not 2 or 3"));
  }
  if (motion.node_count() < 1) {
    return absl::InvalidArgumentError("trace without nodes");
  }
  if (motion.times_size() < 1) {
    return absl::InvalidArgumentError("trace without frames");
  }
  const int64_t expected = static_cast<int64_t>(motion.times_size()) *
                           (motion.node_count() + 1) * motion.dims();
  if (motion.positions_size() != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("trace of ", motion.times_size(), " frames has ",
                     motion.positions_size(), " coordinates, not ", expected));
  }
  for (const v1::Limb& limb : motion.limbs()) {
    if (limb.from_node() < 0 || limb.from_node() >= motion.node_count() ||
        limb.to_node() < 0 || limb.to_node() >= motion.node_count()) {
      return absl::InvalidArgumentError(
          absl::StrCat("limb ", limb.from_node(), "-", limb.to_node(),
                       " outside nodes 0..", motion.node_count() - 1));
    }
  }
  for (double v : motion.positions()) {
    if (!std::isfinite(v))
      return absl::InvalidArgumentError("non-finite position");
  }
  for (double t : motion.times()) {
    if (!std::isfinite(t)) return absl::InvalidArgumentError("non-finite time");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> RenderTraceSvg(const v1::MotionTrace& motion,
                                           absl::string_view genome,
                                           double displacement) {
  if (absl::Status valid = ValidateMotion(motion); !valid.ok()) return valid;
  const Scene scene =
      MakeScene(motion, kMaxWidthPixels, kMaxHeightPixels, kPixelsPerMetre,
                /*follow=*/false);
  const double scene_width = scene.box.width() * scene.pixels_per_metre;
  const double scene_height = scene.box.height() * scene.pixels_per_metre;
  const double width = std::max(kMinWidthPixels, scene_width);
  const double height = scene_height + kCaptionPixels;
  const std::string label = absl::StrCat(XmlEscape(genome), "  displacement ",
                                         FormatNumber(displacement), " m");
  std::string out = SvgOpen(
      width, height,
      absl::StrCat("0 0 ", FormatNumber(width), " ", FormatNumber(height)));
  absl::StrAppend(&out, "<title>", label, "</title>\n");
  AppendBackground(Box{0, 0, width, height}, &out);
  AppendScene(motion, scene, 0, 0, width, scene_height, &out);
  absl::StrAppend(&out, "<text class=\"caption\" x=\"8\" y=\"",
                  FormatNumber(scene_height + 19),
                  "\" font-family=\"sans-serif\" font-size=\"14\">", label,
                  "</text>\n</svg>\n");
  return out;
}

absl::StatusOr<std::string> RenderGrid(absl::Span<const GridFigure> figures,
                                       absl::string_view title) {
  if (figures.empty()) return absl::InvalidArgumentError("no figures to draw");
  if (figures.size() > static_cast<size_t>(kGridMaxFigures)) {
    return absl::InvalidArgumentError(absl::StrCat(
        figures.size(), " figures; at most ", kGridMaxFigures, " fit"));
  }
  for (const GridFigure& figure : figures) {
    if (absl::Status valid = ValidateMotion(figure.motion); !valid.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(figure.genome, ": ", valid.message()));
    }
  }
  const int n = static_cast<int>(figures.size());
  const int columns = std::min(n, kGridColumns);
  const int rows = (n + kGridColumns - 1) / kGridColumns;
  const double width = columns * kCellWidth;
  const double height = kTitleHeight + rows * (kCellHeight + kLabelHeight);
  std::string out = SvgOpen(
      width, height,
      absl::StrCat("0 0 ", FormatNumber(width), " ", FormatNumber(height)));
  absl::StrAppend(&out, "<title>", XmlEscape(title), "</title>\n");
  AppendBackground(Box{0, 0, width, height}, &out);
  absl::StrAppend(&out,
                  "<text class=\"title\" x=\"8\" y=\"22\" "
                  "font-family=\"sans-serif\" font-size=\"16\">",
                  XmlEscape(title), "</text>\n");
  for (int i = 0; i < n; ++i) {
    AppendCell(figures[i], (i % kGridColumns) * kCellWidth,
               kTitleHeight + (i / kGridColumns) * (kCellHeight + kLabelHeight),
               &out);
  }
  out.append("</svg>\n");
  return out;
}

}  // namespace evo::client

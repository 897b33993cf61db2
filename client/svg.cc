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
// Single figure: the scene is kSceneHeightPixels tall, so that the figure
// (its height over the run plus the margins) is drawn large; the view is
// kViewWidthPixels wide, or up to kMaxWidthPixels for a wide figure, and it
// follows the figure when the walk goes beyond it.
constexpr double kSceneHeightPixels = 320;
constexpr double kViewWidthPixels = 800;
constexpr double kMinWidthPixels = 320;  // room for the caption
constexpr double kMaxWidthPixels = 1200;
constexpr double kCaptionPixels = 28;  // the band under the scene
constexpr double kLabelPixels = 11;    // the metre labels' font size
// 3D: the oblique view. A point (x, y, z) is drawn at x + kObliqueX y
// across and z + kObliqueY y up, so depth recedes up and to the right, and
// the ground (z = 0) is a band with its metre lines.
constexpr double kObliqueX = 0.4;
constexpr double kObliqueY = 0.25;
constexpr double kGroundDepthMargin = 0.3;  // m beyond the nodes' depths
constexpr char kGroundFill[] = "#f2f2ee";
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
  std::vector<double> com_x;  // the centre of mass's x, per frame (drawn)
  // The ground's depth range (world y, 3D only; 0 and 0 in 2D): the band
  // between them is drawn.
  double depth0 = 0, depth1 = 0;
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

// Where the ground point at (x, depth) is drawn: (x + kObliqueX depth,
// -kObliqueY depth) in SVG coordinates.
double GroundX(double x, double depth) { return x + kObliqueX * depth; }
double GroundY(double depth) { return -kObliqueY * depth; }

Projected Project(const v1::MotionTrace& motion) {
  Projected p;
  p.frames = motion.times_size();
  p.nodes = motion.node_count();
  const int dims = motion.dims();
  const int points = motion.node_count() + 1;  // the nodes, then the COM
  p.x.reserve(static_cast<size_t>(p.frames) * p.nodes);
  p.y.reserve(p.x.capacity());
  bool first = true;
  // 2D: (x, y) as (x, -y). 3D: the oblique view of (x, y, z).
  const auto place = [&](int64_t base, std::vector<double>* xs,
                         std::vector<double>* ys) {
    const double x = motion.positions(static_cast<int>(base));
    const double second = motion.positions(static_cast<int>(base + 1));
    if (dims == 2) {
      xs->push_back(x);
      if (ys != nullptr) ys->push_back(-second);
      return;
    }
    const double z = motion.positions(static_cast<int>(base + 2));
    xs->push_back(GroundX(x, second));
    if (ys != nullptr) ys->push_back(GroundY(second) - z);
    if (first || second < p.depth0) p.depth0 = second;
    if (first || second > p.depth1) p.depth1 = second;
    first = false;
  };
  for (int f = 0; f < p.frames; ++f) {
    for (int n = 0; n < p.nodes; ++n) {
      place((static_cast<int64_t>(f) * points + n) * dims, &p.x, &p.y);
    }
    place((static_cast<int64_t>(f) * points + p.nodes) * dims, &p.com_x,
          nullptr);
  }
  if (dims == 3) {
    p.depth0 -= kGroundDepthMargin;
    p.depth1 += kGroundDepthMargin;
  }
  return p;
}

// The nodes over all frames, and the ground (y = 0; in 3D its band), plus
// the margin and room for the metre labels.
Box Bounds(const Projected& p) {
  Box box{p.x[0], GroundY(p.depth1), p.x[0], GroundY(p.depth0)};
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

// The figure's widest horizontal reach from its centre of mass over the run.
double Reach(const Projected& p) {
  double reach = 0;
  for (int f = 0; f < p.frames; ++f) {
    for (int n = 0; n < p.nodes; ++n) {
      reach = std::max(reach, std::abs(p.X(f, n) - p.com_x[f]));
    }
  }
  return reach;
}

// The camera for a scene drawn `width` by `height` pixels, unless the whole
// motion is less than twice as wide as the camera's window (then showing it
// all is about as good).
std::optional<Camera> FollowCamera(const Projected& p, const Box& box,
                                   double width, double height) {
  if (p.frames < 2) return std::nullopt;
  Camera camera;
  camera.width = 2 * (Reach(p) + kMarginMetres);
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

// The single figure's scene: scaled so that the scene is kSceneHeightPixels
// tall, its view kViewWidthPixels wide (wider for a wide figure, up to
// kMaxWidthPixels, the scale shrinking beyond that), following the figure
// when the motion goes beyond the view.
Scene MakeSingleScene(const v1::MotionTrace& motion) {
  Scene scene;
  scene.points = Project(motion);
  scene.box = Bounds(scene.points);
  scene.dur = absl::StrCat(FormatNumber(DurationSeconds(motion)), "s");
  const Projected& p = scene.points;
  const double figure_width = 2 * (Reach(p) + kMarginMetres);
  double ppm = kSceneHeightPixels / scene.box.height();
  if (figure_width * ppm > kMaxWidthPixels) ppm = kMaxWidthPixels / figure_width;
  scene.pixels_per_metre = ppm;
  const double view_width = std::max(figure_width, kViewWidthPixels / ppm);
  if (p.frames < 2 || scene.box.width() <= view_width) return scene;
  Camera camera;
  camera.width = view_width;
  camera.height = scene.box.height();
  camera.y0 = scene.box.y0;
  for (int f = 0; f < p.frames; ++f) {
    camera.x0.push_back(p.com_x[f] - camera.width / 2);
  }
  scene.camera = std::move(camera);
  return scene;
}

// The clock under a single figure: "t = 1.2 s", one text per `step` seconds,
// each shown (display) only during its step of the animation, right-aligned
// at (x, y) in pixels.
void AppendClock(const v1::MotionTrace& motion, const Scene& scene, double x,
                 double y, std::string* out) {
  const double start = motion.times(0);
  const double duration = DurationSeconds(motion);
  absl::StrAppend(out, "<g class=\"clock\" font-family=\"sans-serif\" "
                       "font-size=\"14\" text-anchor=\"end\">\n");
  const std::string text = absl::StrCat("<text x=\"", FormatNumber(x),
                                        "\" y=\"", FormatNumber(y), "\"");
  if (scene.points.frames < 2) {
    absl::StrAppend(out, text, ">t = ", FormatNumber(start, 1),
                    " s</text>\n</g>\n");
    return;
  }
  const double step = duration <= 20 ? 0.1 : duration <= 60 ? 0.5 : 1.0;
  const int count = static_cast<int>(std::floor(duration / step + 1e-9)) + 1;
  for (int i = 0; i < count; ++i) {
    const double from = i * step / duration;
    const double to = std::min(1.0, (i + 1) * step / duration);
    std::string values, times;
    if (i == 0) {
      values = "inline;none";
      times = absl::StrCat("0;", FormatNumber(to, 6));
    } else if (to >= 1.0) {
      values = "none;inline";
      times = absl::StrCat("0;", FormatNumber(from, 6));
    } else {
      values = "none;inline;none";
      times = absl::StrCat("0;", FormatNumber(from, 6), ";", FormatNumber(to, 6));
    }
    absl::StrAppend(out, text, " display=\"",
                    i == 0 ? "inline" : "none", "\">t = ",
                    FormatNumber(start + i * step, step < 1 ? 1 : 0),
                    " s<animate attributeName=\"display\" dur=\"", scene.dur,
                    "\" calcMode=\"discrete\" repeatCount=\"indefinite\" "
                    "values=\"", values, "\" keyTimes=\"", times,
                    "\"/></text>\n");
  }
  out->append("</g>\n");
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

// The ground: in 2D the line y = 0 with a tick and a label every metre; in 3D
// the band of ground under the motion's depths, with a line across it and a
// label at its front edge every metre.
void AppendGround(const Scene& scene, std::string* out) {
  Box b = scene.box;  // wide enough for every camera window too
  if (scene.camera) {
    const Camera& c = *scene.camera;
    b.x0 = std::min(b.x0, *std::min_element(c.x0.begin(), c.x0.end()));
    b.x1 =
        std::max(b.x1, *std::max_element(c.x0.begin(), c.x0.end()) + c.width);
  }
  const double d0 = scene.points.depth0, d1 = scene.points.depth1;
  const bool band = d1 > d0;
  const std::string width = scene.Pixels(kGroundPixels);
  if (band) {
    // x0 and x1 are drawn positions; the band's corners are at world x such
    // that the front edge spans them.
    const double x0 = b.x0 - kObliqueX * d0, x1 = b.x1 - kObliqueX * d0;
    absl::StrAppend(
        out, "<path class=\"ground\" d=\"M", FormatNumber(GroundX(x0, d0)), " ",
        FormatNumber(GroundY(d0)), "L", FormatNumber(GroundX(x1, d0)), " ",
        FormatNumber(GroundY(d0)), "L", FormatNumber(GroundX(x1, d1)), " ",
        FormatNumber(GroundY(d1)), "L", FormatNumber(GroundX(x0, d1)), " ",
        FormatNumber(GroundY(d1)), "Z\" fill=\"", kGroundFill, "\" stroke=\"",
        kGroundColour, "\" stroke-width=\"", width, "\"/>\n");
    b.x0 = x0;
    b.x1 = x1;
  } else {
    absl::StrAppend(out, "<line class=\"ground\" x1=\"", FormatNumber(b.x0),
                    "\" y1=\"0\" x2=\"", FormatNumber(b.x1),
                    "\" y2=\"0\" stroke=\"", kGroundColour,
                    "\" stroke-width=\"", width, "\"/>\n");
  }
  std::string ticks, labels;
  const std::string tick = scene.Pixels(kTickPixels);
  const double below = (kTickPixels + kLabelPixels + 2) / scene.pixels_per_metre;
  for (double m = std::ceil(b.x0); m <= b.x1; m += 1) {
    if (band) {
      absl::StrAppend(&ticks, "M", FormatNumber(GroundX(m, d0)), " ",
                      FormatNumber(GroundY(d0)), "L",
                      FormatNumber(GroundX(m, d1)), " ",
                      FormatNumber(GroundY(d1)));
    } else {
      absl::StrAppend(&ticks, "M", FormatNumber(m), " 0v", tick);
    }
    absl::StrAppend(&labels, "<text x=\"", FormatNumber(GroundX(m, d0)),
                    "\" y=\"", FormatNumber(GroundY(d0) + below), "\">",
                    FormatNumber(m), " m</text>");
  }
  if (ticks.empty()) return;
  absl::StrAppend(out, "<path class=\"ticks\" d=\"", ticks, "\" stroke=\"",
                  kGroundColour, "\" stroke-width=\"", width, "\"/>\n");
  absl::StrAppend(out,
                  "<g class=\"metres\" font-family=\"sans-serif\" "
                  "font-size=\"",
                  scene.Pixels(kLabelPixels), "\" fill=\"#666666\" "
                  "text-anchor=\"middle\">",
                  labels, "</g>\n");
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

// A picture of `width` by `height` pixels with a white background and
// `title` as its <title> and its heading (font `title_size` pixels).
std::string TitledPicture(double width, double height, absl::string_view title,
                          int title_size) {
  std::string out = SvgOpen(
      width, height,
      absl::StrCat("0 0 ", FormatNumber(width), " ", FormatNumber(height)));
  absl::StrAppend(&out, "<title>", XmlEscape(title), "</title>\n");
  AppendBackground(Box{0, 0, width, height}, &out);
  absl::StrAppend(&out,
                  "<text class=\"title\" x=\"8\" y=\"22\" "
                  "font-family=\"sans-serif\" font-size=\"",
                  title_size, "\">", XmlEscape(title), "</text>\n");
  return out;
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
  const Scene scene = MakeSingleScene(motion);
  const double view_width =
      scene.camera ? scene.camera->width : scene.box.width();
  const double scene_width = view_width * scene.pixels_per_metre;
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
                  "</text>\n");
  AppendClock(motion, scene, width - 8, scene_height + 19, &out);
  out.append("</svg>\n");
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
  std::string out = TitledPicture(width, height, title, 16);
  for (int i = 0; i < n; ++i) {
    AppendCell(figures[i], (i % kGridColumns) * kCellWidth,
               kTitleHeight + (i / kGridColumns) * (kCellHeight + kLabelHeight),
               &out);
  }
  out.append("</svg>\n");
  return out;
}

namespace {

// The chart's layout, in pixels.
constexpr double kChartWidth = 720, kChartHeight = 400;
constexpr double kPlotLeft = 64, kPlotRight = 700, kPlotTop = 48,
                 kPlotBottom = 352;

// A "nice" step (1, 2 or 5 times a power of ten) giving about `count` ticks
// over `span`.
double NiceStep(double span, int count) {
  if (!(span > 0)) return 1;
  const double raw = span / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * power >= raw) return m * power;
  }
  return 10 * power;
}

// Plot coordinates of generation g and fitness f.
struct ChartAxes {
  double g0, g1, f0, f1;
  double X(double g) const {
    return kPlotLeft + (g - g0) / (g1 - g0) * (kPlotRight - kPlotLeft);
  }
  double Y(double f) const {
    return kPlotBottom - (f - f0) / (f1 - f0) * (kPlotBottom - kPlotTop);
  }
};

// The path through `value` of every generation with evaluated members, a
// new subpath after a gap.
std::string SeriesPath(absl::Span<const v1::GenerationStats> generations,
                       const ChartAxes& axes,
                       double (v1::GenerationStats::*value)() const) {
  std::string d;
  bool pen_down = false;
  for (const v1::GenerationStats& g : generations) {
    if (g.evaluated() - g.failed() <= 0) {
      pen_down = false;
      continue;
    }
    absl::StrAppend(&d, pen_down ? "L" : "M",
                    FormatNumber(axes.X(static_cast<double>(g.generation())), 2),
                    " ", FormatNumber(axes.Y((g.*value)()), 2));
    pen_down = true;
  }
  return d;
}

void AppendChartAxes(const ChartAxes& axes, std::string* out) {
  absl::StrAppend(out, "<g class=\"axes\" stroke=\"#888888\" fill=\"none\">"
                       "<path d=\"M", kPlotLeft, " ", kPlotTop, "V", kPlotBottom,
                  "H", kPlotRight, "\"/></g>\n");
  std::string ticks, labels;
  const double gstep = std::max(1.0, NiceStep(axes.g1 - axes.g0, 8));
  for (double g = std::ceil(axes.g0 / gstep) * gstep; g <= axes.g1 + 1e-9;
       g += gstep) {
    absl::StrAppend(&ticks, "M", FormatNumber(axes.X(g), 2), " ", kPlotBottom,
                    "v5");
    absl::StrAppend(&labels, "<text x=\"", FormatNumber(axes.X(g), 2),
                    "\" y=\"", kPlotBottom + 18, "\" text-anchor=\"middle\">",
                    FormatNumber(g), "</text>");
  }
  const double fstep = NiceStep(axes.f1 - axes.f0, 6);
  for (double f = std::ceil(axes.f0 / fstep) * fstep; f <= axes.f1 + 1e-9;
       f += fstep) {
    absl::StrAppend(&ticks, "M", kPlotLeft - 5, " ", FormatNumber(axes.Y(f), 2),
                    "h5");
    absl::StrAppend(&labels, "<text x=\"", kPlotLeft - 8, "\" y=\"",
                    FormatNumber(axes.Y(f) + 4, 2), "\" text-anchor=\"end\">",
                    FormatNumber(f, 3), "</text>");
  }
  absl::StrAppend(out, "<path class=\"ticks\" d=\"", ticks,
                  "\" stroke=\"#888888\"/>\n<g class=\"tick-labels\" "
                  "font-family=\"sans-serif\" font-size=\"11\" "
                  "fill=\"#444444\">",
                  labels, "</g>\n");
  absl::StrAppend(out,
                  "<text x=\"", (kPlotLeft + kPlotRight) / 2, "\" y=\"",
                  kChartHeight - 12,
                  "\" text-anchor=\"middle\" font-family=\"sans-serif\" "
                  "font-size=\"12\">generation</text>\n<text x=\"14\" y=\"",
                  (kPlotTop + kPlotBottom) / 2,
                  "\" text-anchor=\"middle\" font-family=\"sans-serif\" "
                  "font-size=\"12\" transform=\"rotate(-90 14 ",
                  (kPlotTop + kPlotBottom) / 2, ")\">fitness</text>\n");
}

}  // namespace

namespace {

// The axes' ranges: the generations, and fitness from min(0, lowest q1) to
// the highest best plus 5 %. INVALID_ARGUMENT for a non-finite figure.
absl::StatusOr<ChartAxes> FitChartAxes(
    absl::Span<const v1::GenerationStats> generations) {
  ChartAxes axes{static_cast<double>(generations.front().generation()),
                 static_cast<double>(generations.back().generation()), 0, 0};
  bool any = false;
  for (const v1::GenerationStats& g : generations) {
    if (g.evaluated() - g.failed() <= 0) continue;
    for (double f : {g.best_fitness(), g.worst_fitness(), g.mean_fitness(),
                     g.q1_fitness(), g.median_fitness(), g.q3_fitness()}) {
      if (!std::isfinite(f)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "generation ", g.generation(), " has a non-finite fitness"));
      }
    }
    axes.f0 = any ? std::min(axes.f0, g.q1_fitness()) : g.q1_fitness();
    axes.f1 = any ? std::max(axes.f1, g.best_fitness()) : g.best_fitness();
    any = true;
  }
  if (axes.g1 <= axes.g0) axes.g1 = axes.g0 + 1;
  axes.f0 = std::min(axes.f0, 0.0);
  if (axes.f1 <= axes.f0) axes.f1 = axes.f0 + 1;
  axes.f1 += 0.05 * (axes.f1 - axes.f0);
  return axes;
}

// The q1-q3 band: for each run of generations with evaluated members, q3
// forward and q1 back.
std::string QuartileBand(absl::Span<const v1::GenerationStats> generations,
                         const ChartAxes& axes) {
  const auto point = [&](size_t j, double f) {
    return absl::StrCat(
        FormatNumber(axes.X(static_cast<double>(generations[j].generation())), 2),
        " ", FormatNumber(axes.Y(f), 2));
  };
  std::string band;
  for (size_t i = 0; i < generations.size();) {
    size_t end = i;
    while (end < generations.size() &&
           generations[end].evaluated() - generations[end].failed() > 0) {
      ++end;
    }
    for (size_t j = i; j < end; ++j) {
      absl::StrAppend(&band, j == i ? "M" : "L",
                      point(j, generations[j].q3_fitness()));
    }
    for (size_t j = end; j-- > i;) {
      absl::StrAppend(&band, "L", point(j, generations[j].q1_fitness()));
    }
    if (end > i) band.append("Z");
    i = end + 1;
  }
  return band;
}

// The best, median and mean lines and the legend.
void AppendChartSeries(absl::Span<const v1::GenerationStats> generations,
                       const ChartAxes& axes, std::string* out) {
  const struct {
    const char* name;
    double (v1::GenerationStats::*value)() const;
    const char* colour;
    const char* dash;
  } kSeries[] = {
      {"best", &v1::GenerationStats::best_fitness, "#c0392b", ""},
      {"median", &v1::GenerationStats::median_fitness, "#1f4e79", ""},
      {"mean", &v1::GenerationStats::mean_fitness, "#1f4e79", "5 4"},
  };
  double legend_x = kPlotLeft + 8;
  for (const auto& series : kSeries) {
    const std::string stroke = absl::StrCat(
        "stroke=\"", series.colour, "\" stroke-width=\"2\"",
        *series.dash ? absl::StrCat(" stroke-dasharray=\"", series.dash, "\"")
                     : "");
    absl::StrAppend(out, "<path class=\"", series.name, "\" d=\"",
                    SeriesPath(generations, axes, series.value),
                    "\" fill=\"none\" ", stroke, "/>\n");
    absl::StrAppend(out, "<path d=\"M", legend_x, " ", kPlotTop - 12,
                    "h22\" ", stroke, "/><text x=\"", legend_x + 28, "\" y=\"",
                    kPlotTop - 8,
                    "\" font-family=\"sans-serif\" font-size=\"12\">",
                    series.name, "</text>\n");
    legend_x += 90;
  }
  absl::StrAppend(out, "<rect x=\"", legend_x, "\" y=\"", kPlotTop - 18,
                  "\" width=\"22\" height=\"10\" fill=\"#cfe0f1\"/><text x=\"",
                  legend_x + 28, "\" y=\"", kPlotTop - 8,
                  "\" font-family=\"sans-serif\" font-size=\"12\">"
                  "middle half (q1 to q3)</text>\n");
}

}  // namespace

absl::StatusOr<std::string> RenderFitnessChart(
    absl::Span<const v1::GenerationStats> generations,
    absl::string_view title) {
  if (generations.empty()) {
    return absl::InvalidArgumentError("no generations to chart");
  }
  absl::StatusOr<ChartAxes> axes = FitChartAxes(generations);
  if (!axes.ok()) return axes.status();
  std::string out = TitledPicture(kChartWidth, kChartHeight, title, 15);
  AppendChartAxes(*axes, &out);
  const std::string band = QuartileBand(generations, *axes);
  if (!band.empty()) {
    absl::StrAppend(&out, "<path class=\"quartiles\" d=\"", band,
                    "\" fill=\"#cfe0f1\" stroke=\"none\"/>\n");
  }
  AppendChartSeries(generations, *axes, &out);
  out.append("</svg>\n");
  return out;
}

}  // namespace evo::client

#include "interactive.hpp"

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/stereo/scene_render.hpp"

namespace vgrasp::model_tool {
namespace {

using namespace vgrasp::stereo;
namespace fs = std::filesystem;

constexpr const char* kWindow = "vgrasp model (h: help)";
constexpr const char* kHelp =
    "keys: c cuboid  s sphere  y cylinder  o cone  p pyramid  t table  r rectangle  n points (new object) | "
    "v new vertex  e new ellipse | 1-5 roberts sobel laplacian kirsch threshold | u undo  m model  w save  q quit";

struct State {
  cv::Mat img[2];
  StereoRig rig;
  OperatorScript script;
  int current = -1;          // object index
  enum class Feature { kNone, kVertex, kEllipse } feature = Feature::kNone;
  int threshold = 15;
  cv::Point drag_start{-1, -1};
  cv::Rect dragging;
  int drag_image = -1;
  std::string status = kHelp;
  std::optional<ObjectResult> last_model;
};

ObjectSpec* current(State& s) { return s.current >= 0 ? &s.script.objects[s.current] : nullptr; }

void new_object(State& s, PrimitiveType t) {
  ObjectSpec o;
  o.type = t;
  o.view = s.script.views.front().name;
  o.edges = EdgeOptions{EdgeOperator::kSobel, static_cast<double>(s.threshold), true};
  o.name = fmt::format("{}{}", to_string(t), s.script.objects.size() + 1);
  s.script.objects.push_back(o);
  s.current = static_cast<int>(s.script.objects.size()) - 1;
  s.feature = State::Feature::kNone;
  s.status = fmt::format("new {} '{}': press v (vertex) or e (ellipse), then drag rectangles", to_string(t), o.name);
}

// A rectangle was drawn on image i: add it to the current feature and fit it at once.
void add_rect(State& s, int i, const cv::Rect& r) {
  ObjectSpec* o = current(s);
  if (!o || s.feature == State::Feature::kNone) {
    s.status = "choose an object type key first, then v or e";
    return;
  }
  const EdgeOptions eo{o->edges.op, static_cast<double>(s.threshold), true};
  RectSpec rs{r, o->edges.op, static_cast<double>(s.threshold)};
  if (s.feature == State::Feature::kVertex) {
    o->vertices.back().rects[i].push_back(rs);
    const LineFeature f = fit_line_in_rect(s.img[i], r, eo);
    s.status = f.status == FeatureStatus::kOk
                   ? fmt::format("line: {} points, rms {:.2f} px", f.line.n_points, f.line.rms_residual)
                   : "no line: " + f.reason;
  } else {
    o->ellipses.back().rect[i] = rs;
    const EllipseFeature f = fit_ellipse_in_rect(s.img[i], r, eo, decompose(s.rig.camera(i).P).K);
    s.status = f.status == FeatureStatus::kOk
                   ? fmt::format("ellipse: a {:.1f} b {:.1f} px, rms {:.2f} px", f.ellipse_px.a, f.ellipse_px.b,
                                 f.ellipse_px.rms_residual)
                   : "no ellipse: " + f.reason;
  }
}

void model_current(State& s) {
  ObjectSpec* o = current(s);
  if (!o) return;
  ViewImages vi;
  vi.image[0] = s.img[0];
  vi.image[1] = s.img[1];
  s.last_model = build_object(*o, vi, s.rig);
  if (s.last_model->ok) {
    std::string d;
    for (const auto& [k, v] : s.last_model->primitives.empty() ? decltype(s.last_model->primitives[0].dimensions_m){}
                                                              : s.last_model->primitives[0].dimensions_m)
      d += fmt::format("{} {:.2f} mm ", k, 1e3 * v);
    s.status = "modelled '" + o->name + "': " + d;
  } else {
    s.status = "not modelled: " + s.last_model->error;
  }
}

cv::Mat compose(const State& s) {
  std::vector<ObjectResult> shown;
  if (s.last_model) shown.push_back(*s.last_model);
  cv::Mat halves[2];
  for (int i = 0; i < 2; ++i) {
    halves[i] = draw_overlay(s.img[i], i, shown, s.rig);
    for (const ObjectSpec& o : s.script.objects) {
      for (const VertexSpec& v : o.vertices)
        for (const RectSpec& r : v.rects[i]) cv::rectangle(halves[i], r.rect, cv::Scalar(0, 200, 255), 1);
      for (const EllipseSpec& e : o.ellipses) cv::rectangle(halves[i], e.rect[i].rect, cv::Scalar(255, 120, 0), 1);
    }
    if (s.drag_image == i) cv::rectangle(halves[i], s.dragging, cv::Scalar(255, 255, 255), 1);
  }
  cv::Mat both;
  cv::hconcat(halves[0], halves[1], both);
  cv::Mat canvas(both.rows + 40, both.cols, CV_8UC3, cv::Scalar(30, 30, 30));
  both.copyTo(canvas(cv::Rect(0, 0, both.cols, both.rows)));
  const ObjectSpec* o = s.current >= 0 ? &s.script.objects[s.current] : nullptr;
  const std::string head = o ? fmt::format("[{} '{}', {}, threshold {}] ", to_string(o->type), o->name,
                                           to_string(o->edges.op), s.threshold)
                             : std::string("[no object] ");
  cv::putText(canvas, head + s.status, cv::Point(6, both.rows + 16), cv::FONT_HERSHEY_SIMPLEX, 0.42,
              cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  return canvas;
}

void on_mouse(int event, int x, int y, int, void* user) {
  State& s = *static_cast<State*>(user);
  const int w = s.img[0].cols;
  const int i = x >= w ? 1 : 0;
  const cv::Point p(x - i * w, y);
  if (event == cv::EVENT_LBUTTONDOWN) {
    s.drag_start = p;
    s.drag_image = i;
    s.dragging = cv::Rect(p, p);
  } else if (event == cv::EVENT_MOUSEMOVE && s.drag_image >= 0) {
    s.dragging = cv::Rect(s.drag_start, p);
  } else if (event == cv::EVENT_LBUTTONUP && s.drag_image >= 0) {
    const cv::Rect r(s.drag_start, p);
    const int img = s.drag_image;
    s.drag_image = -1;
    if (r.width >= 3 && r.height >= 3) add_rect(s, img, r);
  }
}

}  // namespace

int run_interactive(const InteractiveOptions& opt) {
  if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY")) {
    std::cerr << "model interactive: no display (DISPLAY/WAYLAND_DISPLAY unset); edit the operator script as YAML "
                 "and use `model run` instead\n";
    return 3;
  }
  State s;
  try {
    s.rig = io::load_stereo_calibration(opt.calibration);
    if (!opt.script_in.empty()) s.script = io::load_operator_script(opt.script_in);
  } catch (const std::exception& e) {
    std::cerr << "model interactive: " << e.what() << "\n";
    return 1;
  }
  const std::string files[2] = {opt.left, opt.right};
  for (int i = 0; i < 2; ++i) {
    s.img[i] = cv::imread(files[i], cv::IMREAD_GRAYSCALE);
    if (s.img[i].empty()) {
      std::cerr << "model interactive: " << files[i] << ": not a readable image\n";
      return 1;
    }
  }
  if (s.script.views.empty()) {
    const fs::path out_dir = fs::absolute(opt.script_out).parent_path();
    s.script.calibration = fs::relative(fs::absolute(opt.calibration), out_dir).string();
    s.script.views.push_back(ViewSpec{"view1", {fs::relative(fs::absolute(files[0]), out_dir).string(),
                                                fs::relative(fs::absolute(files[1]), out_dir).string()}});
  }
  if (!s.script.objects.empty()) s.current = static_cast<int>(s.script.objects.size()) - 1;
  cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE);
  cv::setMouseCallback(kWindow, on_mouse, &s);
  cv::createTrackbar("threshold", kWindow, &s.threshold, 255);
  for (;;) {
    cv::imshow(kWindow, compose(s));
    const int key = cv::waitKey(30);
    if (key < 0) continue;
    const char k = static_cast<char>(key & 0xff);
    if (k == 'q' || key == 27) break;
    switch (k) {
      case 'h': s.status = kHelp; break;
      case 'c': new_object(s, PrimitiveType::kCuboid); break;
      case 's': new_object(s, PrimitiveType::kSphere); break;
      case 'y': new_object(s, PrimitiveType::kCylinder); break;
      case 'o': new_object(s, PrimitiveType::kCone); break;
      case 'p': new_object(s, PrimitiveType::kPyramid); break;
      case 't': new_object(s, PrimitiveType::kTable); break;
      case 'r': new_object(s, PrimitiveType::kRectangle); break;
      case 'n': new_object(s, PrimitiveType::kPoints); break;
      case 'v':
        if (ObjectSpec* o = current(s)) {
          o->vertices.push_back(VertexSpec{std::to_string(o->vertices.size() + 1), {}});
          s.feature = State::Feature::kVertex;
          s.status = "vertex " + o->vertices.back().name + ": drag a rectangle over each edge through it, in both images";
        }
        break;
      case 'e':
        if (ObjectSpec* o = current(s)) {
          o->ellipses.push_back(EllipseSpec{"ellipse " + std::to_string(o->ellipses.size() + 1), {}});
          s.feature = State::Feature::kEllipse;
          s.status = "ellipse: drag one rectangle around the outline in each image";
        }
        break;
      case '1': case '2': case '3': case '4': case '5':
        if (ObjectSpec* o = current(s)) o->edges.op = static_cast<EdgeOperator>(k - '1');
        break;
      case 'u':
        if (ObjectSpec* o = current(s)) {
          if (s.feature == State::Feature::kVertex && !o->vertices.empty()) {
            for (int i = 1; i >= 0; --i)
              if (!o->vertices.back().rects[i].empty()) {
                o->vertices.back().rects[i].pop_back();
                break;
              }
          }
          s.status = "undone";
        }
        break;
      case 'm': model_current(s); break;
      case 'w':
        try {
          io::save_operator_script(opt.script_out, s.script);
          s.status = "saved " + opt.script_out;
        } catch (const std::exception& e) {
          s.status = e.what();
        }
        break;
      default: break;
    }
  }
  cv::destroyAllWindows();
  try {
    io::save_operator_script(opt.script_out, s.script);
  } catch (const std::exception& e) {
    std::cerr << "model interactive: " << e.what() << "\n";
    return 1;
  }
  std::cout << "saved " << opt.script_out << " (" << s.script.objects.size() << " objects)\n";
  return 0;
}

}  // namespace vgrasp::model_tool

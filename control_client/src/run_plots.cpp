// End-of-run plots (see run_plots.hpp).
#include "vgrasp/control_client/run_plots.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vgrasp::control_client {

namespace {

struct Series {
  std::vector<double> x, y;
  cv::Scalar colour;
  std::string label;
};

/// One panel: axes with ranges from the data, series as polylines, a legend.
void draw_panel(cv::Mat& img, const cv::Rect& area, const std::string& title, const std::string& x_label,
                const std::vector<Series>& series, bool equal_axes = false, const std::vector<cv::Point2d>& marks = {}) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
    }
  for (const auto& m : marks) x0 = std::min(x0, m.x), x1 = std::max(x1, m.x), y0 = std::min(y0, m.y), y1 = std::max(y1, m.y);
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-9) x1 = x0 + 1;
  if (y1 - y0 < 1e-9) y0 -= 0.5, y1 += 0.5;
  const double my = 0.05 * (y1 - y0), mx = 0.02 * (x1 - x0);
  y0 -= my, y1 += my, x0 -= mx, x1 += mx;
  const cv::Rect plot(area.x + 60, area.y + 25, area.width - 80, area.height - 55);
  if (equal_axes) {
    const double sx = (x1 - x0) / plot.width, sy = (y1 - y0) / plot.height, s = std::max(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * s * plot.width, x1 = cx + 0.5 * s * plot.width;
    y0 = cy - 0.5 * s * plot.height, y1 = cy + 0.5 * s * plot.height;
  }
  const auto px = [&](double x, double y) {
    return cv::Point(plot.x + static_cast<int>((x - x0) / (x1 - x0) * plot.width),
                     plot.y + plot.height - static_cast<int>((y - y0) / (y1 - y0) * plot.height));
  };
  cv::rectangle(img, plot, cv::Scalar(0, 0, 0), 1);
  if (y0 < 0 && y1 > 0) cv::line(img, px(x0, 0), px(x1, 0), cv::Scalar(200, 200, 200), 1);
  cv::putText(img, title, {area.x + 60, area.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, fmt::format("{:.3g}", y1), {area.x + 2, plot.y + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, fmt::format("{:.3g}", y0), {area.x + 2, plot.y + plot.height}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, fmt::format("{:.3g}", x0), {plot.x, plot.y + plot.height + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, fmt::format("{:.3g} {}", x1, x_label), {plot.x + plot.width - 80, plot.y + plot.height + 14},
              cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
  int legend_y = plot.y + 14;
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    pts.reserve(s.x.size());
    for (std::size_t i = 0; i < s.x.size(); ++i) pts.push_back(px(s.x[i], s.y[i]));
    if (pts.size() >= 2) cv::polylines(img, pts, false, s.colour, 1, cv::LINE_AA);
    cv::line(img, {plot.x + plot.width - 150, legend_y - 4}, {plot.x + plot.width - 130, legend_y - 4}, s.colour, 2);
    cv::putText(img, s.label, {plot.x + plot.width - 125, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.4, s.colour, 1, cv::LINE_AA);
    legend_y += 16;
  }
  for (const auto& m : marks) cv::drawMarker(img, px(m.x, m.y), cv::Scalar(0, 0, 0), cv::MARKER_TILTED_CROSS, 8, 1);
}

void save(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw std::runtime_error("cannot write plot " + path);
}

const cv::Scalar kBlue(200, 80, 0), kRed(0, 0, 220), kGreen(0, 150, 0), kGrey(120, 120, 120);

}  // namespace

std::vector<std::string> write_run_plots(const std::string& directory, const BehaviourTrace& trace,
                                         const ClientConfig& config, const control::RobotDescription& robot,
                                         const std::optional<Pose>& X_WO) {
  std::filesystem::create_directories(directory);
  std::vector<std::string> out;

  // Walking references of a straight plan with the run's number of swings (>= 2).
  {
    const int swings = std::max(2, 2 * static_cast<int>(trace.steps.size()));
    control::WalkingParams wp = config.walk.walking_params(robot.com_height_m, robot.gravity_m_s2);
    const control::FootstepPlan plan = control::make_footstep_plan(wp, swings);
    std::unique_ptr<control::WalkingPatternGenerator> gen;
    if (config.walk.generator == GeneratorKind::kPreview)
      gen = std::make_unique<control::PreviewWalkingGenerator>();
    else
      gen = std::make_unique<control::FourierWalkingGenerator>();
    gen->reset(plan);
    Series cx{{}, {}, kBlue, "CoM"}, zx{{}, {}, kRed, "ZMP ref"}, lx{{}, {}, kGreen, "ZMP of CoM"};
    Series cy = cx, zy = zx, ly = lx;
    control::WalkingReference r;
    while (gen->next(r)) {
      cx.x.push_back(r.t_s), cx.y.push_back(r.p_W_com.x());
      zx.x.push_back(r.t_s), zx.y.push_back(r.p_W_zmp_ref.x());
      lx.x.push_back(r.t_s), lx.y.push_back(r.p_W_zmp_lipm.x());
      cy.x.push_back(r.t_s), cy.y.push_back(r.p_W_com.y());
      zy.x.push_back(r.t_s), zy.y.push_back(r.p_W_zmp_ref.y());
      ly.x.push_back(r.t_s), ly.y.push_back(r.p_W_zmp_lipm.y());
    }
    std::vector<cv::Point2d> feet;
    for (const auto& s : plan.steps) feet.emplace_back(s.s_to_m, s.l_m);
    Series zxy{zx.y, zy.y, kRed, "ZMP ref"}, cxy{cx.y, cy.y, kBlue, "CoM"};
    cv::Mat img(900, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
    draw_panel(img, {0, 0, 1000, 300}, fmt::format("x (m), {} generator, {} swings", gen->name(), swings), "s", {cx, zx, lx});
    draw_panel(img, {0, 300, 1000, 300}, "y (m)", "s", {cy, zy, ly});
    draw_panel(img, {0, 600, 1000, 300}, "top view: CoM, ZMP, foot placements (x)", "m", {cxy, zxy}, true, feet);
    out.push_back((std::filesystem::path(directory) / "walking.png").string());
    save(out.back(), img);
  }
  // Gaze: image error and neck velocities.
  {
    Series ex{trace.gaze_t_s, {}, kBlue, "x_n"}, ey{trace.gaze_t_s, {}, kRed, "y_n"};
    Series vp{trace.gaze_t_s, {}, kBlue, "pan rad/s"}, vt{trace.gaze_t_s, {}, kRed, "tilt rad/s"};
    for (std::size_t i = 0; i < trace.gaze_t_s.size(); ++i) {
      ex.y.push_back(trace.image_error[i].x()), ey.y.push_back(trace.image_error[i].y());
      vp.y.push_back(trace.qd_neck[i].x()), vt.y.push_back(trace.qd_neck[i].y());
    }
    cv::Mat img(600, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
    draw_panel(img, {0, 0, 1000, 300}, "image error (normalised; 0 while searching)", "s", {ex, ey});
    draw_panel(img, {0, 300, 1000, 300}, "commanded neck velocity", "s", {vp, vt});
    out.push_back((std::filesystem::path(directory) / "gaze.png").string());
    save(out.back(), img);
  }
  // Pelvis path in W.
  {
    Series path{{}, {}, kBlue, "pelvis"};
    for (const Vec2& p : trace.p_W_pelvis) path.x.push_back(p.x()), path.y.push_back(p.y());
    std::vector<cv::Point2d> marks;
    if (X_WO) marks.emplace_back(X_WO->translation().x(), X_WO->translation().y());
    cv::Mat img(700, 700, CV_8UC3, cv::Scalar(255, 255, 255));
    draw_panel(img, {0, 0, 700, 700}, "pelvis path in W (x forward, y left); x: object estimate", "m", {path}, true, marks);
    out.push_back((std::filesystem::path(directory) / "pelvis_path.png").string());
    save(out.back(), img);
  }
  return out;
}

}  // namespace vgrasp::control_client

// End-of-run plot data (see plot_data.hpp).
#include "vgrasp/control_client/plot_data.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <stdexcept>

namespace vgrasp::control_client {

using nlohmann::json;

json plot_data(const BehaviourTrace& trace, const ClientConfig& config, const control::RobotDescription& robot,
               const std::optional<Pose>& X_WO) {
  json out;
  out["format"] = "vgrasp.plot_data/1";

  // Walking references of a straight plan with the run's number of swings (>= 2).
  {
    const int swings = std::max(2, 2 * static_cast<int>(trace.steps.size()));
    const control::WalkingParams wp = config.walk.walking_params(robot.com_height_m, robot.gravity_m_s2);
    const control::FootstepPlan plan = control::make_footstep_plan(wp, swings);
    std::unique_ptr<control::WalkingPatternGenerator> gen;
    if (config.walk.generator == GeneratorKind::kPreview)
      gen = std::make_unique<control::PreviewWalkingGenerator>();
    else
      gen = std::make_unique<control::FourierWalkingGenerator>();
    gen->reset(plan);
    json t = json::array(), cx = json::array(), cy = json::array(), zx = json::array(), zy = json::array(),
         lx = json::array(), ly = json::array();
    control::WalkingReference r;
    while (gen->next(r)) {
      t.push_back(r.t_s);
      cx.push_back(r.p_W_com.x()), cy.push_back(r.p_W_com.y());
      zx.push_back(r.p_W_zmp_ref.x()), zy.push_back(r.p_W_zmp_ref.y());
      lx.push_back(r.p_W_zmp_lipm.x()), ly.push_back(r.p_W_zmp_lipm.y());
    }
    json feet = json::array();
    for (const auto& s : plan.steps) feet.push_back({s.s_to_m, s.l_m});
    out["walking"] = {{"generator", gen->name()},
                      {"swings", swings},
                      {"step_length_m", wp.step_length_m},
                      {"foot_lateral_m", wp.foot_lateral_m},
                      {"step_period_s", wp.step_period_s},
                      {"double_support_s", wp.double_support_s},
                      {"com_height_m", wp.com_height_m},
                      {"t_s", t},
                      {"com_x_m", cx},
                      {"com_y_m", cy},
                      {"zmp_ref_x_m", zx},
                      {"zmp_ref_y_m", zy},
                      {"zmp_of_com_x_m", lx},
                      {"zmp_of_com_y_m", ly},
                      {"feet_m", feet}};
  }
  // Gaze: image error (none while searching) and commanded neck velocities.
  {
    json t = json::array(), ex = json::array(), ey = json::array(), vp = json::array(), vt = json::array(),
         searching = json::array();
    for (std::size_t i = 0; i < trace.gaze_t_s.size(); ++i) {
      const bool s = i < trace.gaze_searching.size() && trace.gaze_searching[i];
      t.push_back(trace.gaze_t_s[i]);
      ex.push_back(s ? json(nullptr) : json(trace.image_error[i].x()));
      ey.push_back(s ? json(nullptr) : json(trace.image_error[i].y()));
      vp.push_back(trace.qd_neck[i].x()), vt.push_back(trace.qd_neck[i].y());
      searching.push_back(s);
    }
    out["gaze"] = {{"lambda_per_s", config.gaze.lambda_per_s},
                   {"t_s", t},
                   {"error_x", ex},
                   {"error_y", ey},
                   {"qd_pan_rad_s", vp},
                   {"qd_tilt_rad_s", vt},
                   {"searching", searching}};
  }
  // What the robot reported of its walk (references, measured ZMP, IMU tilt): absent when it
  // reports nothing.
  if (!trace.robot_t_s.empty()) {
    json t = json::array(), cx = json::array(), cy = json::array(), rx = json::array(), ry = json::array(),
         mx = json::array(), my = json::array(), tilt = json::array();
    auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    for (std::size_t i = 0; i < trace.robot_t_s.size(); ++i) {
      const control::WalkingSample& w = trace.robot_walking[i];
      t.push_back(trace.robot_t_s[i]);
      cx.push_back(w.p_W_com_ref.x()), cy.push_back(w.p_W_com_ref.y());
      rx.push_back(w.p_W_zmp_ref.x()), ry.push_back(w.p_W_zmp_ref.y());
      mx.push_back(w.has_zmp_measured ? json(w.p_W_zmp_measured.x()) : json(nullptr));
      my.push_back(w.has_zmp_measured ? json(w.p_W_zmp_measured.y()) : json(nullptr));
      tilt.push_back(num(trace.robot_tilt_rad[i]));
    }
    out["robot_walking"] = {{"t_s", t},           {"com_ref_x_m", cx}, {"com_ref_y_m", cy}, {"zmp_ref_x_m", rx},
                            {"zmp_ref_y_m", ry},  {"zmp_x_m", mx},     {"zmp_y_m", my},     {"tilt_rad", tilt}};
  }
  // Pelvis path in W and the object estimate.
  {
    json t = json::array(), x = json::array(), y = json::array();
    for (std::size_t i = 0; i < trace.p_W_pelvis.size(); ++i) {
      t.push_back(i < trace.t_s.size() ? trace.t_s[i] : std::numeric_limits<double>::quiet_NaN());
      x.push_back(trace.p_W_pelvis[i].x()), y.push_back(trace.p_W_pelvis[i].y());
    }
    out["pelvis"] = {{"t_s", t}, {"x_m", x}, {"y_m", y}};
    out["object_estimate_m"] = X_WO ? json({X_WO->translation().x(), X_WO->translation().y(), X_WO->translation().z()})
                                    : json(nullptr);
  }
  return out;
}

std::string write_plot_data(const std::string& directory, const BehaviourTrace& trace, const ClientConfig& config,
                            const control::RobotDescription& robot, const std::optional<Pose>& X_WO) {
  std::filesystem::create_directories(directory);
  const std::string path = (std::filesystem::path(directory) / "plot_data.json").string();
  std::ofstream f(path);
  f << plot_data(trace, config, robot, X_WO).dump() << "\n";
  if (!f) throw std::runtime_error("cannot write the plot data to " + path);
  return path;
}

}  // namespace vgrasp::control_client

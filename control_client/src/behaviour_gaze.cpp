// The behaviour's neck: gaze while tracking, the search sweep, the survey at the first sighting (see behaviour.hpp).
#include "vgrasp/control_client/behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "vgrasp/control/gaze.hpp"
#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/control/walking.hpp"
#include "vgrasp/io/log.hpp"

#include "behaviour_detail.hpp"

namespace vgrasp::control_client {

using nlohmann::json;
using detail::inf_norm;
using detail::pose_json;
using detail::vec;

void Behaviour::gaze_tick(const RobotState& rs, double dt) {
  // Predict the marker in C now from the world estimate (odometry + current neck).
  const Pose X_CO_pred = control::camera_in_pelvis(desc_, rs.q_neck[0], rs.q_neck[1]).inverse() * rs.X_WB.inverse() * *X_WO_;
  const Vec3 p = X_CO_pred.translation();
  if (!(p.z() > 0.05)) return;  // behind the camera: nothing sensible to servo on
  control::GazeMeasurement m;
  m.s = Vec2(p.x() / p.z(), p.y() / p.z());
  m.depth_m = p.z();
  // Feed-forward of the body motion (gaze.feed_forward): the pelvis twist from the change of
  // the robot's X_WB estimate over the last tick.
  control::BodyMotion body;
  body.X_WB = rs.X_WB;
  if (have_prev_X_WB_) {
    body.v_WB = (rs.X_WB.translation() - prev_X_WB_.translation()) / dt;
    body.w_WB = rotation_log(rs.X_WB.linear() * prev_X_WB_.linear().transpose()) / dt;
  }
  const control::GazeCommand cmd =
      control::gaze_control(desc_, cfg_.gaze, rs.q_neck, m, cfg_.gaze.feed_forward ? &body : nullptr, dt);
  robot_.command_neck(cmd.q_next, cmd.q_dot);
  trace_.gaze_t_s.push_back(t_);
  trace_.image_error.push_back(m.s);
  trace_.qd_neck.push_back(cmd.q_dot);
  trace_.gaze_searching.push_back(false);
  if (log_ && t_ - last_neck_log_t_ >= 0.1) {
    last_neck_log_t_ = t_;
    json j = base("command");
    j["command"] = "neck";
    j["q_rad"] = vec(cmd.q_next);
    j["qd_rad_s"] = vec(cmd.q_dot);
    j["image_error"] = vec(m.s);
    log_->write(j);
  }
}

void Behaviour::search_tick(const RobotState& rs, double dt) {
  // Triangle sweep of the pan over +-amplitude, tilt held at search.tilt.
  // At each reversal the tilt moves to the next of: search.tilt, the top and the bottom of
  // the tilt range (a box above or below the view is found too).
  const double amp = cfg_.search.pan_amplitude_rad;
  const auto& tilt = desc_.neck.joints[1];
  const double levels[3] = {cfg_.search.tilt_rad, tilt.max_rad, tilt.min_rad};
  const double before = search_dir_;
  if (rs.q_neck[0] >= amp - 1e-3) search_dir_ = -1.0;
  if (rs.q_neck[0] <= -amp + 1e-3) search_dir_ = 1.0;
  if (search_dir_ != before) search_level_ = (search_level_ + 1) % 3;
  const double v = search_dir_ * cfg_.search.pan_speed_rad_s;
  const double tilt_target = std::clamp(levels[search_level_], tilt.min_rad, tilt.max_rad);
  const Vec2 q(std::clamp(rs.q_neck[0] + v * dt, -amp, amp), tilt_target);
  const double tilt_rate = std::clamp((tilt_target - rs.q_neck[1]) / dt, -tilt.max_velocity_rad_s, tilt.max_velocity_rad_s);
  robot_.command_neck(q, Vec2(v, tilt_rate));
  trace_.gaze_t_s.push_back(t_);
  trace_.image_error.push_back(Vec2::Zero());
  trace_.qd_neck.push_back(Vec2(v, tilt_rate));
  trace_.gaze_searching.push_back(true);
  if (log_ && t_ - last_neck_log_t_ >= 0.1) {
    last_neck_log_t_ = t_;
    json j = base("command");
    j["command"] = "neck";
    j["q_rad"] = vec(q);
    j["search"] = true;
    log_->write(j);
  }
}

void Behaviour::survey_tick(const RobotState& rs, double dt) {
  const auto& tilt = desc_.neck.joints[1];
  if (survey_leg_ <= 2) {
    const double goal = survey_leg_ == 1 ? tilt.min_rad : tilt.max_rad;
    const double v = std::min(cfg_.search.survey_tilt_speed_rad_s, tilt.max_velocity_rad_s);
    const double q = rs.q_neck[1] + std::clamp(goal - rs.q_neck[1], -v * dt, v * dt);
    robot_.command_neck(Vec2(rs.q_neck[0], q), Vec2(0.0, std::copysign(v, goal - rs.q_neck[1])));
    if (std::abs(rs.q_neck[1] - goal) < 1e-3) ++survey_leg_;
    if (survey_leg_ == 3) {
      // Turn back to where the nearest candidate was seen; the first sighting from there
      // becomes the target.
      X_WO_.reset();
      survey_since_ = t_;
      log::info("behaviour: survey done: {} sightings, nearest at {:.2f} m; turn to it", survey_observations_,
                survey_best_range_m_);
      if (log_) {
        json j = base("survey");
        j["sightings"] = survey_observations_;
        j["nearest_m"] = survey_best_range_m_;
        j["X_WO"] = pose_json(survey_best_X_WO_);
        log_->write(j);
      }
    }
    return;
  }
  // Leg 3: back to the neck angles of the nearest sighting until seen again (then TRACK),
  // at most search.survey_return_timeout_s.
  robot_.command_neck(survey_best_q_neck_, Vec2::Zero());
  if (obs_count_ > 0 && t_ - last_obs_t_ <= cfg_.behaviour.freshness_s) {
    survey_leg_ = 4;
  } else if (t_ - survey_since_ > cfg_.search.survey_return_timeout_s) {
    log::warn("behaviour: the surveyed marker was not seen again within {:.1f} s; take the next sighting",
              cfg_.search.survey_return_timeout_s);
    X_WO_.reset();
    survey_leg_ = 4;
  }
}

}  // namespace vgrasp::control_client

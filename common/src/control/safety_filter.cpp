#include "vgrasp/control/safety_filter.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

namespace vgrasp::control {
namespace {

template <typename V>
bool finite(const V& v) {
  return v.allFinite();
}

std::string fmt3(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", x);
  return b;
}

template <int N>
Eigen::Matrix<double, N, 1> limits(const std::vector<JointSpec>& joints, bool acceleration) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) {
    const JointSpec& j = joints.at(static_cast<std::size_t>(i));
    v[i] = acceleration ? j.max_acceleration_rad_s2 : j.max_velocity_rad_s;
  }
  return v;
}

}  // namespace

std::string SafetyLimits::validate() const {
  if (!(joint_margin_rad >= 0 && joint_margin_rad < 0.5)) return "joint_margin_rad: expected 0..0.5";
  if (!(max_step_length_m > 0 && max_step_length_m <= 1.0)) return "max_step_length_m: expected (0, 1]";
  if (!(max_back_step_m >= 0 && max_back_step_m <= 0.2)) return "max_back_step_m: expected [0, 0.2]";
  if (!(max_side_step_m >= 0 && max_side_step_m <= 0.2)) return "max_side_step_m: expected [0, 0.2]";
  if (!(min_turn_radius_m >= 0)) return "min_turn_radius_m: expected >= 0";
  if (!(pose_freshness_s > 0)) return "pose_freshness_s: expected > 0";
  if (!(max_position_sigma_m > 0)) return "max_position_sigma_m: expected > 0";
  if (!(max_object_speed_m_s > 0)) return "max_object_speed_m_s: expected > 0";
  if (!(max_object_turn_rate_rad_s > 0)) return "max_object_turn_rate_rad_s: expected > 0";
  if (!(motion_noise_sigmas >= 0 && motion_noise_sigmas <= 10)) return "motion_noise_sigmas: expected 0..10";
  if (!(motion_window_s > 0 && motion_window_s <= 10)) return "motion_window_s: expected (0, 10] s";
  if (jump_settle_observations < 1) return "jump_settle_observations: expected >= 1";
  if (!(max_clock_lead_s >= 0 && max_clock_lead_s <= 1)) return "max_clock_lead_s: expected 0..1 s";
  if (!(min_position_sigma_m >= 0 && min_position_sigma_m < max_position_sigma_m))
    return "min_position_sigma_m: expected 0 <= value < max_position_sigma_m";
  if (!(min_rotation_sigma_rad >= 0 && min_rotation_sigma_rad < 0.5)) return "min_rotation_sigma_rad: expected 0..0.5";
  if (!(grasp_arm_tolerance_rad > 0)) return "grasp_arm_tolerance_rad: expected > 0";
  try {
    fall.validate();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();  // "FallDetectorOptions.field = v: expected ..."
    return "fall." + m.substr(m.find('.') + 1);
  }
  return {};
}

namespace {

const SafetyLimits& validated(const SafetyLimits& limits) {
  if (const std::string e = limits.validate(); !e.empty()) throw std::invalid_argument("SafetyLimits." + e);
  return limits;
}

}  // namespace

SafetyFilter::SafetyFilter(RobotInterface& robot, const RobotDescription& description, SafetyLimits limits)
    : robot_(robot),
      desc_(description),
      lim_(validated(limits)),
      neck_(control::limits<2>(description.neck.joints, false), control::limits<2>(description.neck.joints, true)),
      arm_(control::limits<6>(description.right_arm.joints, false), control::limits<6>(description.right_arm.joints, true)),
      fall_(lim_.fall) {}

bool SafetyFilter::refuse_after_fault(const char* what) {
  if (fault_.empty()) return false;
  ++counters_.refused_after_fault;
  event("after_fault", std::string(what) + " refused: safe stop (" + fault_ + ")");
  return true;
}

void SafetyFilter::safe_stop(const RobotState& rs) {
  fault_ = "fall detected at t = " + fmt3(rs.t_s) + " s: " + fall_.reason();
  ++counters_.falls;
  if (!rs.standing_still || rs.steps_queued > 0) {
    robot_.stop_walking();
    ++counters_.stops;
  }
  if (neck_.started()) neck_.brake();
  if (arm_.started()) {
    arm_.brake();
    arm_request_ = arm_.target();
  }
  event("fall", fault_ + ": safe stop (no further steps, the step in progress finishes; neck and arm brake to rest)");
}

void SafetyFilter::event(const std::string& kind, const std::string& detail) {
  if (on_event) on_event(kind, detail);
}

void SafetyFilter::stop(const std::string& kind, const std::string& detail) {
  const RobotState rs = robot_.read();
  if (!rs.standing_still) {
    robot_.stop_walking();
    ++counters_.stops;
    event(kind, detail + ": stop walking (the step in progress finishes)");
  }
}

void SafetyFilter::command_neck(const Vec2& q, const Vec2& qd) {
  if (refuse_after_fault("neck command")) return;
  if (!finite(q) || !finite(qd)) {
    ++counters_.rejected_non_finite;
    return event("non_finite", "neck command with a non-finite value dropped");
  }
  Vec2 qc = q;
  for (int i = 0; i < 2; ++i) {
    const JointSpec& j = desc_.neck.joints.at(static_cast<size_t>(i));
    qc[i] = std::clamp(q[i], j.min_rad + lim_.joint_margin_rad, j.max_rad - lim_.joint_margin_rad);
  }
  if (qc != q) {
    ++counters_.clamped;
    event("clamped", "neck command clamped to the joint limits");
  }
  const RobotState rs = robot_.read();
  // Start from where the neck is (also when it is somewhere else than the last setpoint
  // at rest: a restarted robot).
  if (!neck_.started() || (neck_.at_target() && (rs.q_neck - neck_.setpoint()).cwiseAbs().maxCoeff() > 0.05))
    neck_.reset(rs.q_neck, rs.t_s);
  neck_.set_target(qc);
  neck_.advance(rs.t_s);
  forward_neck();
}

void SafetyFilter::forward_neck() {
  // The setpoint and the speed it moves at (the feed-forward), both within the limits.
  if (neck_.setpoint() == neck_sent_ && neck_.velocity() == neck_qd_sent_) return;
  neck_sent_ = neck_.setpoint();
  neck_qd_sent_ = neck_.velocity();
  robot_.command_neck(neck_sent_, neck_qd_sent_);
}

bool SafetyFilter::pose_fresh(double t_s) const {
  return last_obs_t_ && t_s - *last_obs_t_ <= lim_.pose_freshness_s;
}

void SafetyFilter::command_arm(const Vec6d& q) {
  if (refuse_after_fault("arm command")) return;
  if (!finite(q)) {
    ++counters_.rejected_non_finite;
    return event("non_finite", "arm command with a non-finite value dropped");
  }
  Vec6d qc = q;
  for (int i = 0; i < 6; ++i) {
    const JointSpec& j = desc_.right_arm.joints.at(static_cast<size_t>(i));
    qc[i] = std::clamp(q[i], j.min_rad + lim_.joint_margin_rad, j.max_rad - lim_.joint_margin_rad);
  }
  if (qc != q) {
    ++counters_.clamped;
    event("clamped", "arm command clamped to the joint limits");
  }
  const RobotState rs = robot_.read();
  if (!arm_.started() || (arm_.at_target() && (rs.q_arm - arm_.setpoint()).cwiseAbs().maxCoeff() > 0.05))
    arm_.reset(rs.q_arm, rs.t_s);
  arm_request_ = qc;
  update_arm(rs.t_s);
}

void SafetyFilter::update_arm(double t_s) {
  if (!arm_request_ || !arm_.started()) return;
  // Toward the verified grasp only on a fresh pose: otherwise the arm brakes and waits
  // (and goes on when a fresh observation comes).
  bool hold = false;
  if (verified_grasp_ && !pose_fresh(t_s)) {
    const double now = (arm_.setpoint() - *verified_grasp_).cwiseAbs().maxCoeff();
    const double then = (*arm_request_ - *verified_grasp_).cwiseAbs().maxCoeff();
    hold = then < now - 1e-3;
  }
  if (hold && !arm_holding_) {
    ++counters_.arm_holds;
    event("arm_stale", "arm motion toward the grasp held: " +
                           (last_obs_t_ ? "object pose " + fmt3(t_s - *last_obs_t_) + " s old"
                                        : std::string("no object observation")) +
                           " (limit " + fmt3(lim_.pose_freshness_s) + " s)");
    arm_.brake();
  } else if (!hold) {
    arm_.set_target(*arm_request_);
  }
  arm_holding_ = hold;
  arm_.advance(t_s);
  forward_arm();
}

void SafetyFilter::forward_arm() {
  if (arm_.setpoint() == arm_sent_) return;
  arm_sent_ = arm_.setpoint();
  robot_.command_arm(arm_sent_);
}

void SafetyFilter::note_verified_grasp(const Vec6d& q_arm, double preshape_opening_m) {
  if (!finite(q_arm) || !std::isfinite(preshape_opening_m)) {
    ++counters_.rejected_non_finite;
    verified_grasp_.reset();
    return event("non_finite", "verified grasp with a non-finite joint ignored");
  }
  verified_grasp_ = q_arm;
  preshape_opening_m_ = preshape_opening_m;
  robot_.note_verified_grasp(q_arm, preshape_opening_m);
}

void SafetyFilter::command_gripper(double opening_m) {
  if (refuse_after_fault("gripper command")) return;
  if (!std::isfinite(opening_m)) {
    ++counters_.rejected_non_finite;
    return event("non_finite", "gripper command with a non-finite value dropped");
  }
  const double lo = desc_.gripper.min_rad, hi = desc_.gripper.max_rad;  // metres for the gripper
  double o = std::clamp(opening_m, lo, hi);
  if (o != opening_m) {
    ++counters_.clamped;
    event("clamped", "gripper opening clamped to its range");
  }
  const RobotState rs = robot_.read();
  const bool closing = o < rs.gripper_opening_m - 1e-4;
  const bool preshape = verified_grasp_ && o >= preshape_opening_m_ - 1e-4;
  if (closing && !preshape) {
    const bool at_verified = verified_grasp_ && (rs.q_arm - *verified_grasp_).cwiseAbs().maxCoeff() <= lim_.grasp_arm_tolerance_rad;
    if (!at_verified) {
      ++counters_.gripper_close_refused;
      return event("gripper_close_refused", verified_grasp_ ? "the arm is not at the verified grasp: gripper stays open"
                                                             : "no verified grasp: gripper stays open");
    }
  }
  robot_.command_gripper(o);
}

std::string SafetyFilter::walking_blocked_reason(double t_s) const {
  if (!fault_.empty()) return "safe stop: " + fault_;
  if (!last_obs_t_) return "no object observation yet";
  if (t_s - *last_obs_t_ > lim_.pose_freshness_s)
    return "object pose " + fmt3(t_s - *last_obs_t_) + " s old (limit " + fmt3(lim_.pose_freshness_s) + " s)";
  if (last_sigma_ > lim_.max_position_sigma_m)
    return "object position uncertainty " + fmt3(last_sigma_) + " m (limit " + fmt3(lim_.max_position_sigma_m) + " m)";
  if (settle_left_ > 0)
    return "object seemed to move; " + std::to_string(settle_left_) + " consistent observations still needed";
  return {};
}

void SafetyFilter::command_steps(const std::vector<StepCommand>& steps) {
  if (!fault_.empty()) {
    ++counters_.steps_refused;
    refuse_after_fault("step command");
    return;
  }
  for (const StepCommand& s : steps) {
    if (!std::isfinite(s.length_m) || std::isnan(s.turn_radius_m) || !std::isfinite(s.lateral_m)) {
      ++counters_.rejected_non_finite;
      ++counters_.steps_refused;
      event("non_finite", "step command with a non-finite value dropped");
      return stop("non_finite", "invalid step");
    }
    if (s.length_m < -lim_.max_back_step_m || s.length_m > lim_.max_step_length_m ||
        std::abs(s.lateral_m) > lim_.max_side_step_m || std::abs(s.turn_radius_m) < lim_.min_turn_radius_m) {
      ++counters_.steps_refused;
      event("step_refused", "step of " + fmt3(s.length_m) + " m on radius " + fmt3(s.turn_radius_m) + " m, " +
                                fmt3(s.lateral_m) + " m sideways is outside the limits (length -" +
                                fmt3(lim_.max_back_step_m) + ".." + fmt3(lim_.max_step_length_m) + " m, sideways up to " +
                                fmt3(lim_.max_side_step_m) + " m, |radius| >= " + fmt3(lim_.min_turn_radius_m) + " m)");
      return stop("step_refused", "step outside the limits");
    }
  }
  if (!steps.empty()) {
    const std::string why = walking_blocked_reason(robot_.read().t_s);
    if (!why.empty()) {
      ++counters_.steps_refused;
      event("steps_refused", why);
      return stop("steps_refused", why);
    }
  }
  robot_.command_steps(steps);
}

std::string SafetyFilter::check_observation_time(double t_s) {
  if (!std::isfinite(t_s)) {
    ++counters_.observations_rejected;
    event("non_finite", "observation with a non-finite time ignored");
    return "non-finite time";
  }
  const double now = robot_.read().t_s;
  if (t_s > now + lim_.max_clock_lead_s) {
    ++counters_.observations_future;
    const std::string why = "observation time " + fmt3(t_s) + " s is " + fmt3(t_s - now) +
                            " s ahead of the robot's clock (limit " + fmt3(lim_.max_clock_lead_s) + " s)";
    event("observation_future", why + ": ignored");
    return why;
  }
  if (last_obs_t_ && t_s < *last_obs_t_) {
    ++counters_.observations_backwards;
    const std::string why = "observation time " + fmt3(t_s) + " s is before the newest accepted one (" +
                            fmt3(*last_obs_t_) + " s)";
    event("observation_backwards", why + ": ignored");
    return why;
  }
  return {};
}

std::string SafetyFilter::motion_problem(const Accepted& n) const {
  for (const Accepted& r : window_) {
    const double dt = n.t_s - r.t_s;
    const double moved = (n.X_WO.translation() - r.X_WO.translation()).norm();
    const double allow = lim_.motion_noise_sigmas * std::hypot(n.sigma.position_m, r.sigma.position_m);
    const double turned = Eigen::AngleAxisd(r.X_WO.linear().transpose() * n.X_WO.linear()).angle();
    const double allow_r = lim_.motion_noise_sigmas * std::hypot(n.sigma.rotation_rad, r.sigma.rotation_rad);
    const double speed = moved <= allow ? 0.0 : dt > 1e-9 ? (moved - allow) / dt : HUGE_VAL;
    const double rate = turned <= allow_r ? 0.0 : dt > 1e-9 ? (turned - allow_r) / dt : HUGE_VAL;
    if (speed > lim_.max_object_speed_m_s)
      return "object moved " + fmt3(moved) + " m in " + fmt3(dt) + " s (" + fmt3(speed) + " m/s beyond a noise allowance of " +
             fmt3(allow) + " m; limit " + fmt3(lim_.max_object_speed_m_s) + " m/s)";
    if (rate > lim_.max_object_turn_rate_rad_s)
      return "object turned " + fmt3(turned) + " rad in " + fmt3(dt) + " s (" + fmt3(rate) +
             " rad/s beyond a noise allowance of " + fmt3(allow_r) + " rad; limit " +
             fmt3(lim_.max_object_turn_rate_rad_s) + " rad/s)";
  }
  return {};
}

void SafetyFilter::note_observation(double t_s, const Pose& X_WO, PoseSigma sigma) {
  if (!X_WO.matrix().allFinite() || !std::isfinite(sigma.position_m) || !std::isfinite(sigma.rotation_rad) ||
      sigma.position_m < 0 || sigma.rotation_rad < 0) {
    ++counters_.observations_rejected;
    return event("non_finite", "observation with a non-finite value ignored");
  }
  if (!check_observation_time(t_s).empty()) return;
  sigma.position_m = std::max(sigma.position_m, lim_.min_position_sigma_m);
  sigma.rotation_rad = std::max(sigma.rotation_rad, lim_.min_rotation_sigma_rad);
  const Accepted n{t_s, X_WO, sigma};
  while (!window_.empty() && t_s - window_.front().t_s > lim_.motion_window_s) window_.pop_front();
  if (const std::string why = motion_problem(n); !why.empty()) {
    ++counters_.object_motion;
    settle_left_ = lim_.jump_settle_observations;
    window_.clear();  // judge what follows against where the object is now
    stop("object_motion", why);
  } else if (settle_left_ > 0) {
    --settle_left_;
  }
  window_.push_back(n);
  last_obs_t_ = t_s;
  last_sigma_ = sigma.position_m;
  if (sigma.position_m > lim_.max_position_sigma_m) stop("uncertain", walking_blocked_reason(t_s));
}

void SafetyFilter::check(double t_s) {
  if (fault_.empty()) {
    const RobotState now = robot_.read();
    if (now.has_imu && fall_.update(now.t_s, now.down_B, now.gyro_B)) safe_stop(now);
  }
  if (neck_.started() && !neck_.at_target()) {
    neck_.advance(t_s);
    forward_neck();
  } else if (neck_.started() && (neck_.velocity().array() != 0.0).any()) {
    neck_.advance(t_s);  // came to rest: send the zero feed-forward once
    forward_neck();
  }
  update_arm(t_s);
  if (!last_obs_t_ || t_s - *last_obs_t_ <= lim_.pose_freshness_s) return;
  const RobotState rs = robot_.read();
  if (rs.steps_queued > 0) stop("stale", walking_blocked_reason(t_s));
}

}  // namespace vgrasp::control

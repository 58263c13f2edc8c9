#include "vgrasp/control/safety_filter.hpp"

#include <cmath>
#include <stdexcept>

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

}  // namespace

std::string SafetyLimits::validate() const {
  if (!(joint_margin_rad >= 0 && joint_margin_rad < 0.5)) return "joint_margin_rad: expected 0..0.5";
  if (!(max_step_length_m > 0 && max_step_length_m <= 1.0)) return "max_step_length_m: expected (0, 1]";
  if (!(max_back_step_m >= 0 && max_back_step_m <= 0.2)) return "max_back_step_m: expected [0, 0.2]";
  if (!(max_side_step_m >= 0 && max_side_step_m <= 0.2)) return "max_side_step_m: expected [0, 0.2]";
  if (!(min_turn_radius_m >= 0)) return "min_turn_radius_m: expected >= 0";
  if (!(pose_freshness_s > 0)) return "pose_freshness_s: expected > 0";
  if (!(max_position_sigma_m > 0)) return "max_position_sigma_m: expected > 0";
  if (!(max_object_jump_m > 0)) return "max_object_jump_m: expected > 0";
  if (jump_settle_observations < 1) return "jump_settle_observations: expected >= 1";
  if (!(grasp_arm_tolerance_rad > 0)) return "grasp_arm_tolerance_rad: expected > 0";
  return {};
}

SafetyFilter::SafetyFilter(RobotInterface& robot, const RobotDescription& description, SafetyLimits limits)
    : robot_(robot), desc_(description), lim_(limits) {
  if (const std::string e = lim_.validate(); !e.empty()) throw std::invalid_argument("SafetyLimits." + e);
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
  if (!finite(q) || !finite(qd)) {
    ++counters_.rejected_non_finite;
    return event("non_finite", "neck command with a non-finite value dropped");
  }
  Vec2 qc = q, qdc = qd;
  for (int i = 0; i < 2; ++i) {
    const JointSpec& j = desc_.neck.joints.at(static_cast<size_t>(i));
    qc[i] = std::clamp(q[i], j.min_rad + lim_.joint_margin_rad, j.max_rad - lim_.joint_margin_rad);
    qdc[i] = std::clamp(qd[i], -j.max_velocity_rad_s, j.max_velocity_rad_s);
  }
  if (qc != q || qdc != qd) {
    ++counters_.clamped;
    event("clamped", "neck command clamped to the joint position/velocity limits");
  }
  robot_.command_neck(qc, qdc);
}

void SafetyFilter::command_arm(const Vec6d& q) {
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
  robot_.command_arm(qc);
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
  if (!last_obs_t_) return "no object observation yet";
  if (t_s - *last_obs_t_ > lim_.pose_freshness_s)
    return "object pose " + fmt3(t_s - *last_obs_t_) + " s old (limit " + fmt3(lim_.pose_freshness_s) + " s)";
  if (last_sigma_ > lim_.max_position_sigma_m)
    return "object position uncertainty " + fmt3(last_sigma_) + " m (limit " + fmt3(lim_.max_position_sigma_m) + " m)";
  if (settle_left_ > 0) return "object jumped; " + std::to_string(settle_left_) + " consistent observations still needed";
  return {};
}

void SafetyFilter::command_steps(const std::vector<StepCommand>& steps) {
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

void SafetyFilter::note_observation(double t_s, const Vec3& p_W, double sigma_m) {
  if (!std::isfinite(t_s) || !p_W.allFinite() || !std::isfinite(sigma_m) || sigma_m < 0) {
    ++counters_.observations_rejected;
    return event("non_finite", "observation with a non-finite value ignored");
  }
  if (last_p_W_ && (p_W - *last_p_W_).norm() > lim_.max_object_jump_m) {
    settle_left_ = lim_.jump_settle_observations;
    stop("object_jump", "object moved " + fmt3((p_W - *last_p_W_).norm()) + " m between observations (limit " +
                            fmt3(lim_.max_object_jump_m) + " m)");
  } else if (settle_left_ > 0) {
    --settle_left_;
  }
  last_p_W_ = p_W;
  last_obs_t_ = last_obs_t_ ? std::max(*last_obs_t_, t_s) : t_s;
  last_sigma_ = sigma_m;
  if (sigma_m > lim_.max_position_sigma_m) stop("uncertain", walking_blocked_reason(t_s));
}

void SafetyFilter::check(double t_s) {
  if (!last_obs_t_ || t_s - *last_obs_t_ <= lim_.pose_freshness_s) return;
  const RobotState rs = robot_.read();
  if (rs.steps_queued > 0) stop("stale", walking_blocked_reason(t_s));
}

}  // namespace vgrasp::control

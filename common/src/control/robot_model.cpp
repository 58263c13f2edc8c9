// KinematicRobot (see robot_model.hpp).
#include "vgrasp/control/robot_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <string>

namespace vgrasp::control {

namespace {

double move_toward(double q, double target, double max_step) {
  const double d = target - q;
  return std::abs(d) <= max_step ? target : q + std::copysign(max_step, d);
}

double clamp_joint(const JointSpec& j, double q) { return std::clamp(q, j.min_rad, j.max_rad); }

/// Body pose after travelling s along the arc of radius r (positive right), in the frame
/// of the start pose: heading change -s / r (Eq. 3.8).
Pose arc_displacement(double s, double r) {
  Pose X = Pose::Identity();
  if (!std::isfinite(r)) {
    X.translation() = Vec3(s, 0, 0);
    return X;
  }
  const double kappa = -1.0 / r;  // left curvature
  const double psi = kappa * s;
  X.translation() = Vec3(std::sin(psi) / kappa, (1.0 - std::cos(psi)) / kappa, 0.0);
  X.linear() = Eigen::AngleAxisd(psi, Vec3::UnitZ()).toRotationMatrix();
  return X;
}

}  // namespace

Pose step_displacement(const StepCommand& s, double fraction) {
  Pose X = arc_displacement(s.length_m * fraction, s.turn_radius_m);
  X.translation() += X.linear() * Vec3(0.0, s.lateral_m * fraction, 0.0);
  return X;
}

KinematicRobot::KinematicRobot(RobotDescription robot, KinematicRobotOptions options, const Pose& X_WB0)
    : robot_(std::move(robot)), opt_(std::move(options)) {
  if (!(opt_.step_duration_s > 0) || !(opt_.step_pause_s >= 0))
    throw std::invalid_argument("KinematicRobot: step_duration_s must be > 0 and step_pause_s >= 0, got " +
                                std::to_string(opt_.step_duration_s) + " and " + std::to_string(opt_.step_pause_s));
  state_.X_WB = X_WB0;
  state_.gripper_opening_m = robot_.gripper.max_rad;
  gripper_target_ = state_.gripper_opening_m;
  for (int i = 0; i < 6; ++i) {
    const auto& j = robot_.right_arm.joints[i];
    state_.q_arm[i] = clamp_joint(j, 0.0);
  }
  arm_target_ = state_.q_arm;
}

void KinematicRobot::command_neck(const Vec2& q, const Vec2& /*qd*/) {
  neck_target_ = Vec2(clamp_joint(robot_.neck.joints[0], q[0]), clamp_joint(robot_.neck.joints[1], q[1]));
}

void KinematicRobot::command_arm(const Vec6d& q) {
  if (arm_stuck_) return;
  for (int i = 0; i < 6; ++i) arm_target_[i] = clamp_joint(robot_.right_arm.joints[i], q[i]);
}

void KinematicRobot::command_gripper(double opening_m) {
  gripper_target_ = std::clamp(opening_m, robot_.gripper.min_rad, robot_.gripper.max_rad);
}

void KinematicRobot::command_steps(const std::vector<StepCommand>& steps) {
  queue_.assign(steps.begin(), steps.end());
  state_.steps_queued = static_cast<int>(queue_.size());
  state_.standing_still = !in_step_ && queue_.empty();
}

void KinematicRobot::stop_walking() {
  queue_.clear();
  state_.steps_queued = 0;
  state_.standing_still = !in_step_;
}

void KinematicRobot::step(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("KinematicRobot::step: dt must be > 0, got " + std::to_string(dt));
  state_.t_s += dt;
  // Neck, arm, gripper: toward their targets at the velocity limits.
  for (int i = 0; i < 2; ++i) {
    const double before = state_.q_neck[i];
    state_.q_neck[i] = move_toward(before, neck_target_[i], robot_.neck.joints[i].max_velocity_rad_s * dt);
    state_.qd_neck[i] = (state_.q_neck[i] - before) / dt;
  }
  for (int i = 0; i < 6; ++i)
    state_.q_arm[i] = move_toward(state_.q_arm[i], arm_target_[i], robot_.right_arm.joints[i].max_velocity_rad_s * dt);
  double gripper_goal = gripper_target_;
  if (opt_.contact_opening_m) gripper_goal = std::max(gripper_goal, opt_.contact_opening_m(state_));
  state_.gripper_opening_m = move_toward(state_.gripper_opening_m, gripper_goal, robot_.gripper.max_velocity_rad_s * dt);

  // Walking: one step at a time along its arc, smooth (zero velocity at both ends).
  if (!in_step_ && !queue_.empty()) {
    if (pause_left_ > 0) {
      pause_left_ -= dt;
    } else {
      current_ = queue_.front();
      queue_.pop_front();
      in_step_ = true;
      step_t_ = 0.0;
      X_WB_step0_ = state_.X_WB;
    }
  }
  if (in_step_) {
    step_t_ += dt;
    const double u = std::min(1.0, step_t_ / opt_.step_duration_s);
    const double smooth = u * u * (3.0 - 2.0 * u);
    state_.X_WB = X_WB_step0_ * step_displacement(current_, smooth);
    // The right foot swings first, but the left one leads a step to the left.
    const bool left_first = current_.lateral_m > 0;
    state_.phase = (u < 0.5) != left_first ? SupportPhase::kLeftSupport : SupportPhase::kRightSupport;
    if (u >= 1.0) {
      in_step_ = false;
      ++state_.steps_done;
      state_.phase = SupportPhase::kDouble;
      pause_left_ = opt_.step_pause_s;
    }
  }
  state_.steps_queued = static_cast<int>(queue_.size());
  state_.standing_still = !in_step_ && queue_.empty();
}

}  // namespace vgrasp::control

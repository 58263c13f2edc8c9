// The behaviour's reach, close and lift: straight-line arm paths on one IK branch (see behaviour.hpp).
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

bool Behaviour::arm_at(const RobotState& rs, const Vec6d& q) const { return inf_norm(rs.q_arm - q) <= cfg_.grasp.arm_tol_rad; }

void Behaviour::reach_tick(const RobotState& rs) {
  const auto& d = *decision_;
  if (t_ - state_since_ > cfg_.grasp.phase_timeout_s) {
    set_state(BehaviourState::kFailed, fmt::format("{} did not complete within grasp.phase_timeout_s = {:.1f} s (arm error {:.4f} rad)",
                                                   to_string(state_), cfg_.grasp.phase_timeout_s,
                                                   inf_norm(rs.q_arm - (reach_phase_ == 0 ? d.q_pregrasp : d.q_grasp))));
    return;
  }
  if (state_ == BehaviourState::kReach) {
    if (reach_phase_ == 0 && arm_at(rs, d.q_pregrasp)) {
      // Pre-grasp to grasp along the approach axis (a straight line, 1 cm waypoints, each
      // IK-solved from the previous one), so the hand does not sweep into the box.
      reach_phase_ = 1;
      state_since_ = t_;
      approach_path_ = straight_line_path(d.target.X_BG_pregrasp, d.target.X_BG, d.q_pregrasp,
                                          cfg_.grasp.options.limit_margin_rad);
      if (approach_path_.empty()) approach_path_ = {d.q_grasp};  // cannot happen: decide() built the same path
      approach_index_ = 0;
      robot_.command_arm(approach_path_.front());
      log::info("behaviour: pre-grasp reached; approach the grasp point along {} waypoints", approach_path_.size());
      if (log_) log_->write(merged("command", json{{"command", "arm"}, {"q_rad", vec(approach_path_.front())}, {"target", "approach"}}));
    } else if (reach_phase_ == 1 && approach_index_ + 1 < approach_path_.size()) {
      // Next waypoint only once this one is reached to within arm_tol: a looser tolerance
      // lets the arm lag, and its joints (each at its own speed) bow the hand off the
      // straight line by centimetres, into the box's face (found by the trials).
      if (inf_norm(rs.q_arm - approach_path_[approach_index_]) <= cfg_.grasp.arm_tol_rad) {
        ++approach_index_;
        robot_.command_arm(approach_path_[approach_index_]);
      }
    } else if (reach_phase_ == 1 && arm_at(rs, d.q_grasp)) {
      // Verify before closing: the decision was IK-verified and the measured arm is there.
      const Pose X_BG = control::forward_kinematics(desc_.right_arm, rs.q_arm);
      const double err = (X_BG.translation() - d.target.X_BG.translation()).norm();
      if (!d.graspable || d.status != control::IkStatus::kSolved || err > cfg_.grasp.position_tol_m) {
        set_state(BehaviourState::kFailed, fmt::format("grasp not verified (graspable {}, gripper {:.4f} m from the grasp point): gripper stays open",
                                                       d.graspable, err));
        return;
      }
      const double close_to = cfg_.box.width_m - cfg_.grasp.squeeze_m;
      robot_.command_gripper(close_to);
      closed_commanded_ = true;
      gripper_prev_ = rs.gripper_opening_m;
      gripper_still_since_ = t_;
      if (log_) log_->write(merged("command", json{{"command", "gripper"}, {"opening_m", close_to}, {"grasp_point_error_m", err}}));
      set_state(BehaviourState::kClose, fmt::format("at the grasp point (FK error {:.4f} m); close the gripper to {:.3f} m", err, close_to));
    }
    return;
  }
  if (state_ == BehaviourState::kClose) {
    if (std::abs(rs.gripper_opening_m - gripper_prev_) > 1e-5) {
      gripper_prev_ = rs.gripper_opening_m;
      gripper_still_since_ = t_;
      return;
    }
    if (t_ - gripper_still_since_ < 0.2) return;
    if (rs.gripper_opening_m > cfg_.box.width_m + cfg_.grasp.grip_tol_m) return;  // still closing (timeout catches a stall)
    approach_path_ = straight_line_path(d.target.X_BG, lift_pose(d), rs.q_arm);
    if (approach_path_.empty()) approach_path_ = {q_lift_};
    q_lift_ = approach_path_.back();
    approach_index_ = 0;
    robot_.command_arm(approach_path_.front());
    if (log_) log_->write(merged("command", json{{"command", "arm"}, {"q_rad", vec(q_lift_)}, {"target", "lift"}}));
    set_state(BehaviourState::kLift, fmt::format("gripper closed at {:.4f} m; lift {:.3f} m", rs.gripper_opening_m, cfg_.grasp.lift_height_m));
    return;
  }
  if (state_ == BehaviourState::kLift) {
    if (approach_index_ + 1 < approach_path_.size()) {
      if (inf_norm(rs.q_arm - approach_path_[approach_index_]) <= 3 * cfg_.grasp.arm_tol_rad)
        robot_.command_arm(approach_path_[++approach_index_]);
    } else if (arm_at(rs, q_lift_)) {
      set_state(BehaviourState::kDone, "object grasped and lifted");
    }
  }
}

namespace {
constexpr double kMaxWaypointJumpRad = 0.3;
}  // namespace

Pose Behaviour::lift_pose(const control::GraspDecision& d) const {
  Pose X_BG_lift = d.target.X_BG;
  X_BG_lift.translation().z() += cfg_.grasp.lift_height_m;
  return X_BG_lift;
}

std::vector<Vec6d> Behaviour::straight_line_path(const Pose& X_from, const Pose& X_to, const Vec6d& q_from,
                                                 double final_margin_rad) const {
  // Each waypoint from the previous one by damped least squares: a fresh analytic IK could
  // pick another branch at the end and swing the whole arm through the box (found by the
  // trials: the wrist swept the box's face between the last two waypoints).
  std::vector<Vec6d> path;
  const Vec3 p0 = X_from.translation(), p1 = X_to.translation();
  const int n = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / 0.01)));
  path.reserve(static_cast<std::size_t>(n));
  control::IkOptions o;
  o.limit_margin_rad = 0.0;
  o.position_tol_m = 1e-5;
  o.rotation_tol_rad = 1e-4;
  Vec6d seed = q_from;
  for (int k = 1; k <= n; ++k) {
    Pose X = X_to;
    X.translation() = p0 + (p1 - p0) * (static_cast<double>(k) / n);
    if (k == n) o.limit_margin_rad = final_margin_rad;
    const auto ik = control::solve_ik_dls(desc_.right_arm, X, seed, o);
    if (ik.status != control::IkStatus::kSolved) return {};
    // A waypoint 1 cm on needs a few degrees per joint; a large jump means the solver
    // left the branch (e.g. pushed off a joint limit by the final margin), and the arm
    // would swing between the two waypoints (found by the trials: through the box).
    if ((ik.q.head<6>() - seed).cwiseAbs().maxCoeff() > kMaxWaypointJumpRad) return {};
    seed = ik.q.head<6>();
    path.push_back(seed);
  }
  return path;
}

}  // namespace vgrasp::control_client

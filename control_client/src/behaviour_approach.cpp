// The behaviour's approach: the stand point, step planning with the table and arm guards, the grasp decision (see behaviour.hpp).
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

Pose Behaviour::face_pose(const Pose& X_BO) const {
  Pose X_BF = X_BO;
  X_BF.translation() = X_BO * cfg_.p_OF_face;
  return X_BF;
}

Behaviour::StepPlan Behaviour::plan_step(const Pose& X_BO) const {
  StepPlan plan;
  const Pose X_BF = face_pose(X_BO);
  const Vec3 p_box = X_BF * Vec3(0, 0, -0.5 * cfg_.box.depth_m);
  Vec2 a = (-X_BF.linear().col(2)).head<2>();  // approach direction on the ground
  if (a.norm() < 1e-3) a = p_box.head<2>();
  a.normalize();
  // Far away the face normal of a small marker is noisy (and may be the mirrored planar
  // solution): blend it with the line of sight, trusting it fully only when close.
  const double d_box = p_box.head<2>().norm();
  if (d_box > 1e-3 && cfg_.walk.normal_trust_far_m > cfg_.walk.normal_trust_near_m) {
    const double w = std::clamp((cfg_.walk.normal_trust_far_m - d_box) /
                                    (cfg_.walk.normal_trust_far_m - cfg_.walk.normal_trust_near_m), 0.0, 1.0);
    const Vec2 blended = w * a + (1.0 - w) * p_box.head<2>() / d_box;
    if (blended.norm() > 1e-3) a = blended.normalized();
  }
  const double psi = std::atan2(a.y(), a.x());
  const Eigen::Rotation2Dd R(psi);
  plan.p_goal = p_box.head<2>() - R * Vec2(cfg_.grasp.stand_x_m, cfg_.grasp.stand_y_m);
  plan.heading_error_rad = psi;
  const double dist = plan.p_goal.norm();
  // Found by the trials: from 1-2.5 m away the last arcs can arrive with the box ahead
  // instead of to the right (about 30 degrees off), where the arm cannot reach it. Once
  // turning, it goes on turning within two steps of the stand point: after a back arc the
  // arc planner's next forward arc, towards an aim point beside the line, undid the turn
  // until the corrective steps were spent (seen 35-66 degrees off).
  const bool at_stand_point = dist < cfg_.grasp.arrive_tol_m;
  if (at_stand_point && std::abs(psi) <= cfg_.grasp.arrive_tol_rad) {
    plan.arrived = true;
    return plan;
  }
  if ((at_stand_point || (turning_ && dist <= 2.0 * cfg_.walk.max_step_m + cfg_.grasp.arrive_tol_m)) &&
      std::abs(psi) > cfg_.grasp.arrive_tol_rad) {
    plan.fine = turn_step(X_BF, plan.p_goal, psi);
    if (plan.fine || at_stand_point) {  // off the stand point with no turning step: the arcs below
      plan.misaligned = true;
      return plan;
    }
  }
  // Aim at a point behind the stand point on the approach line while far, so the arc
  // arrives roughly facing the box (turning on the spot takes two corrective arcs).
  Vec2 aim = plan.p_goal - R * Vec2(std::min(0.5 * dist, 0.3), 0.0);
  if (aim.x() < cfg_.walk.min_step_m) aim = plan.p_goal;
  if (aim.x() < cfg_.walk.min_step_m) {
    plan.behind = true;
    if (dist <= cfg_.walk.fine_zone_m) plan.fine = fine_step(X_BF, plan.p_goal, psi);
    return plan;
  }
  double r = control::turn_radius_through(aim);
  if (std::isfinite(r) && std::abs(r) < cfg_.walk.min_turn_radius_m) r = std::copysign(cfg_.walk.min_turn_radius_m, r);
  const double length = std::clamp(control::arc_length_to(aim), cfg_.walk.min_step_m, cfg_.walk.max_step_m);
  plan.step = StepCommand{length, r};
  // The table: never end a step with the body nearer the face plane than min_face_distance
  // (within a table's width of the box) — the box stands at the table's front edge.
  const Vec2 p_end = control::step_displacement(plan.step).translation().head<2>();
  if (!clear_of_table(X_BF, p_end) || !arm_clear_while_stepping(X_BF, plan.step) ||
      !clear_of_remembered_tables(X_BF, plan.step))
    plan.blocked = true;
  // Walked past it: the box is no longer ahead of the body (no forward arc gets there).
  if (p_box.x() < 0.5 * cfg_.grasp.stand_x_m) plan.blocked = true;
  if (plan.blocked && dist <= cfg_.walk.fine_zone_m) plan.fine = fine_step(X_BF, plan.p_goal, psi);
  return plan;
}

bool Behaviour::arm_clear_while_stepping(const Pose& X_BF, const StepCommand& step) const {
  // The arm as it is now, carried by the body through the step — including the sway of
  // the walking generator's CoM over the support feet — must stay
  // off the table top (the box's bottom face, behind the marked face within the table's
  // half width). Found by the trials: the resting forearm hit the table's front edge while
  // the body turned beside it.
  // Only near the box: the arm reaches < 0.6 m from the pelvis, and farther away the
  // estimated face normal is too uncertain to place the table by (a demo run refused a
  // step 0.8 m away on a normal 27° off).
  const Pose X_end = control::step_displacement(step);
  if ((X_BF.translation().head<2>() - X_end.translation().head<2>()).norm() > 0.7 &&
      X_BF.translation().head<2>().norm() > 0.7)
    return true;
  control::ChainFrames f;
  control::chain_frames(desc_.right_arm, q_arm_now_, f);
  const Pose X_OB = X_BF.inverse();
  // Sampled at four points along the step and up to 0.7 A to either side of each (a
  // narrower model of the sway, the CoM over the left foot at a third of the step and the
  // right at two thirds, missed a contact in the trials).
  const double sway = 0.7 * cfg_.walk.foot_lateral_m;
  for (const double u : {0.25, 0.5, 0.75, 1.0})
    for (const double side : {-sway, 0.0, sway}) {
      Pose X = control::step_displacement(step, u);
      X.translation() += X.linear() * Vec3(0.0, side, 0.0);
      for (int i = 1; i <= f.n; ++i) {
        const Vec3 p_O = X_OB * (X * f.X_Bi[i].translation());
        if (within_table_top(p_O) && std::abs(p_O.x()) < cfg_.walk.table_half_width_m) return false;
      }
    }
  return true;
}

bool Behaviour::clear_of_remembered_tables(const Pose& X_BF_current, const StepCommand& step) const {
  const Vec2 p_end = control::step_displacement(step).translation().head<2>();
  for (const Pose& X_WF : remembered_tables_W_) {
    const Pose X_BF = X_WB_now_.inverse() * X_WF;
    // The current target's own table (found again after a detour to another square): its
    // newer estimate is checked already, and the old one, from another frame and before
    // the detour's odometry, would only shift the same table by a few centimetres.
    if ((X_BF.translation() - X_BF_current.translation()).norm() < cfg_.behaviour.jump_gate_m) continue;
    if (!clear_of_table(X_BF, p_end) || !arm_clear_while_stepping(X_BF, step)) return false;
  }
  return true;
}

bool Behaviour::within_table_top(const Vec3& p_O) const {
  // Behind the marked face and below the box's bottom face (the table top), with clearance.
  const double c = cfg_.grasp.table_clearance_m;
  return p_O.z() < c && p_O.y() < -0.5 * cfg_.box.height_m + c;
}

bool Behaviour::clear_of_table(const Pose& X_BF, const Vec2& p_end) const {
  const Vec2 n_face = X_BF.linear().col(2).head<2>().normalized();  // out of the face, towards the robot
  const Vec2 rel = Vec2(p_end - X_BF.translation().head<2>());      // from the face (the table's front edge)
  const double in_front = rel.dot(n_face), beside = std::abs(rel.dot(Vec2(-n_face.y(), n_face.x())));
  return !(in_front < cfg_.walk.min_face_distance_m && beside < cfg_.walk.table_half_width_m);
}

std::optional<StepCommand> Behaviour::fine_step(const Pose& X_BF, const Vec2& p_goal, double psi) const {
  // One straight (or gently turning) step forward or back, then sideways, towards the
  // stand point; the longest forward part whose end keeps the body off the table.
  const auto& w = cfg_.walk;
  for (double L = std::clamp(p_goal.x(), -w.max_back_step_m, w.max_step_m); L >= -w.max_back_step_m - 1e-9; L -= 0.02) {
    StepCommand s;
    s.length_m = std::abs(L) < 1e-9 ? 0.0 : L;
    if (L >= w.min_step_m) {  // turn towards the approach heading while stepping forward
      const double turn = std::clamp(psi, -L / w.min_turn_radius_m, L / w.min_turn_radius_m);
      if (std::abs(turn) > 1e-3) s.turn_radius_m = -L / turn;
    }
    const Pose X_end = control::step_displacement(s);
    const Vec3 rem = X_end.inverse() * Vec3(p_goal.x(), p_goal.y(), 0.0);
    s.lateral_m = std::clamp(rem.y(), -w.max_side_step_m, w.max_side_step_m);
    if (std::abs(s.lateral_m) < w.min_step_m) s.lateral_m = 0.0;
    if (std::abs(s.length_m) < w.min_step_m && s.lateral_m == 0.0) continue;  // nothing worth a step
    if (clear_of_table(X_BF, control::step_displacement(s).translation().head<2>()) &&
        arm_clear_while_stepping(X_BF, s) && clear_of_remembered_tables(X_BF, s))
      return s;
  }
  return std::nullopt;
}

std::optional<StepCommand> Behaviour::turn_step(const Pose& X_BF, const Vec2& p_goal, double psi) const {
  const auto& w = cfg_.walk;
  const double w_heading = cfg_.grasp.arrive_tol_m / cfg_.grasp.arrive_tol_rad;  // metres per radian
  // An arc of length L turning by theta (towards the remaining heading error, as far as
  // the tightest radius allows); L = 0 is a side step only.
  auto arc = [&](double L, double remaining) {
    StepCommand s;
    s.length_m = L;
    const double theta = std::clamp(remaining, -std::abs(L) / w.min_turn_radius_m, std::abs(L) / w.min_turn_radius_m);
    if (std::abs(theta) > 1e-4) s.turn_radius_m = -L / theta;
    return s;
  };
  auto turned = [](const Pose& X) { return std::atan2(X.linear()(1, 0), X.linear()(0, 0)); };
  // The error left at the pose X (in B now) against the stand pose (p_goal, psi).
  auto cost = [&](const Pose& X) {
    const Vec3 rem = X.inverse() * Vec3(p_goal.x(), p_goal.y(), 0.0);
    return rem.head<2>().norm() + w_heading * std::abs(std::remainder(psi - turned(X), 2.0 * M_PI));
  };
  std::vector<double> lengths{0.0};
  for (double L = w.min_step_m; L <= w.max_step_m + 1e-9; L += 0.02) lengths.push_back(L);
  for (double L = -w.min_step_m; L >= -w.max_back_step_m - 1e-9; L -= 0.02) lengths.push_back(L);
  struct Pair {
    double cost;
    StepCommand first, second;
  };
  std::vector<Pair> pairs;
  for (const double L1 : lengths) {
    if (L1 == 0.0) continue;
    const StepCommand s1 = arc(L1, psi);
    const Pose X1 = control::step_displacement(s1);
    for (const double L2 : lengths) {
      if (L2 != 0.0 && (L2 > 0) == (L1 > 0)) continue;  // the return arc goes the other way
      StepCommand s2 = arc(L2, std::remainder(psi - turned(X1), 2.0 * M_PI));
      const Pose X12 = X1 * control::step_displacement(s2);
      const Vec3 rem = X12.inverse() * Vec3(p_goal.x(), p_goal.y(), 0.0);
      s2.lateral_m = std::clamp(rem.y(), -w.max_side_step_m, w.max_side_step_m);
      if (std::abs(s2.lateral_m) < w.min_step_m) s2.lateral_m = 0.0;
      if (L2 == 0.0 && s2.lateral_m == 0.0) s2 = StepCommand{};
      pairs.push_back({cost(X1 * control::step_displacement(s2)), s1, s2});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.cost < b.cost; });
  const double now = cost(Pose::Identity());
  for (const Pair& p : pairs) {
    if (p.cost > now - 0.25 * cfg_.grasp.arrive_tol_m) break;  // not worth two steps
    if (!clear_of_table(X_BF, control::step_displacement(p.first).translation().head<2>()) ||
        !arm_clear_while_stepping(X_BF, p.first) || !clear_of_remembered_tables(X_BF, p.first))
      continue;
    // The return arc from where the first one ends (the face seen from there).
    const Pose X_B1F = control::step_displacement(p.first).inverse() * X_BF;
    if (p.second.length_m != 0.0 || p.second.lateral_m != 0.0)
      if (!clear_of_table(X_B1F, control::step_displacement(p.second).translation().head<2>()) ||
          !arm_clear_while_stepping(X_B1F, p.second))
        continue;
    return p.first;
  }
  return std::nullopt;
}

control::GraspDecision Behaviour::decide(const Pose& X_BO, const Vec6d& q_seed, Vec6d* q_lift) const {
  control::GraspDecision d = control::decide_grasp(desc_, face_pose(X_BO), cfg_.box, q_seed, cfg_.grasp.options);
  if (!d.graspable) return d;
  // The arm must pass above the table top (the box's bottom face) wherever it is over the
  // table (behind the marked face), and outside the box but for the fingers: at pre-grasp,
  // grasp and on the straight line between.
  const Pose X_OB = face_pose(X_BO).inverse();
  const double bc = cfg_.grasp.box_clearance_m;
  struct Hit {
    int link = 0;
    bool box = false;
  };
  auto clear = [&](const Vec6d& q) -> Hit {
    control::ChainFrames f;
    control::chain_frames(desc_.right_arm, q, f);
    const Vec3 p_tool = f.X_BT.translation();
    for (int i = 0; i < f.n; ++i) {
      const Vec3 a = f.X_Bi[i].translation(), b = f.X_Bi[i + 1].translation();
      const int n = std::max(10, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
      for (int k = 0; k <= n; ++k) {
        const Vec3 p_B = a + (b - a) * (static_cast<double>(k) / n);
        const Vec3 p_O = X_OB * p_B;
        if (within_table_top(p_O)) return {i + 1, false};
        // The box's centre is half its depth behind the face (frame O's axes).
        if ((p_B - p_tool).norm() >= cfg_.grasp.finger_length_m && std::abs(p_O.x()) < 0.5 * cfg_.box.width_m + bc &&
            std::abs(p_O.y()) < 0.5 * cfg_.box.height_m + bc && std::abs(p_O.z() + 0.5 * cfg_.box.depth_m) < 0.5 * cfg_.box.depth_m + bc)
          return {i + 1, true};
      }
    }
    return {};
  };
  std::vector<Vec6d> path = straight_line_path(d.target.X_BG_pregrasp, d.target.X_BG, d.q_pregrasp,
                                               cfg_.grasp.options.limit_margin_rad);
  if (path.empty()) {
    d.graspable = false;
    d.reason = "no straight approach from the pre-grasp to the grasp inside the arm's joint limits";
    return d;
  }
  d.q_grasp = path.back();  // the grasp on the branch the approach follows
  // A grasp includes its lift: a box held at the grasp point but not liftable is no grasp
  // (under physics it stays on the table), so the robot walks on as for any other
  // unreachable grasp.
  const std::vector<Vec6d> lift = straight_line_path(d.target.X_BG, lift_pose(d), d.q_grasp);
  if (lift.empty()) {
    d.graspable = false;
    d.reason = fmt::format("no straight lift of {:.3f} m from the grasp inside the arm's joint limits", cfg_.grasp.lift_height_m);
    return d;
  }
  if (q_lift) *q_lift = lift.back();
  path.push_back(d.q_pregrasp);
  const std::size_t approach_samples = path.size();
  // And the move from the arm's pose now to the pre-grasp, as a position-controlled arm
  // makes it: every joint towards its target at its own velocity limit (50 Hz samples).
  {
    Vec6d q = q_seed;
    for (int it = 0; it < 2000 && (q - d.q_pregrasp).cwiseAbs().maxCoeff() > 1e-6; ++it) {
      for (int i = 0; i < 6; ++i) {
        const double step = desc_.right_arm.joints[static_cast<std::size_t>(i)].max_velocity_rad_s * 0.02;
        q[i] += std::clamp(d.q_pregrasp[i] - q[i], -step, step);
      }
      path.push_back(q);
    }
  }
  for (std::size_t k = 0; k < path.size(); ++k)
    if (const Hit hit = clear(path[k]); hit.link != 0) {
      const char* where = k < approach_samples ? "between pre-grasp and grasp" : "on the way to the pre-grasp";
      d.graspable = false;
      d.reason = hit.box ? fmt::format("the arm (link {}) would pass within {:.0f} mm of the box {}", hit.link, bc * 1000, where)
                         : fmt::format("the arm would pass below the table top (link {}) {}", hit.link, where);
      return d;
    }
  return d;
}

void Behaviour::approach_tick(const RobotState& rs) {
  const bool continuous = cfg_.walk.mode == WalkMode::kContinuous;
  const bool boundary = rs.steps_done != steps_done_seen_;
  if (boundary) {
    steps_done_seen_ = rs.steps_done;
    boundary_planned_ = false;
  }
  // Continuous: replan at each step boundary from the newest observation, without stopping.
  if (continuous && !rs.standing_still && !stop_requested_ && !boundary_planned_ && rs.steps_queued <= 1 &&
      last_obs_t_ > t_ - 0.1) {
    const Pose X_BO = rs.X_WB.inverse() * *X_WO_;
    const StepPlan plan = plan_step(X_BO);
    boundary_planned_ = true;
    const auto d = decide(X_BO, rs.q_arm);
    if (plan.arrived || plan.misaligned || plan.behind || plan.blocked || d.graspable ||
        steps_commanded_ >= cfg_.walk.max_steps) {
      robot_.stop_walking();
      stop_requested_ = true;
      if (log_) log_->write(merged("command", json{{"command", "stop_walking"}, {"why", "stand point or graspable: stop and decide standing"}}));
      log::info("behaviour: stop walking to decide standing (arrived {}, graspable {})", plan.arrived, d.graspable);
    } else {
      command_steps({plan.step, plan.step}, fmt::format("continuous replan at step boundary: goal ({:.3f}, {:.3f}) m in B",
                                                        plan.p_goal.x(), plan.p_goal.y()));
    }
    return;
  }
  if (!rs.standing_still) return;
  if (averaging_.size() < static_cast<std::size_t>(cfg_.behaviour.observations_per_decision)) return;

  // Standing, settled, N observations: decide (Sec. 6.2).
  Vec3 p = Vec3::Zero();
  for (const Pose& X : averaging_) p += X.translation();
  Pose X_BO = averaging_.back();
  X_BO.translation() = p / static_cast<double>(averaging_.size());
  averaging_.clear();
  stop_requested_ = false;

  Vec6d q_lift = Vec6d::Zero();
  control::GraspDecision d = decide(X_BO, rs.q_arm, &q_lift);
  const StepPlan plan = plan_step(X_BO);
  if (log_) {
    json j = base("decision");
    j["X_BO"] = pose_json(X_BO);
    j["graspable"] = d.graspable;
    j["ik_status"] = control::to_string(d.status);
    j["reason"] = d.reason;
    j["stand_goal_B_m"] = vec(plan.p_goal);
    j["heading_error_rad"] = plan.heading_error_rad;
    j["steps_so_far"] = steps_commanded_;
    log_->write(j);
  }
  log::info("behaviour: decision: X_BO p = [{:.3f}, {:.3f}, {:.3f}] m, graspable {} ({}), stand goal ({:.3f}, {:.3f}) m",
            X_BO.translation().x(), X_BO.translation().y(), X_BO.translation().z(), d.graspable,
            d.graspable ? "IK verified" : d.reason, plan.p_goal.x(), plan.p_goal.y());
  if (d.graspable) {
    decision_ = d;
    reach_phase_ = 0;
    q_lift_ = q_lift;  // verified by decide(), so LIFT never commands an unverified motion
    robot_.note_verified_grasp(d.q_grasp, std::min(desc_.gripper.max_rad, d.target.opening_m + 0.01));
    robot_.command_gripper(std::min(desc_.gripper.max_rad, d.target.opening_m + 0.01));
    robot_.command_arm(d.q_pregrasp);
    if (log_) {
      log_->write(merged("command", json{{"command", "gripper"}, {"opening_m", std::min(desc_.gripper.max_rad, d.target.opening_m + 0.01)}}));
      log_->write(merged("command", json{{"command", "arm"}, {"q_rad", vec(d.q_pregrasp)}, {"target", "pre-grasp"}}));
    }
    set_state(BehaviourState::kReach, "graspable: IK verified the grasp and pre-grasp inside the limits; reach pre-grasp");
    return;
  }
  if (plan.arrived) {
    set_state(BehaviourState::kUnreachable,
              fmt::format("standing in front of the object at the stand point, but no grasp: {}", d.reason));
    return;
  }
  if (plan.misaligned) {
    const double off_deg = control::rad2deg(plan.heading_error_rad);
    if (plan.fine && fine_steps_ < cfg_.walk.max_fine_steps) {
      ++fine_steps_;
      turning_ = true;
      command_steps({*plan.fine}, fmt::format("turning step {} of at most {} (corrective): {:.3f} m from the stand point and "
                                              "{:.1f} deg off its heading: {}", fine_steps_, cfg_.walk.max_fine_steps,
                                              plan.p_goal.norm(), off_deg, d.reason));
      boundary_planned_ = true;
      return;
    }
    set_state(BehaviourState::kUnreachable,
              fmt::format("standing in front of the object at the stand point, {:.1f} deg off its heading, and no turning "
                          "step left or possible ({} of {} taken); no grasp: {}", off_deg, fine_steps_,
                          cfg_.walk.max_fine_steps, d.reason));
    return;
  }
  if ((plan.blocked || plan.behind) && plan.fine && fine_steps_ < cfg_.walk.max_fine_steps) {
    ++fine_steps_;
    command_steps({*plan.fine}, fmt::format("corrective step {} of at most {} towards stand point ({:.3f}, {:.3f}) m "
                                            "(no forward arc: it is {}): {}", fine_steps_, cfg_.walk.max_fine_steps,
                                            plan.p_goal.x(), plan.p_goal.y(),
                                            plan.behind ? "beside or behind the body" : "too near the table", d.reason));
    boundary_planned_ = true;
    return;
  }
  if (plan.blocked) {
    set_state(BehaviourState::kUnreachable,
              fmt::format("the next step would bring the body within {:.2f} m of the box's face (the table){} or the "
                          "box is no longer ahead; no grasp: {}", cfg_.walk.min_face_distance_m,
                          remembered_tables_W_.empty() ? "" : " or of an earlier target's table", d.reason));
    return;
  }
  if (plan.behind) {
    set_state(BehaviourState::kUnreachable,
              fmt::format("stand point ({:.3f}, {:.3f}) m is not ahead and no corrective step is left or possible "
                          "({} of {} taken); no grasp: {}", plan.p_goal.x(), plan.p_goal.y(), fine_steps_,
                          cfg_.walk.max_fine_steps, d.reason));
    return;
  }
  if (steps_commanded_ >= cfg_.walk.max_steps) {
    set_state(BehaviourState::kUnreachable, fmt::format("walking.max_steps = {} reached; no grasp: {}", cfg_.walk.max_steps, d.reason));
    return;
  }
  if (continuous)
    command_steps({plan.step, plan.step}, "continuous: start walking towards the stand point");
  else
    command_steps({plan.step}, fmt::format("single step towards stand point ({:.3f}, {:.3f}) m: {}", plan.p_goal.x(),
                                           plan.p_goal.y(), d.reason));
  boundary_planned_ = true;  // this plan covers the coming step
}

}  // namespace vgrasp::control_client

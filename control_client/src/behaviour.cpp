// The reach-and-grasp state machine (see behaviour.hpp).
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

namespace vgrasp::control_client {

using nlohmann::json;

const char* to_string(BehaviourState s) {
  switch (s) {
    case BehaviourState::kWaitTarget: return "WAIT_TARGET";
    case BehaviourState::kTrack: return "TRACK";
    case BehaviourState::kApproach: return "APPROACH";
    case BehaviourState::kSearch: return "SEARCH";
    case BehaviourState::kReach: return "REACH";
    case BehaviourState::kClose: return "CLOSE";
    case BehaviourState::kLift: return "LIFT";
    case BehaviourState::kDone: return "DONE";
    case BehaviourState::kUnreachable: return "UNREACHABLE";
    case BehaviourState::kLost: return "LOST";
    case BehaviourState::kFailed: return "FAILED";
  }
  return "?";
}

bool is_final(BehaviourState s) {
  return s == BehaviourState::kDone || s == BehaviourState::kUnreachable || s == BehaviourState::kLost ||
         s == BehaviourState::kFailed;
}

void RunLog::write(const json& line) {
  ++lines_;
  if (out_) *out_ << line.dump() << '\n';
}

namespace {
json vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}
json pose_json(const Pose& X) {
  const Vec3 p = X.translation();
  const Vec3 r = rotation_log(X.linear());
  return json{{"p_m", {p.x(), p.y(), p.z()}}, {"rvec_rad", {r.x(), r.y(), r.z()}}};
}
double inf_norm(const Vec6d& v) { return v.cwiseAbs().maxCoeff(); }
}  // namespace

Behaviour::Behaviour(const control::RobotDescription& description, const ClientConfig& config, RobotInterface& robot,
                     RunLog* run_log)
    : desc_(description), cfg_(config), robot_(robot), log_(run_log) {
  cfg_.validate("control client configuration");
  averaging_.reserve(static_cast<std::size_t>(cfg_.behaviour.observations_per_decision));
  constexpr std::size_t kReserve = 60000;
  trace_.t_s.reserve(kReserve);
  trace_.p_W_pelvis.reserve(kReserve);
  trace_.gaze_t_s.reserve(kReserve);
  trace_.image_error.reserve(kReserve);
  trace_.qd_neck.reserve(kReserve);
  const RobotState rs = robot_.read();
  steps_done_seen_ = rs.steps_done;
  t_ = state_since_ = rs.t_s;
  log::info("behaviour: mode {}, generator {}, box {:.3f} x {:.3f} x {:.3f} m", to_string(cfg_.walk.mode),
            to_string(cfg_.walk.generator), cfg_.box.width_m, cfg_.box.height_m, cfg_.box.depth_m);
}

json Behaviour::base(const char* type) const { return json{{"t", t_}, {"type", type}}; }

json Behaviour::merged(const char* type, const json& extra) const {
  json j = base(type);
  j.update(extra);
  return j;
}

void Behaviour::set_state(BehaviourState s, const std::string& why) {
  if (s == state_) return;
  log::info("behaviour: {} -> {}: {}", to_string(state_), to_string(s), why);
  if (log_) {
    json j = base("state");
    j["from"] = to_string(state_);
    j["to"] = to_string(s);
    j["why"] = why;
    log_->write(j);
  }
  if ((s == BehaviourState::kTrack && state_ == BehaviourState::kWaitTarget) ||
      (s == BehaviourState::kApproach && state_ == BehaviourState::kTrack))
    last_step_t_ = t_;
  state_ = s;
  reason_ = why;
  state_since_ = t_;
}

void Behaviour::command_steps(const std::vector<StepCommand>& steps, const std::string& why) {
  robot_.command_steps(steps);
  last_step_t_ = t_;
  if (!steps.empty()) trace_.steps.push_back(steps[0]);
  steps_commanded_ += 1;  // steps beyond the first are a continuation and replaced at the boundary
  log::info("behaviour: command {} step(s): length {:.3f} m, r_c {:.3f} m, sideways {:.3f} m ({})", steps.size(),
            steps.empty() ? 0.0 : steps[0].length_m, steps.empty() ? 0.0 : steps[0].turn_radius_m,
            steps.empty() ? 0.0 : steps[0].lateral_m, why);
  if (log_) {
    json j = base("command");
    j["command"] = "steps";
    json a = json::array();
    for (const auto& s : steps)
      a.push_back({{"length_m", s.length_m},
                   {"turn_radius_m", std::isfinite(s.turn_radius_m) ? json(s.turn_radius_m) : json("inf")},
                   {"lateral_m", s.lateral_m}});
    j["steps"] = a;
    j["why"] = why;
    log_->write(j);
  }
}

void Behaviour::on_observation(const Observation& obs) {
  // The camera where it was when the frame was captured, not where it is now.
  history_.record(robot_.read());
  const RobotState rs = history_.at(obs.t_s);
  const Pose X_BO = control::object_in_pelvis(desc_, rs.q_neck[0], rs.q_neck[1], obs.X_CO);
  const Pose X_WO = rs.X_WB * X_BO;
  if (state_ == BehaviourState::kWaitTarget && cfg_.search.survey && survey_leg_ < 3) {
    // Surveying: every sighting is a candidate; the nearest (largest in the image) wins.
    const double range = obs.X_CO.translation().norm();
    if (survey_observations_++ == 0 || range < survey_best_range_m_) {
      survey_best_range_m_ = range;
      survey_best_X_WO_ = X_WO;
      survey_best_q_neck_ = rs.q_neck;
    }
    if (survey_leg_ == 0) {
      survey_leg_ = 1;
      survey_since_ = t_;
      log::info("behaviour: first sighting at {:.2f} m: survey the tilt range before committing", range);
    }
    return;
  }
  // Turning back to the nearest sighting: only what is seen from (nearly) there counts —
  // the neck angles, not a world pose, because the neck moved between capture and arrival.
  if (state_ == BehaviourState::kWaitTarget && survey_leg_ == 3 &&
      (rs.q_neck - survey_best_q_neck_).cwiseAbs().maxCoeff() > control::deg2rad(3.0))
    return;
  // Jump gate: the box does not move by itself; a marker far from the estimate is another
  // red object (or a wrong pose) unless nothing else has been seen for jump_reset_s.
  if (X_WO_ && (X_WO.translation() - X_WO_->translation()).norm() > cfg_.behaviour.jump_gate_m &&
      obs.t_s - last_obs_t_ < cfg_.behaviour.jump_reset_s) {
    if (jumps_rejected_++ == 0)
      log::warn("behaviour: observation {:.2f} m from the marker estimate ignored (jump gate {:.2f} m; counted, logged once)",
                (X_WO.translation() - X_WO_->translation()).norm(), cfg_.behaviour.jump_gate_m);
    return;
  }
  X_BO_last_ = X_BO;
  X_WO_ = X_WO;
  last_obs_t_ = obs.t_s;
  ++obs_count_;
  // Observations while standing settled feed the walking/grasp decision (single-step mode).
  if (state_ == BehaviourState::kApproach && rs.standing_still && standing_since_ >= 0 &&
      obs.t_s - standing_since_ >= cfg_.behaviour.settle_s &&
      averaging_.size() < static_cast<std::size_t>(cfg_.behaviour.observations_per_decision))
    averaging_.push_back(X_BO_last_);
}

void Behaviour::tick(double t_s) {
  const double dt = t_prev_ < 0 ? 1.0 / cfg_.behaviour.tick_hz : std::max(1e-6, t_s - t_prev_);
  t_prev_ = t_ = t_s;
  const RobotState rs = robot_.read();
  history_.record(rs);
  q_arm_now_ = rs.q_arm;
  const bool fresh = obs_count_ > 0 && t_ - last_obs_t_ <= cfg_.behaviour.freshness_s;

  if (rs.standing_still) {
    if (standing_since_ < 0) standing_since_ = t_;
  } else {
    standing_since_ = -1.0;
    averaging_.clear();
  }

  switch (state_) {
    case BehaviourState::kWaitTarget:
      if (survey_leg_ >= 1 && survey_leg_ <= 3) {
        survey_tick(rs, dt);
        if (survey_leg_ < 4 || !fresh) break;
      }
      if (fresh) {
        set_state(BehaviourState::kTrack, "marker observed");
        break;
      }
      search_tick(rs, dt);  // look around while waiting (no timeout: the target may appear later)
      break;
    case BehaviourState::kTrack:
    case BehaviourState::kApproach:
      if (!fresh) {
        resume_state_ = state_;
        if (!rs.standing_still) robot_.stop_walking();
        if (log_ && !rs.standing_still) log_->write(merged("command", json{{"command", "stop_walking"}}));
        search_dir_ = X_BO_last_.translation().y() >= 0 ? 1.0 : -1.0;
        set_state(BehaviourState::kSearch, fmt::format("no observation for {:.2f} s: stop walking (the current step finishes), hold, search",
                                                       t_ - last_obs_t_));
        break;
      }
      gaze_tick(rs, dt);
      if (state_ == BehaviourState::kTrack) {
        const Pose X_CO_pred = control::camera_in_pelvis(desc_, rs.q_neck[0], rs.q_neck[1]).inverse() * rs.X_WB.inverse() * *X_WO_;
        const Vec3 p = X_CO_pred.translation();
        const Vec2 s(p.x() / p.z(), p.y() / p.z());
        if (s.norm() < cfg_.behaviour.centred_tol || t_ - state_since_ > cfg_.behaviour.track_max_s) {
          set_state(BehaviourState::kApproach,
                    s.norm() < cfg_.behaviour.centred_tol
                        ? fmt::format("marker centred (|s| = {:.3f}); approach", s.norm())
                        : fmt::format("marker not centred after {:.1f} s (|s| = {:.3f}, neck at a limit?); approach anyway",
                                      cfg_.behaviour.track_max_s, s.norm()));
          averaging_.clear();
        }
      } else {
        approach_tick(rs);
      }
      break;
    case BehaviourState::kSearch:
      if (fresh) {
        averaging_.clear();
        set_state(resume_state_, "marker found again; resume");
        break;
      }
      // Flapping between APPROACH and SEARCH (seen now and then, never long enough to take
      // a step) counts as searching since the last step.
      if (t_ - state_since_ > cfg_.search.timeout_s ||
          ((resume_state_ == BehaviourState::kApproach || resume_state_ == BehaviourState::kTrack) &&
           t_ - last_step_t_ > cfg_.search.timeout_s)) {
        // Lost at the stand point (the camera cannot see a box that is too high or too low
        // from there): the last estimate says whether the arm could have grasped it.
        if (resume_state_ == BehaviourState::kApproach && X_WO_) {
          const Pose X_BO = rs.X_WB.inverse() * *X_WO_;
          const StepPlan plan = plan_step(X_BO);
          const auto d = decide(X_BO, rs.q_arm);
          if (plan.p_goal.norm() <= 2.0 * cfg_.walk.max_step_m + cfg_.grasp.arrive_tol_m && !d.graspable) {
            set_state(BehaviourState::kUnreachable,
                      fmt::format("lost sight of the object {:.2f} m from the stand point (out of the camera's view from here); "
                                  "by the last estimate no grasp: {}", plan.p_goal.norm(), d.reason));
            break;
          }
        }
        set_state(BehaviourState::kLost, fmt::format("marker not found within search.timeout_s = {:.1f} s", cfg_.search.timeout_s));
        break;
      }
      search_tick(rs, dt);
      break;
    case BehaviourState::kReach:
    case BehaviourState::kClose:
    case BehaviourState::kLift:
      if (fresh) gaze_tick(rs, dt);
      reach_tick(rs);
      break;
    default:
      break;
  }
  trace_.t_s.push_back(t_);
  trace_.p_W_pelvis.push_back(rs.X_WB.translation().head<2>());
  prev_X_WB_ = rs.X_WB;
  have_prev_X_WB_ = true;
}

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
  if (dist < cfg_.grasp.arrive_tol_m) {
    plan.arrived = true;
    return plan;
  }
  // Aim at a point behind the stand point on the approach line while far, so the arc
  // arrives roughly facing the box (the robot cannot turn on the spot or side-step).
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
  if (!clear_of_table(X_BF, p_end) || !arm_clear_while_stepping(X_BF, plan.step)) plan.blocked = true;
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
        arm_clear_while_stepping(X_BF, s))
      return s;
  }
  return std::nullopt;
}

control::GraspDecision Behaviour::decide(const Pose& X_BO, const Vec6d& q_seed) const {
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
    if (plan.arrived || plan.behind || plan.blocked || d.graspable || steps_commanded_ >= cfg_.walk.max_steps) {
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

  control::GraspDecision d = decide(X_BO, rs.q_arm);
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
    // The lift pose, verified now, so LIFT never commands an unverified motion.
    const auto lift = straight_line_path(d.target.X_BG, lift_pose(d), d.q_grasp);
    lift_ok_ = !lift.empty();
    if (lift_ok_) q_lift_ = lift.back();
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
              fmt::format("the next step would bring the body within {:.2f} m of the box's face (the table) or the box "
                          "is no longer ahead; no grasp: {}", cfg_.walk.min_face_distance_m, d.reason));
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
    if (lift_ok_) {
      approach_path_ = straight_line_path(d.target.X_BG, lift_pose(d), rs.q_arm);
      if (approach_path_.empty()) approach_path_ = {q_lift_};
      q_lift_ = approach_path_.back();
      approach_index_ = 0;
      robot_.command_arm(approach_path_.front());
      if (log_) log_->write(merged("command", json{{"command", "arm"}, {"q_rad", vec(q_lift_)}, {"target", "lift"}}));
      set_state(BehaviourState::kLift, fmt::format("gripper closed at {:.4f} m; lift {:.3f} m", rs.gripper_opening_m, cfg_.grasp.lift_height_m));
    } else {
      set_state(BehaviourState::kDone, fmt::format("gripper closed at {:.4f} m; no IK for the lift pose, holding", rs.gripper_opening_m));
    }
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

void observe(Behaviour& behaviour, control::SafetyFilter& safety, const control::RobotDescription& description,
             const Observation& observation, control::PoseSigma sigma) {
  if (!safety.check_observation_time(observation.t_s).empty()) return;  // counted and reported by the filter
  const RobotState rs = behaviour.state_at(observation.t_s);
  auto in_world = [&](const Pose& X_CO) {
    return rs.X_WB * control::object_in_pelvis(description, rs.q_neck[0], rs.q_neck[1], X_CO);
  };
  // An AMBIGUOUS observation is used with the server's choice of solution, which its
  // tracker keeps consistent from frame to frame; the safety layer stops the walk if the
  // pose hops between the two (apparent rotation of a static object).
  const Observation& obs = observation;
  const auto rejected_before = behaviour.jumps_rejected();
  behaviour.on_observation(obs);
  if (behaviour.jumps_rejected() != rejected_before) return;
  const Pose X_WO = in_world(obs.X_CO);
  safety.note_observation(obs.t_s, X_WO, sigma);
}

}  // namespace vgrasp::control_client

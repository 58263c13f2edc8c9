// The reach-and-grasp state machine: states, observations, the tick (see behaviour.hpp).
// The states' work is in behaviour_gaze.cpp (neck), behaviour_approach.cpp (walking and
// the grasp decision) and behaviour_reach.cpp (arm).
#include "vgrasp/control_client/behaviour.hpp"

#include "vgrasp/control/attitude.hpp"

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
    case BehaviourState::kHeld: return "HELD";
    case BehaviourState::kAborted: return "ABORTED";
  }
  return "?";
}

bool is_final(BehaviourState s) {
  return s == BehaviourState::kDone || s == BehaviourState::kUnreachable || s == BehaviourState::kLost ||
         s == BehaviourState::kFailed || s == BehaviourState::kAborted;
}

void RunLog::write(const json& line) {
  ++lines_;
  if (out_) *out_ << line.dump() << '\n';
}

using detail::inf_norm;
using detail::pose_json;
using detail::vec;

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
  trace_.gaze_searching.reserve(kReserve);
  trace_.robot_t_s.reserve(kReserve);
  trace_.robot_walking.reserve(kReserve);
  trace_.robot_tilt_rad.reserve(kReserve);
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

std::string Behaviour::hold(const std::string& why) {
  if (finished()) return std::string("the behaviour has ended (") + to_string(state_) + ")";
  if (state_ == BehaviourState::kHeld) return "already held";
  held_from_ = state_;
  robot_.stop_walking();
  planned_steps_.clear();
  if (log_) log_->write(merged("command", json{{"command", "stop_walking"}, {"why", "operator hold"}}));
  set_state(BehaviourState::kHeld, "operator: " + why);
  return {};
}

std::string Behaviour::resume(const std::string& why) {
  if (state_ != BehaviourState::kHeld) return std::string("not held (") + to_string(state_) + ")";
  // Time spent held counts neither as searching nor as a phase that failed to complete.
  last_step_t_ = t_;
  averaging_.clear();
  boundary_planned_ = false;
  stop_requested_ = false;
  set_state(held_from_, "operator: " + why);
  return {};
}

std::string Behaviour::abort(const std::string& why) {
  if (finished()) return std::string("the behaviour has ended (") + to_string(state_) + ")";
  robot_.stop_walking();
  planned_steps_.clear();
  if (log_) log_->write(merged("command", json{{"command", "stop_walking"}, {"why", "operator abort"}}));
  set_state(BehaviourState::kAborted, "operator: " + why);
  return {};
}

std::optional<Vec2> Behaviour::gaze_error() const {
  if (trace_.gaze_t_s.empty() || trace_.gaze_t_s.back() < t_ - 1e-9 || trace_.gaze_searching.back()) return std::nullopt;
  return trace_.image_error.back();
}

void Behaviour::command_steps(const std::vector<StepCommand>& steps, const std::string& why) {
  robot_.command_steps(steps);
  planned_steps_ = steps;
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

bool Behaviour::on_observation(const Observation& obs) {
  // The camera where it was when the frame was captured, not where it is now.
  history_.record(robot_.read());
  const RobotState rs = history_.at(obs.t_s);
  const Pose X_BC = control::camera_in_pelvis(desc_, rs.q_neck[0], rs.q_neck[1]);
  const Pose X_BO = X_BC * obs.X_CO;  // control::object_in_pelvis, the camera's pose kept for c_W
  const Pose X_WO = rs.X_WB * X_BO;
  const Vec3 c_W = (rs.X_WB * X_BC).translation();
  // A red square found to be another size than the marker: ignored wherever it appears from
  // here (its estimate at the marker's size, c + k (p_true - c)).
  for (const StaticScaleFit& d : decoys_)
    if ((X_WO.translation() - apparent_position(d, c_W)).norm() < cfg_.behaviour.jump_gate_m) {
      ++decoy_observations_;
      return false;
    }
  // A marker on a box on a table is not on the floor nor above the robot's head; a smaller
  // red square taken for it is estimated too far along its ray, and so too low or too high.
  if (const double h = X_WO.translation().z(), lo = cfg_.behaviour.target_min_height_m,
      hi = cfg_.behaviour.target_max_height_m;
      hi > lo && (h < lo || h > hi)) {
    if (height_rejected_++ == 0)
      log::warn("behaviour: a square {:.2f} m above the floor, {:.2f} m away, ignored: the marker is {:.2f}-{:.2f} m "
                "high (behaviour.target_*_height_m; counted, logged once)",
                h, X_BO.translation().head<2>().norm(), lo, hi);
    return false;
  }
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
    return false;
  }
  // Turning back to the nearest sighting: only what is seen from (nearly) there counts —
  // the neck angles, not a world pose, because the neck moved between capture and arrival.
  if (state_ == BehaviourState::kWaitTarget && survey_leg_ == 3 &&
      (rs.q_neck - survey_best_q_neck_).cwiseAbs().maxCoeff() > control::deg2rad(3.0))
    return false;
  // Jump gate: the box does not move by itself; a marker far from the estimate is another
  // red object (or a wrong pose) unless nothing else has been seen for jump_reset_s — and,
  // once the robot walks towards the estimate, always (unless jump_reset_after_walking).
  const bool may_reset = obs.t_s - last_obs_t_ >= cfg_.behaviour.jump_reset_s &&
                         (steps_commanded_ == 0 || cfg_.behaviour.jump_reset_after_walking);
  const bool jump = X_WO_ && (X_WO.translation() - X_WO_->translation()).norm() > cfg_.behaviour.jump_gate_m;
  if (jump && !may_reset) {
    if (jumps_rejected_++ == 0)
      log::warn("behaviour: observation {:.2f} m from the marker estimate ignored (jump gate {:.2f} m; counted, logged once)",
                (X_WO.translation() - X_WO_->translation()).norm(), cfg_.behaviour.jump_gate_m);
    return false;
  }
  if (jump || !X_WO_) {  // a new target: its scale is checked from here
    scale_c_W_.clear();
    scale_p_W_.clear();
    turning_ = false;
    // The table the earlier target stood on is still there.
    if (jump && near_face_W_) {
      remembered_tables_W_.push_back(*near_face_W_);
      log::info("behaviour: the estimate moves {:.2f} m to another square; the earlier target's table at ({:.2f}, {:.2f}) m "
                "is remembered and kept clear of",
                (X_WO.translation() - X_WO_->translation()).norm(), near_face_W_->translation().x(),
                near_face_W_->translation().y());
      if (log_) log_->write(merged("remembered_table", json{{"X_WF", pose_json(*near_face_W_)}}));
    }
    near_face_W_.reset();
  }
  if (X_BO.translation().head<2>().norm() <= cfg_.walk.normal_trust_near_m) near_face_W_ = rs.X_WB * face_pose(X_BO);
  X_BO_last_ = X_BO;
  X_WO_ = X_WO;
  last_obs_t_ = obs.t_s;
  ++obs_count_;
  const bool approaching = state_ == BehaviourState::kWaitTarget || state_ == BehaviourState::kTrack ||
                           state_ == BehaviourState::kApproach || state_ == BehaviourState::kSearch;
  if (approaching && (scale_c_W_.empty() || (c_W - scale_c_W_.back()).norm() >= 0.02) && scale_c_W_.size() < 1000) {
    scale_c_W_.push_back(c_W);
    scale_p_W_.push_back(X_WO.translation());
    if (reject_if_decoy()) return false;
  }
  // Observations while standing settled feed the walking/grasp decision (single-step mode).
  if (state_ == BehaviourState::kApproach && rs.standing_still && standing_since_ >= 0 &&
      obs.t_s - standing_since_ >= cfg_.behaviour.settle_s &&
      averaging_.size() < static_cast<std::size_t>(cfg_.behaviour.observations_per_decision))
    averaging_.push_back(X_BO_last_);
  return true;
}

bool Behaviour::reject_if_decoy() {
  const double tol = cfg_.behaviour.scale_tolerance;
  if (!(tol > 0) || scale_c_W_.size() < 8) return false;
  const StaticScaleFit fit = fit_static_scale(scale_c_W_, scale_p_W_);
  if (fit.spread_m < cfg_.behaviour.scale_min_spread_m) return false;
  const double off = std::abs(fit.scale - 1.0);
  if (off <= tol || off <= 3.0 * fit.scale_sigma) return false;
  decoys_.push_back(fit);
  const std::string why = fmt::format(
      "the target is not the marker: against the robot's own motion its estimates fit a square {:.2f} times the marker's "
      "size (k = {:.2f} +- {:.2f} over {} views, the camera moving {:.2f} m rms; it {} as the robot approaches), really at "
      "({:.2f}, {:.2f}, {:.2f}) m; ignored from now on, looking for the marker",
      1.0 / fit.scale, fit.scale, fit.scale_sigma, fit.samples, fit.spread_m, fit.scale > 1 ? "recedes" : "comes nearer",
      fit.p_true.x(), fit.p_true.y(), fit.p_true.z());
  log::warn("behaviour: {}", why);
  if (log_) log_->write(merged("decoy", json{{"scale", fit.scale}, {"scale_sigma", fit.scale_sigma}, {"views", fit.samples},
                                            {"camera_spread_m", fit.spread_m}, {"p_W_true", vec(fit.p_true)}}));
  if (const RobotState now = robot_.read(); !now.standing_still || now.steps_queued > 0) {
    robot_.stop_walking();
    if (log_) log_->write(merged("command", json{{"command", "stop_walking"}, {"why", "decoy"}}));
  }
  X_WO_.reset();
  near_face_W_.reset();  // its estimates were k times too far: no table where they put it
  obs_count_ = 0;
  averaging_.clear();
  scale_c_W_.clear();
  scale_p_W_.clear();
  survey_leg_ = 0;
  survey_observations_ = 0;
  set_state(BehaviourState::kWaitTarget, why);
  return true;
}

void Behaviour::tick(double t_s) {
  const double dt = t_prev_ < 0 ? 1.0 / cfg_.behaviour.tick_hz : std::max(1e-6, t_s - t_prev_);
  t_prev_ = t_ = t_s;
  const RobotState rs = robot_.read();
  history_.record(rs);
  q_arm_now_ = rs.q_arm;
  X_WB_now_ = rs.X_WB;
  const bool fresh = obs_count_ > 0 && t_ - last_obs_t_ <= cfg_.behaviour.freshness_s;

  // A safe stop below (the safety layer detected a fall): the robot takes no more commands;
  // the behaviour ends and says why.
  if (!is_final(state_))
    if (const std::string fault = robot_.fault(); !fault.empty()) {
      set_state(BehaviourState::kFailed, "safe stop: " + fault);
      return;
    }

  if (rs.standing_still) {
    if (standing_since_ < 0) standing_since_ = t_;
  } else {
    standing_since_ = -1.0;
    averaging_.clear();
  }

  switch (state_) {
    case BehaviourState::kWaitTarget:
      // Waiting again after a decoy: the search is bounded as a lost target's is.
      if (!decoys_.empty() && !fresh && (survey_leg_ == 0 || survey_leg_ >= 4) && t_ - state_since_ > cfg_.search.timeout_s) {
        set_state(BehaviourState::kLost, fmt::format("marker not found within search.timeout_s = {:.1f} s after ignoring {} "
                                                     "red square(s) of another size",
                                                     cfg_.search.timeout_s, decoys_.size()));
        break;
      }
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
    case BehaviourState::kHeld:
      if (fresh) gaze_tick(rs, dt);  // keep the marker in view; command nothing else
      break;
    default:
      break;
  }
  trace_.t_s.push_back(t_);
  trace_.p_W_pelvis.push_back(rs.X_WB.translation().head<2>());
  if (rs.has_walking) {
    trace_.robot_t_s.push_back(t_);
    trace_.robot_walking.push_back(rs.walking);
    trace_.robot_tilt_rad.push_back(rs.has_imu ? control::tilt_from_down(rs.down_B) : std::nan(""));
  }
  prev_X_WB_ = rs.X_WB;
  have_prev_X_WB_ = true;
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
  if (!behaviour.on_observation(obs)) return;
  const Pose X_WO = in_world(obs.X_CO);
  safety.note_observation(obs.t_s, X_WO, sigma);
}

}  // namespace vgrasp::control_client

#pragma once
// The reach-and-grasp behaviour of thesis Sec. 6.2 as a pure state machine: ticked with
// the robot's state and fed the vision server's marker observations; no sockets, no threads.
//   WAIT_TARGET -> TRACK (gaze, ch. 5) -> APPROACH (single steps along arcs, re-observing
//   after each one, Eqs. 3.7-3.8 with r_c from X_BO) -> REACH (pre-grasp, grasp) -> CLOSE
//   -> LIFT -> DONE;  UNREACHABLE when standing at the stand point (or after walking.max_steps)
//   the arm IK still finds no grasp;  SEARCH when the target is lost (no observation for
//   behaviour.freshness_s): the current step finishes, the robot holds and sweeps the neck
//   (pan over +-search.pan_amplitude, tilt at three levels; also while waiting), and resumes
//   where it was when the marker is seen again;  LOST after search.timeout_s, except when lost
//   within two steps of the stand point with no grasp by the last estimate: UNREACHABLE;
//   FAILED when an arm/gripper motion does not complete or the grasp cannot be verified.
// Found with the simulator: observations far from the estimate are ignored (jump
// gate, reset after behaviour.jump_reset_s); a target whose estimates recede as the robot
// approaches is a smaller red square taken for the marker (geometry/static_scale.hpp: its
// position estimates, against the camera's own motion, fit a scale k; |k - 1| beyond
// behaviour.scale_tolerance after behaviour.scale_min_spread_m of camera motion): the walk
// stops, the estimate is dropped, that object is ignored from then on (where the fit says it
// appears from each camera position) and the behaviour waits for the marker; the stand point is planned along the line
// of sight while far, no step ends in front of the box nearer than walk.min_face_distance_m
// (the table), a grasp needs the arm clear of the table top on a straight approach, and
// flapping between APPROACH and SEARCH without a step for search.timeout_s ends the run.
// Frames: X_CO from the vision server, X_BC = camera_in_pelvis(q_neck), X_BO = X_BC X_CO,
// X_WB from the robot (odometry), used to predict X_CO between observations for the gaze.
// The gripper is closed only when decide_grasp verified the grasp AND the measured arm's
// FK is at the grasp point (grasp.position_tol_m).
// Continuous mode (beyond the thesis): no stop/settle between steps; at every step boundary
// the next steps are replanned from the newest observation (the walking generators restart
// from rest on reset(), so a plan is never changed mid-step). Every state change and every
// command goes to log::info and, as one JSON line, to the RunLog (neck commands at 10 Hz).

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vgrasp/geometry/static_scale.hpp"

#include "vgrasp/control/safety_filter.hpp"
#include "vgrasp/control/state_history.hpp"
#include "vgrasp/control/arm_ik.hpp"
#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/control_client/client_config.hpp"
#include "vgrasp/control_client/robot_interface.hpp"

namespace vgrasp::control_client {

enum class BehaviourState {
  kWaitTarget, kTrack, kApproach, kSearch, kReach, kClose, kLift, kDone, kUnreachable, kLost, kFailed,
  kHeld,     ///< an operator stopped it (hold()): the step in progress finishes, nothing new is commanded
  kAborted,  ///< an operator ended it (abort())
};
const char* to_string(BehaviourState s);
/// DONE, UNREACHABLE, LOST, FAILED, ABORTED: the behaviour has ended (tick() only holds).
bool is_final(BehaviourState s);

/// One valid FOUND observation of the marker.
struct Observation {
  double t_s = 0.0;              ///< capture time on the robot clock (RobotState::t_s)
  Pose X_CO = Pose::Identity();  ///< marker in the camera optical frame
  std::uint64_t sequence = 0;
};

/// JSON-lines sink: one object per line, {"t": ..., "type": "state"|"command"|"decision", ...}.
class RunLog {
 public:
  explicit RunLog(std::ostream* out = nullptr) : out_(out) {}
  void write(const nlohmann::json& line);
  std::uint64_t lines() const { return lines_; }

 private:
  std::ostream* out_;
  std::uint64_t lines_ = 0;
};

/// Samples for plots and tests (one per tick).
/// Samples for plots and tests (capacity reserved for 10 min at 100 Hz, so the tick does
/// not allocate before that).
struct BehaviourTrace {
  std::vector<double> t_s;          ///< every tick
  std::vector<Vec2> p_W_pelvis;     ///< every tick
  std::vector<double> gaze_t_s;     ///< ticks with a gaze or search command
  std::vector<Vec2> image_error;    ///< predicted s (normalised) used by the gaze (0 while searching)
  std::vector<Vec2> qd_neck;        ///< commanded neck velocity
  std::vector<bool> gaze_searching; ///< the tick searched (no marker to servo on) rather than servoed
  std::vector<StepCommand> steps;   ///< every step commanded (first of each command)
  /// What the robot reports of its walk, every tick it reports it (RobotState::walking): the
  /// CoM and ZMP references, the measured ZMP (NaN where not measured), and its IMU's tilt
  /// (NaN without an IMU).
  std::vector<double> robot_t_s;
  std::vector<control::WalkingSample> robot_walking;
  std::vector<double> robot_tilt_rad;
};

class Behaviour {
 public:
  /// `robot` must outlive the behaviour. Throws std::runtime_error when `config` is invalid.
  Behaviour(const control::RobotDescription& description, const ClientConfig& config, RobotInterface& robot,
            RunLog* run_log = nullptr);

  /// Taken with the robot as it was at the observation's capture time (the states the
  /// behaviour has seen, interpolated), so the latency between capture and arrival does
  /// not turn the neck's or the pelvis's motion into the object's.
  /// Returns whether the observation was taken as the target's (false: ignored by the jump
  /// gate, as a known decoy, as the one that revealed a decoy, or for its height).
  bool on_observation(const Observation& obs);
  /// The robot at `t_s` as the behaviour saw it (RobotStateHistory); the robot now when
  /// it has seen nothing yet.
  RobotState state_at(double t_s) const { return history_.empty() ? robot_.read() : history_.at(t_s); }
  /// One control tick at robot time `t_s` (monotone): reads the robot, decides, commands.
  void tick(double t_s);

  /// The operator's commands (the control client's observer port, ControlRequest):
  /// hold() stops walking (the step in progress finishes) and commands nothing further
  /// but the gaze until resume(), which returns to the state held; abort() stops walking
  /// and ends the behaviour in ABORTED. Each returns empty when done, else why not (the
  /// behaviour has ended; resume without a hold; hold while held).
  std::string hold(const std::string& why);
  std::string resume(const std::string& why);
  std::string abort(const std::string& why);

  BehaviourState state() const { return state_; }
  bool finished() const { return is_final(state_); }
  /// The steps of the newest step command (the first is under way or next).
  const std::vector<StepCommand>& planned_steps() const { return planned_steps_; }
  /// The gaze's newest image error s (normalised image coordinates of the predicted
  /// marker), when the last tick servoed on it.
  std::optional<Vec2> gaze_error() const;
  const std::string& reason() const { return reason_; }     ///< why the last state change
  int steps_commanded() const { return steps_commanded_; }
  /// Observations ignored by the jump gate (behaviour.jump_gate_m).
  std::uint64_t jumps_rejected() const { return jumps_rejected_; }
  /// Observations ignored for their height above the floor (behaviour.target_*_height_m).
  std::uint64_t heights_rejected() const { return height_rejected_; }
  /// Targets found to be another size than the marker (behaviour.scale_tolerance), and the
  /// observations of them ignored since.
  int decoys_found() const { return static_cast<int>(decoys_.size()); }
  std::uint64_t decoy_observations() const { return decoy_observations_; }
  bool gripper_closed_commanded() const { return closed_commanded_; }
  const std::optional<control::GraspDecision>& last_decision() const { return decision_; }
  /// Latest estimate of the marker in the world frame (odometry W), when seen.
  const std::optional<Pose>& X_WO_estimate() const { return X_WO_; }
  /// Faces (W) of earlier targets seen from near, whose tables every step keeps clear of.
  const std::vector<Pose>& remembered_tables_W() const { return remembered_tables_W_; }
  /// The box the marker is on, as configured (box.*).
  const control::BoxDimensions& box() const { return cfg_.box; }
  const ClientConfig& config() const { return cfg_; }
  BehaviourTrace& trace() { return trace_; }

 private:
  struct StepPlan {
    bool arrived = false;
    bool behind = false;
    bool blocked = false;   ///< the step would end too near the face plane (the table)
    /// At the stand point by position (or, once turning, within two steps of it) but turned
    /// more than grasp.arrive_tol_rad away from its heading: `fine` is the turning step to
    /// take, if any.
    bool misaligned = false;
    StepCommand step;
    /// Behind, blocked or misaligned within walk.fine_zone_m: the corrective step to take.
    std::optional<StepCommand> fine;
    Vec2 p_goal = Vec2::Zero();
    double heading_error_rad = 0.0;
  };
  void set_state(BehaviourState s, const std::string& why);
  void command_steps(const std::vector<StepCommand>& steps, const std::string& why);
  void gaze_tick(const RobotState& rs, double dt);
  void search_tick(const RobotState& rs, double dt);
  void approach_tick(const RobotState& rs);
  void reach_tick(const RobotState& rs);
  StepPlan plan_step(const Pose& X_BO) const;
  /// A corrective step towards p_goal (B) that ends clear of the table, if any.
  std::optional<StepCommand> fine_step(const Pose& X_BF, const Vec2& p_goal, double psi) const;
  /// At the stand point p_goal (B) but `psi` off its heading: the first of two short arcs
  /// (forward and back, or back and forward, each turning as far as walk.min_turn_radius_m
  /// lets it) that bring the body back to the stand point with the least error in position
  /// and heading (grasp.arrive_tol_m weighs as much as grasp.arrive_tol_rad), both clear of
  /// the tables; none when no pair does better than standing.
  std::optional<StepCommand> turn_step(const Pose& X_BF, const Vec2& p_goal, double psi) const;
  /// Whether a body position p_end (B) keeps walk.min_face_distance_m off the face plane
  /// of the face X_BF within the table's half width.
  bool clear_of_table(const Pose& X_BF, const Vec2& p_end) const;
  /// Whether a step keeps the body and the arm clear of the tables of earlier targets
  /// (remembered_tables_W_), at the robot's pose now; one within the jump gate of the
  /// current face X_BF is that face's own table, checked on the newer estimate.
  bool clear_of_remembered_tables(const Pose& X_BF, const StepCommand& step) const;
  /// Whether the arm, as it is now, stays off the table top while the body makes `step`
  /// (sampled along it, with the gait's sideways sway), for the marked face at X_BF.
  bool arm_clear_while_stepping(const Pose& X_BF, const StepCommand& step) const;
  /// A point in the marker frame O inside the table top's keep-out (behind the face, below
  /// the box's bottom, grasp.table_clearance_m around it): shared by the grasp and step checks.
  bool within_table_top(const Vec3& p_O) const;
  Pose face_pose(const Pose& X_BO) const;
  /// decide_grasp plus the table (the arm clear of the table top on the whole approach) and
  /// a straight lift of grasp.lift_height_m inside the arm's limits.
  /// `q_lift`, when given and the grasp is graspable, receives the end of its verified lift.
  control::GraspDecision decide(const Pose& X_BO, const Vec6d& q_seed, Vec6d* q_lift = nullptr) const;
  bool arm_at(const RobotState& rs, const Vec6d& q) const;
  /// Waypoints 1 cm apart on the straight line X_from -> X_to (orientation of X_to), each
  /// solved by damped least squares from the previous one so the arm stays on one IK
  /// branch; the last one reaches X_to (within the joint limits, `final_margin_rad` from
  /// them). Empty when a waypoint has no such solution or one needs a joint to jump
  /// (> 0.3 rad between 1 cm waypoints: the solver left the branch).
  Pose lift_pose(const control::GraspDecision& d) const;  ///< the grasp lifted by grasp.lift_height_m
  std::vector<Vec6d> straight_line_path(const Pose& X_from, const Pose& X_to, const Vec6d& q_from,
                                        double final_margin_rad = 0.0) const;
  nlohmann::json base(const char* type) const;
  nlohmann::json merged(const char* type, const nlohmann::json& extra) const;

  const control::RobotDescription& desc_;
  ClientConfig cfg_;
  RobotInterface& robot_;
  RunLog* log_;

  BehaviourState state_ = BehaviourState::kWaitTarget;
  BehaviourState resume_state_ = BehaviourState::kTrack;
  std::string reason_;
  double t_ = 0.0, t_prev_ = -1.0, state_since_ = 0.0;
  double last_obs_t_ = -1e9;
  std::uint64_t obs_count_ = 0;
  std::uint64_t jumps_rejected_ = 0;
  std::uint64_t height_rejected_ = 0;
  std::optional<Pose> X_WO_;          ///< from the newest observation
  /// The current target's camera centres and position estimates (W), 2 cm of camera motion
  /// apart, for the scale check; the decoys it found.
  std::vector<Vec3> scale_c_W_, scale_p_W_;
  std::vector<StaticScaleFit> decoys_;
  std::uint64_t decoy_observations_ = 0;
  /// Whether the scale check finds the current target another size; then drops it.
  bool reject_if_decoy();
  Pose X_BO_last_ = Pose::Identity(); ///< newest observation in the pelvis frame at capture

  // Approach bookkeeping.
  double standing_since_ = -1.0;
  std::uint64_t steps_done_seen_ = 0;
  std::vector<Pose> averaging_;       ///< X_BO of observations while settled (reserved)
  int steps_commanded_ = 0;
  int fine_steps_ = 0;                ///< corrective back/side/turning steps taken
  /// A turning step was taken at the current target's stand point: until the heading is
  /// right, steps within two walk.max_step_m of the stand point are turning steps too.
  bool turning_ = false;
  Vec6d q_arm_now_ = Vec6d::Zero();   ///< the arm at the last tick (for the step checks)
  Pose X_WB_now_ = Pose::Identity();  ///< the pelvis at the last tick (for the remembered tables)
  /// The current target's face (W) once seen from within walk.normal_trust_near_m; when the
  /// estimate jumps to another target, it is kept in remembered_tables_W_: a table does not
  /// vanish because the marker was lost from view, and the robot never walks into it.
  std::optional<Pose> near_face_W_;
  std::vector<Pose> remembered_tables_W_;
  double last_step_t_ = 0.0;          ///< when the last step was commanded (or APPROACH began)
  bool boundary_planned_ = false;
  bool stop_requested_ = false;
  std::vector<StepCommand> planned_steps_;
  BehaviourState held_from_ = BehaviourState::kTrack;  ///< the state hold() left

  // Grasp.
  std::optional<control::GraspDecision> decision_;
  int reach_phase_ = 0;               ///< 0 pre-grasp, 1 grasp
  std::vector<Vec6d> approach_path_;  ///< REACH phase 1 and LIFT: joint waypoints on a straight line
  std::size_t approach_index_ = 0;
  Vec6d q_lift_ = Vec6d::Zero();
  bool closed_commanded_ = false;
  double gripper_prev_ = 0.0, gripper_still_since_ = 0.0;

  // Survey at the first sighting (search.survey): 0 not started, 1-2 the two tilt legs,
  // 3 turning back to the nearest candidate, 4 done.
  int survey_leg_ = 0;
  double survey_since_ = 0.0;
  int survey_observations_ = 0;
  double survey_best_range_m_ = 0.0;
  Pose survey_best_X_WO_ = Pose::Identity();
  Vec2 survey_best_q_neck_ = Vec2::Zero();  ///< where the neck was for the nearest sighting
  void survey_tick(const RobotState& rs, double dt);

  // Search.
  double search_dir_ = 1.0;
  int search_level_ = 0;

  double last_neck_log_t_ = -1e9;
  Pose prev_X_WB_ = Pose::Identity();
  bool have_prev_X_WB_ = false;
  BehaviourTrace trace_;
  control::RobotStateHistory history_;  ///< the robot's recent states (capture-time lookups)
};

/// Hands an observation to the behaviour and, when the behaviour accepted it (not
/// rejected by its jump gate), to the safety layer with the object's pose in W
/// (odometry and neck from the robot's state at capture) and its 1-σ uncertainty. An
/// observation whose time the safety layer refuses (ahead of the robot's clock, or older
/// than the newest accepted) reaches neither.
void observe(Behaviour& behaviour, control::SafetyFilter& safety, const control::RobotDescription& description,
             const Observation& obs, control::PoseSigma sigma);

}  // namespace vgrasp::control_client

#pragma once
// The safety layer between the behaviour and the robot: a RobotInterface that
// forwards to the real one only what is safe, whatever the behaviour (or a bug in
// it, or a forged pose upstream) asks for.
//  * Every command: a non-finite number anywhere rejects the whole command
//    (nothing is forwarded; the robot keeps its previous targets).
//  * Neck, arm: targets clamped into the joint limits (minus a margin), then
//    streamed as setpoints limited in joint speed and acceleration (the robot
//    description's limits; setpoint_limiter.hpp): check(t) moves them on each tick.
//    An arm target nearer the verified grasp than the arm is now is held while the
//    object pose is older than pose_freshness_s: no reaching on a stale pose.
//  * Gripper: opening clamped to its range; closing (a target below the
//    current opening) only down to the pre-shape opening of a grasp the
//    behaviour declared verified (note_verified_grasp), and below that only
//    with the arm within `grasp_arm_tolerance_rad` of that grasp's joints —
//    otherwise the gripper holds.
//  * Walking: steps longer than max_step_length_m (backwards: max_back_step_m),
//    more than max_side_step_m sideways or tighter than min_turn_radius_m are
//    refused; steps are refused and walking is stopped (the step in progress
//    finishes — the robot's own rule) while the object pose is older than
//    pose_freshness_s, its position uncertainty exceeds max_position_sigma_m, or
//    the object seems to move: against every accepted observation of the last
//    motion_window_s, the displacement beyond motion_noise_sigmas × the two
//    observations' combined σ, divided by the time between them, exceeds
//    max_object_speed_m_s (or the rotation, max_object_turn_rate_rad_s). The
//    defaults are for a static object (the thesis's box); a moving target needs its
//    own. After such a motion `jump_settle_observations` consistent observations
//    are needed before steps are accepted again.
//  * Observation times (robot clock): one ahead of the robot's time by more than
//    max_clock_lead_s, or older than the newest accepted, is rejected, so a forged
//    time can neither keep a pose fresh nor reset the motion check.
//  * Falls: where the robot reports its IMU (RobotState::has_imu), each check() feeds its
//    attitude to a fall detector (attitude.hpp: tilt beyond fall.max_tilt_rad, or beyond
//    fall.onset_tilt_rad while tilting away faster than fall.onset_rate_rad_s). On a fall
//    the filter makes a safe stop: walking is stopped (the step in progress finishes: both
//    feet come down), the neck and arm setpoints brake to rest where they are, and from
//    then on every step, neck, arm and gripper command is refused (the gripper keeps what
//    it holds). fault() says why, for the behaviour to end on; latched.
//  * Uncertainties are floored at min_position_sigma_m / min_rotation_sigma_rad: a
//    pose that claims zero covariance is not taken as perfectly certain (the
//    detector's own floor, vision::pose_sigma_floor, is applied by the caller).
// Every refusal is counted and reported through on_event (kind, detail), so
// the caller can log once per kind. Pure logic, no I/O.
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>

#include "vgrasp/control/attitude.hpp"
#include "vgrasp/control/robot_model.hpp"
#include "vgrasp/control/setpoint_limiter.hpp"

namespace vgrasp::control {

struct SafetyLimits {
  double joint_margin_rad = 0.0;
  double max_step_length_m = 0.35;
  double max_back_step_m = 0.15;
  double max_side_step_m = 0.15;
  double min_turn_radius_m = 0.15;
  double pose_freshness_s = 0.4;
  double max_position_sigma_m = 0.10;
  double max_object_speed_m_s = 0.10;        ///< static object: odometry and gait error only
  double max_object_turn_rate_rad_s = 30.0 * M_PI / 180.0;
  double motion_noise_sigmas = 3.0;          ///< displacement within this many σ is noise
  double motion_window_s = 1.0;
  int jump_settle_observations = 3;
  double max_clock_lead_s = 0.05;            ///< observation time ahead of the robot's
  double min_position_sigma_m = 0.0005;
  double min_rotation_sigma_rad = 0.1 * M_PI / 180.0;
  double grasp_arm_tolerance_rad = 0.026;  ///< 1.5°
  FallDetectorOptions fall;                ///< the fall detector's thresholds
  /// Empty when usable, else the field at fault.
  std::string validate() const;
};

struct SafetyCounters {
  std::uint64_t rejected_non_finite = 0;  ///< whole commands dropped
  std::uint64_t clamped = 0;              ///< commands forwarded with a value clamped
  std::uint64_t steps_refused = 0;        ///< step commands not forwarded (any reason)
  std::uint64_t stops = 0;                ///< stop_walking issued by the filter itself
  std::uint64_t gripper_close_refused = 0;
  std::uint64_t observations_rejected = 0;  ///< non-finite observations
  std::uint64_t observations_future = 0;    ///< time ahead of the robot's clock
  std::uint64_t observations_backwards = 0; ///< time before the newest accepted
  std::uint64_t object_motion = 0;          ///< the object seemed to move too fast
  std::uint64_t arm_holds = 0;              ///< arm commands toward the grasp held (stale pose)
  std::uint64_t falls = 0;                  ///< safe stops on a detected fall (0 or 1: latched)
  std::uint64_t refused_after_fault = 0;    ///< commands refused after the safe stop
};

/// 1-σ uncertainty of an observed pose.
struct PoseSigma {
  double position_m = 0.0;
  double rotation_rad = 0.0;
};

class SafetyFilter final : public RobotInterface {
 public:
  /// `robot` must outlive the filter. Throws std::invalid_argument on invalid limits.
  SafetyFilter(RobotInterface& robot, const RobotDescription& description, SafetyLimits limits = {});

  RobotState read() const override { return robot_.read(); }
  /// Neck and arm targets go through the speed/acceleration limits: the robot receives
  /// setpoints moving toward them, advanced by each check().
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<StepCommand>& steps) override;
  void stop_walking() override { robot_.stop_walking(); }
  void note_verified_grasp(const Vec6d& q_arm, double preshape_opening_m) override;
  /// The safe stop's reason (a detected fall), or the robot's own fault; empty when none.
  std::string fault() const override { return fault_.empty() ? robot_.fault() : fault_; }

  /// Empty when an observation captured at robot time `t_s` may be used now, else why
  /// not (counted and reported: ahead of the robot's clock, or older than the newest
  /// accepted one). note_observation checks the same.
  std::string check_observation_time(double t_s);
  /// An object observation the behaviour is acting on: robot time of the frame, the
  /// object's pose in the world (odometry) frame and its 1-σ uncertainty (0 when
  /// unknown: the floors apply).
  void note_observation(double t_s, const Pose& X_W_object, PoseSigma sigma);
  /// Periodic check (each control tick at robot time t_s): runs the fall detector on the
  /// robot's IMU (a fall: the safe stop), moves the neck and arm setpoints on, and stops
  /// walking when the pose went stale while steps are queued or in progress.
  void check(double t_s);

  const SafetyCounters& counters() const { return counters_; }
  /// Why steps are refused right now (empty when they would be accepted at t_s).
  std::string walking_blocked_reason(double t_s) const;
  std::function<void(const std::string& kind, const std::string& detail)> on_event;

 private:
  void event(const std::string& kind, const std::string& detail);
  void stop(const std::string& kind, const std::string& detail);
  void safe_stop(const RobotState& rs);
  /// True (and counted) when a command must be refused because of the safe stop.
  bool refuse_after_fault(const char* what);
  RobotInterface& robot_;
  const RobotDescription& desc_;
  SafetyLimits lim_;
  SafetyCounters counters_;
  std::optional<Vec6d> verified_grasp_;
  double preshape_opening_m_ = 0;
  struct Accepted {
    double t_s;
    Pose X_WO;
    PoseSigma sigma;
  };
  /// Empty when `n` is consistent with every observation in the window, else why not.
  std::string motion_problem(const Accepted& n) const;
  void forward_neck();
  /// Moves the arm's setpoint on toward the requested target, or brakes while the request
  /// leads toward the verified grasp and the pose is stale.
  void update_arm(double t_s);
  void forward_arm();
  bool pose_fresh(double t_s) const;

  std::optional<double> last_obs_t_;
  double last_sigma_ = 0;
  std::deque<Accepted> window_;
  int settle_left_ = 0;  ///< observations still needed after the object seemed to move
  SetpointLimiter<2> neck_;
  SetpointLimiter<6> arm_;
  Vec2 neck_sent_ = Vec2::Constant(std::nan("")), neck_qd_sent_ = Vec2::Zero();
  Vec6d arm_sent_ = Vec6d::Constant(std::nan(""));
  std::optional<Vec6d> arm_request_;  ///< the behaviour's target (clamped)
  bool arm_holding_ = false;
  FallDetector fall_;
  std::string fault_;
};

}  // namespace vgrasp::control

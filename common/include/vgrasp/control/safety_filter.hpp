#pragma once
// The safety layer between the behaviour and the robot (issue 7): a
// RobotInterface that forwards to the real one only what is safe, whatever
// the behaviour (or a bug in it, or a forged pose upstream) asks for.
//  * Every command: a non-finite number anywhere rejects the whole command
//    (nothing is forwarded; the robot keeps its previous targets).
//  * Neck, arm: positions clamped into the joint limits (minus a margin),
//    neck feed-forward velocities clamped to the joint velocity limits.
//  * Gripper: opening clamped to its range; closing (a target below the
//    current opening) only down to the pre-shape opening of a grasp the
//    behaviour declared verified (note_verified_grasp), and below that only
//    with the arm within `grasp_arm_tolerance_rad` of that grasp's joints —
//    otherwise the gripper holds.
//  * Walking: steps longer than max_step_length_m (backwards: max_back_step_m),
//    more than max_side_step_m sideways or tighter than min_turn_radius_m are refused; steps are refused and walking is stopped
//    (the step in progress finishes — the robot's own rule) while the last
//    object observation is older than pose_freshness_s, its position
//    uncertainty exceeds max_position_sigma_m, or the object jumped in the
//    world frame by more than max_object_jump_m between observations (a
//    jump needs `jump_settle_observations` consistent observations before
//    steps are accepted again). check(t) applies the freshness rule while
//    the robot walks a queue with no new command.
// Every refusal is counted and reported through on_event (kind, detail), so
// the caller can log once per kind. Pure logic, no I/O.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vgrasp/control/robot_model.hpp"

namespace vgrasp::control {

struct SafetyLimits {
  double joint_margin_rad = 0.0;
  double max_step_length_m = 0.35;
  double max_back_step_m = 0.15;
  double max_side_step_m = 0.15;
  double min_turn_radius_m = 0.15;
  double pose_freshness_s = 0.4;
  double max_position_sigma_m = 0.10;
  double max_object_jump_m = 0.30;
  int jump_settle_observations = 3;
  double grasp_arm_tolerance_rad = 0.026;  ///< 1.5°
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
};

class SafetyFilter final : public RobotInterface {
 public:
  /// `robot` must outlive the filter. Throws std::invalid_argument on invalid limits.
  SafetyFilter(RobotInterface& robot, const RobotDescription& description, SafetyLimits limits = {});

  RobotState read() const override { return robot_.read(); }
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<StepCommand>& steps) override;
  void stop_walking() override { robot_.stop_walking(); }
  void note_verified_grasp(const Vec6d& q_arm, double preshape_opening_m) override;

  /// An object observation the behaviour is acting on: robot time of the
  /// frame, the object's position in the world (odometry) frame, and its
  /// 1-σ position uncertainty (metres; 0 when unknown).
  void note_observation(double t_s, const Vec3& p_W_object, double position_sigma_m);
  /// Periodic check (each control tick at robot time t_s): stops walking
  /// when the pose went stale while steps are queued or in progress.
  void check(double t_s);

  const SafetyCounters& counters() const { return counters_; }
  /// Why steps are refused right now (empty when they would be accepted at t_s).
  std::string walking_blocked_reason(double t_s) const;
  std::function<void(const std::string& kind, const std::string& detail)> on_event;

 private:
  void event(const std::string& kind, const std::string& detail);
  void stop(const std::string& kind, const std::string& detail);
  RobotInterface& robot_;
  const RobotDescription& desc_;
  SafetyLimits lim_;
  SafetyCounters counters_;
  std::optional<Vec6d> verified_grasp_;
  double preshape_opening_m_ = 0;
  std::optional<double> last_obs_t_;
  double last_sigma_ = 0;
  std::optional<Vec3> last_p_W_;
  int settle_left_ = 0;  ///< observations still needed after a jump
};

}  // namespace vgrasp::control

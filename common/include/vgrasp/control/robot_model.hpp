#pragma once
// The robot as the control side sees it, as an interface, so that the simulator bridge
// (TCP), a real robot bridge and the in-process KinematicRobot are interchangeable; the
// KinematicRobot is also the simulator's robot model (sim/).
//  - read(): one consistent snapshot of the robot (joint positions in radians, gripper
//    opening in metres, pelvis pose estimate X_WB, support phase, walking progress, time).
//  - command_*(): targets for the neck (positions + velocities), right arm (positions),
//    gripper (opening), and walking (a queue of body steps along circular arcs).
// Walking: a StepCommand is one body step of `length_m` along an arc of radius
// `turn_radius_m` (positive turns right, Eq. 3.8; +inf straight; a negative length walks
// the arc backwards), then `lateral_m` sideways (+ left) in the frame the arc ends in —
// the thesis walks forward arcs only; back and side steps are ours, for the last
// centimetres in front of the table. Executed by the robot's
// walking generator (two swings from standing in the sequential mode, one stride in the
// continuous mode). command_steps() replaces the steps that have not started; the step in
// progress always finishes. stop_walking() drops the queue (the current step finishes).
// Frames: W world, B pelvis (x forward, y left, z up); see common/.../geometry/frames.md.
// No call allocates except command_steps (queue).

#include <algorithm>
#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "vgrasp/control/arm_ik.hpp"
#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/control/walking.hpp"
#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

struct StepCommand {
  double length_m = 0.0;                                             ///< body travel along the arc (< 0: backwards)
  double turn_radius_m = std::numeric_limits<double>::infinity();    ///< r_c; > 0 right, < 0 left, inf straight
  double lateral_m = 0.0;                                            ///< then sideways, + left (m)
};

/// The body's displacement of one step, in the frame the step starts in (W of the step).
Pose step_displacement(const StepCommand& s, double fraction = 1.0);

/// What a robot that runs a walking generator reports of it each tick (in W, metres): the
/// generator's CoM and ZMP references, and the ZMP it measures (foot force/torque sensors on
/// a robot; the kinematic model's is the ZMP of its body's realised motion, below).
struct WalkingSample {
  Vec3 p_W_com_ref = Vec3::Zero();
  Vec2 p_W_zmp_ref = Vec2::Zero();
  bool has_zmp_measured = false;
  Vec2 p_W_zmp_measured = Vec2::Zero();
};

struct RobotState {
  double t_s = 0.0;                     ///< robot clock
  Vec2 q_neck = Vec2::Zero();           ///< pan, tilt (rad)
  Vec2 qd_neck = Vec2::Zero();          ///< pan, tilt velocity (rad/s)
  Vec6d q_arm = Vec6d::Zero();          ///< right arm, joints of RobotDescription::right_arm (rad)
  double gripper_opening_m = 0.0;
  Pose X_WB = Pose::Identity();         ///< pelvis pose estimate in W (z up, z = 0 on the floor the robot stands on)
  SupportPhase phase = SupportPhase::kDouble;
  bool standing_still = true;           ///< no step in progress and none queued
  std::uint64_t steps_done = 0;         ///< steps completed since start (monotone)
  int steps_queued = 0;                 ///< steps accepted but not started
  bool has_walking = false;             ///< the robot reports its walking references
  WalkingSample walking;
  /// The robot's IMU, where it has one: gravity's direction in the pelvis frame from the
  /// robot's attitude filter (unit; (0, 0, -1) upright; control::AttitudeFilter) and the gyro
  /// (rad/s, pelvis frame). The safety layer's fall detector reads them.
  bool has_imu = false;
  Vec3 down_B = Vec3(0, 0, -1);
  Vec3 gyro_B = Vec3::Zero();
};

class RobotInterface {
 public:
  virtual ~RobotInterface() = default;
  virtual RobotState read() const = 0;
  /// Neck position targets (rad) and the velocity (rad/s) to move with (feed-forward).
  virtual void command_neck(const Vec2& q, const Vec2& qd) = 0;
  virtual void command_arm(const Vec6d& q) = 0;
  virtual void command_gripper(double opening_m) = 0;
  virtual void command_steps(const std::vector<StepCommand>& steps) = 0;
  virtual void stop_walking() = 0;
  /// The behaviour declares a grasp its IK verified, before reaching for it: the arm
  /// configuration at the grasp and the opening it pre-shapes the gripper to. A safety
  /// layer lets the gripper close below that opening only with the arm there.
  virtual void note_verified_grasp(const Vec6d& /*q_arm*/, double /*preshape_opening_m*/) {}
  /// Why the robot must not move on (a safety layer's safe stop: a fall detected); empty when
  /// nothing stops it. Latched: a behaviour that sees one ends.
  virtual std::string fault() const { return {}; }
};

/// Parameters of the in-process kinematic model.
struct KinematicRobotOptions {
  double step_duration_s = 1.0;   ///< one body step (two swings of T = 0.5 s each)
  double step_pause_s = 0.2;      ///< double support between queued steps (sequential gait)
  /// Smallest opening the fingers reach when closing on an object: set by tests/simulations
  /// to the box width when the gripper is at the box (contact); 0 = free closing.
  std::function<double(const RobotState&)> contact_opening_m;
  /// The pelvis during a step: false = a smooth profile along the arc (step_duration_s);
  /// true = the legs follow the walking references: the CoM of the thesis's Fourier
  /// walking generator (LIPM, Eqs. 3.3-3.6, with the exact start and stop transient) for
  /// two swings of the step's length from standing to standing, mapped onto the step's
  /// arc — the forward surge and the sway between the feet — lasting as long as the plan
  /// (its standing ends trimmed where the CoM is still within 0.1 mm of rest). A back step
  /// runs the same plan backwards along the body's x; a side step's sideways part follows
  /// a smooth profile over the plan's time (ours). With it the state reports the walking
  /// references (RobotState::walking): the generator's CoM and ZMP references mapped onto
  /// the arc as the body is, and as the "measured" ZMP the cart-table ZMP of the body's
  /// realised motion, c - (z_c / g) c_ddot from the pelvis path (central differences over
  /// the generator's tick) — what the references become on the arc, the side step and the
  /// transient's trimmed ends; a model has no force sensors.
  bool lipm_gait = false;
  WalkingParams walking;  ///< the generator's parameters (step_length_m is each step's)
};

/// An in-process kinematic robot: the pelvis follows the commanded steps along their arcs
/// (smooth in time, step by step), neck/arm/gripper move toward their commands at the
/// description's velocity limits and stay inside the joint limits. Time advances by
/// step(dt). Used by the tests and by --robot dry-run.
class KinematicRobot final : public RobotInterface {
 public:
  explicit KinematicRobot(RobotDescription robot, KinematicRobotOptions options = {},
                          const Pose& X_WB0 = Pose::Identity());
  RobotState read() const override { return state_; }
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<StepCommand>& steps) override;
  void stop_walking() override;

  /// Advances the model by dt > 0 seconds (throws std::invalid_argument otherwise).
  void step(double dt);
  /// Progress of the step in progress, 0..1, or a negative value while not stepping.
  double step_progress() const { return in_step_ ? std::min(1.0, step_t_ / step_duration()) : -1.0; }
  /// The step in progress (meaningful while step_progress() >= 0).
  const StepCommand& current_step() const { return current_; }
  /// Tests: freeze the arm (it ignores commands), to check the behaviour's verification.
  void set_arm_stuck(bool stuck) { arm_stuck_ = stuck; }
  const RobotDescription& description() const { return robot_; }

 private:
  RobotDescription robot_;
  KinematicRobotOptions opt_;
  RobotState state_;
  Vec2 neck_target_ = Vec2::Zero();
  Vec6d arm_target_ = Vec6d::Zero();
  double gripper_target_ = 0.0;
  std::deque<StepCommand> queue_;
  bool in_step_ = false;
  StepCommand current_;
  double step_t_ = 0.0, pause_left_ = 0.0;
  Pose X_WB_step0_ = Pose::Identity();
  bool arm_stuck_ = false;
  // lipm_gait: the step's CoM in path coordinates (s along, l to the left) per generator tick.
  std::vector<Vec2> gait_sl_, gait_zmp_sl_;
  std::vector<SupportPhase> gait_phase_;
  void plan_gait(const StepCommand& s);
  /// lipm_gait: a gait path (path coordinates per generator tick) at `t` seconds into the
  /// current step, clamped to the step (linear between ticks), and the tick it falls in.
  Vec2 gait_at(const std::vector<Vec2>& path, double t, std::size_t* tick = nullptr) const;
  /// The pose in W of the point (s along, l left) of the current step's path at step time t.
  Pose path_pose(const Vec2& sl, double t) const;
  void report_walking();
  double step_duration() const;
};

}  // namespace vgrasp::control

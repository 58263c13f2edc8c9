#pragma once
// The simulated robot under MuJoCo physics behind control::RobotInterface, the interface the
// kinematic model and the control client's robot bridges implement, so that robot_sim can
// serve it in place of the kinematic robot.
//  * Neck, arm and gripper: the commands become the joint servo's targets (clamped to the
//    joint limits); the servo runs at every 1 ms physics step, torques clamped to the
//    motors' (mjcf.hpp). The gripper is its fingers: the opening read is theirs, and they
//    stop on whatever they close on.
//  * Walking: each commanded step is the walking generator's plan of two swings from
//    standing to standing (the sequential gait of the thesis, as the kinematic model walks),
//    along the step's arc, backwards for a negative length, chained in the frame the previous
//    plan ended in; the legs follow it through the leg IK at the generator's tick, the
//    pelvis placed so that the whole body's CoM is on the reference (LegPostures), the
//    soles' commanded roll, pitch and height adjusted by the balance stabiliser
//    (control::BalanceStabiliser: DCM feedback, ZMP distribution, foot damping and force
//    difference control) from the ankle sensors and the leg odometry.
//    A step's sideways part (StepCommand::lateral_m) is walked after its arc as a side step
//    of its own (control::make_side_step_plan: the foot on that side first), counted as one
//    step with it.
//  * read(): the robot as it knows itself. X_WB is its leg odometry (control::LegOdometry:
//    encoders, the gait's phase, the IMU's gyro), never the physics' truth, which true_X_WB()
//    gives the judge and the report. The walking sample carries the generator's references
//    and the ZMP from the ankle force/torque sensors, placed in W by the odometry. The IMU
//    (pelvis gyro and accelerometer) runs an attitude filter (control::AttitudeFilter) at
//    every physics step; its gravity direction and the gyro go out as RobotState's IMU, for the
//    safety layer's fall detector.
#include <array>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "vgrasp/control/attitude.hpp"
#include "vgrasp/control/balance.hpp"
#include "vgrasp/control/leg_odometry.hpp"
#include "vgrasp/control/robot_model.hpp"
#include "vgrasp/sim/mjcf.hpp"
#include "vgrasp/sim/mujoco_model.hpp"
#include "vgrasp/sim/physics_walk.hpp"

namespace vgrasp::sim {

struct MujocoRobotOptions {
  control::WalkingParams walking;   ///< per step; its step_length_m is each command's
  double step_pause_s = 0.2;        ///< standing between two queued steps
  double servo_settle_s = 0.05;
  /// The balance stabiliser while walking (control::BalanceStabiliser on the ankle sensors,
  /// the encoders and the leg odometry); std::nullopt: the gait open loop.
  std::optional<control::BalanceOptions> balance = control::BalanceOptions{};
  /// The whole body's CoM (arm and neck where they are when a step starts) on the
  /// reference, rather than the pelvis point p_BCoM.
  bool whole_body_com = true;
  MjcfWorld world;                  ///< the table and box, if any (the robot starts at X_WB0)
};

class MujocoRobot final : public control::RobotInterface {
 public:
  /// The robot standing with its pelvis at X_WB0 (its CoM height from the description).
  MujocoRobot(control::RobotDescription description, MujocoRobotOptions options, const Pose& X_WB0 = Pose::Identity());
  control::RobotState read() const override { return state_; }
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const control::Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<control::StepCommand>& steps) override;
  void stop_walking() override;

  /// Advances the world by dt > 0 seconds.
  void step(double dt);
  /// The physics' truth (for the judge, the renderer and the report only): pelvis, camera
  /// (optical frame), gripper point, and the box's centre (identity when the world has none).
  Pose true_X_WB() const;
  Pose true_X_WC() const { return model_->site_pose(camera_site_); }
  Pose true_X_WG() const { return model_->site_pose(gripper_site_); }
  Pose true_X_WK() const { return box_ >= 0 ? model_->body_pose(box_) : Pose::Identity(); }
  /// The pelvis fell: below 0.45 m or tilted beyond 30 deg (then nothing more is walked).
  bool fallen() const { return fallen_; }
  MujocoModel& model() { return *model_; }
  const MujocoModel& model() const { return *model_; }

 private:
  void start_step(const control::StepCommand& s);
  void start_side_step(double lateral_m);
  void walk_tick();
  void read_state();
  control::BalanceInput balance_input() const;
  /// Both soles' sensors, the soles placed by the encoders from the pelvis pose X_WB.
  std::array<control::SoleMeasurement, 2> soles(const Pose& X_WB) const;

  control::RobotDescription d_;
  MujocoRobotOptions o_;
  std::unique_ptr<MujocoModel> model_;
  JointServo servo_;
  control::LegOdometry odometry_;
  control::AttitudeFilter attitude_;
  control::RobotState state_;
  std::deque<control::StepCommand> queue_;
  std::unique_ptr<control::WalkingPatternGenerator> gen_;
  bool walking_ = false, fallen_ = false, backwards_ = false;
  double pending_lateral_m_ = 0.0;  ///< the current step's sideways part, walked after its arc
  double pause_left_ = 0.0, tick_left_ = 0.0;
  Pose X_W_plan_ = Pose::Identity();  ///< the frame the current (or last) plan started in
  Pose X_W_plan_end_ = Pose::Identity();
  Pose X_WB_cmd_ = Pose::Identity();  ///< the pelvis the legs were last commanded for
  control::WalkingReference ref_;
  std::unique_ptr<LegPostures> legs_;
  std::optional<control::BalanceStabiliser> stabiliser_;
  int root_ = -1, pelvis_ = -1, gyro_ = -1, accel_ = -1, force_[2] = {-1, -1}, torque_[2] = {-1, -1}, sole_[2] = {-1, -1};
  std::vector<int> neck_, arm_, leg_right_, leg_left_;
  int finger_ = -1, finger_b_ = -1, camera_site_ = -1, gripper_site_ = -1, box_ = -1;
  /// The servo's axes, looked up once: neck (2), right arm (6), right and left leg (6 each), hand.
  std::vector<JointServo::Axis*> neck_axes_, arm_axes_, right_axes_, left_axes_;
  JointServo::Axis* hand_axis_ = nullptr;
};

}  // namespace vgrasp::sim

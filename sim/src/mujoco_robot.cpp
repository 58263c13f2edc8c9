// The robot under physics behind RobotInterface (see mujoco_robot.hpp).
#include "vgrasp/sim/mujoco_robot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/control/leg_ik.hpp"
#include "vgrasp/sim/physics_walk.hpp"

namespace vgrasp::sim {

namespace {

double clamp_joint(const control::JointSpec& j, double q) { return std::clamp(q, j.min_rad, j.max_rad); }

/// A pose of a plan walked backwards: mirrored in the plan's x (positions' x and headings negated).
Pose mirrored(const Pose& X) {
  const Eigen::Matrix3d M = Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal();
  Pose out = Pose::Identity();
  out.linear() = M * X.linear() * M;
  out.translation() = M * X.translation();
  return out;
}

}  // namespace

MujocoRobot::MujocoRobot(control::RobotDescription description, MujocoRobotOptions options, const Pose& X_WB0)
    : d_(std::move(description)), o_(std::move(options)), odometry_(d_) {
  o_.walking.validate();
  const double pelvis_height = d_.com_height_m - d_.p_BCoM.z();
  o_.world.pelvis_height_m = pelvis_height;
  model_ = std::make_unique<MujocoModel>(make_mjcf(d_, o_.world));
  servo_ = JointServo::for_model(*model_, o_.servo_settle_s);
  Pose X0 = X_WB0;
  X0.translation().z() = pelvis_height;
  hold_standing(*model_, servo_, d_, X0);
  X_WB_cmd_ = X0;
  auto& m = *model_;
  legs_ = std::make_unique<LegPostures>(d_, make_mjcf(d_, o_.world), o_.whole_body_com);
  // The plans start where the body's CoM is (the whole body's with whole_body_com, whose
  // height is then the LIPM's z_c), so the first step does not jerk the pelvis onto another
  // point and the pelvis walks at the height the kinematic robot does.
  Vec3 p_start = X0.translation();
  if (o_.whole_body_com) {
    m.forward();
    const double* c = m.data()->subtree_com + 3 * m.body("pelvis");
    p_start = Vec3(c[0], c[1], c[2]);
    o_.walking.com_height_m = p_start.z() - 0.002;  // hold_standing's settling gap
  }
  if (o_.balance)
    stabiliser_.emplace(o_.walking.com_height_m, o_.walking.gravity_m_s2, d_.foot_length_m, d_.foot_width_m, *o_.balance);
  X_W_plan_ = X_W_plan_end_ = Pose(Eigen::Translation3d(p_start.x(), p_start.y(), 0.0)) *
                              Pose(Eigen::AngleAxisd(std::atan2(X0.linear()(1, 0), X0.linear()(0, 0)), Vec3::UnitZ()));
  root_ = m.joint("root");
  pelvis_ = m.body("pelvis");
  gyro_ = m.sensor("imu_gyro");
  accel_ = m.sensor("imu_accel");
  force_[0] = m.sensor("r_ankle_force");
  force_[1] = m.sensor("l_ankle_force");
  torque_[0] = m.sensor("r_ankle_torque");
  torque_[1] = m.sensor("l_ankle_torque");
  sole_[0] = m.site("r_sole");
  sole_[1] = m.site("l_sole");
  for (const auto& j : d_.neck.joints) neck_.push_back(m.joint(j.name));
  for (const auto& j : d_.right_arm.joints) arm_.push_back(m.joint(j.name));
  for (const auto& j : d_.right_leg.joints) leg_right_.push_back(m.joint(j.name));
  for (const auto& j : d_.left_leg.joints) leg_left_.push_back(m.joint(j.name));
  finger_ = m.joint("r_finger_a");
  finger_b_ = m.joint("r_finger_b");
  camera_site_ = m.site("camera");
  gripper_site_ = m.site("r_gripper");
  box_ = mj_name2id(m.model(), mjOBJ_BODY, "box");
  // The axes vector is complete: pointers into it stay valid.
  for (const auto& j : d_.neck.joints) neck_axes_.push_back(&servo_.axis(m, j.name));
  for (const auto& j : d_.right_arm.joints) arm_axes_.push_back(&servo_.axis(m, j.name));
  for (const auto& j : d_.right_leg.joints) right_axes_.push_back(&servo_.axis(m, j.name));
  for (const auto& j : d_.left_leg.joints) left_axes_.push_back(&servo_.axis(m, j.name));
  hand_axis_ = &servo_.axis(m, "r_finger_a");
  control::Vec6d q_right, q_left;
  for (int i = 0; i < 6; ++i) {
    q_right[i] = m.qpos(leg_right_[i]);
    q_left[i] = m.qpos(leg_left_[i]);
  }
  odometry_.reset(X0, q_right, q_left);
  attitude_.reset(X0.linear());
  command_gripper(d_.gripper.max_rad);
  const double open = 0.5 * d_.gripper.max_rad;
  m.set_qpos(finger_, open);
  m.set_qpos(m.joint("r_finger_b"), open);
  m.forward();
  gen_ = std::make_unique<control::PreviewWalkingGenerator>();
  read_state();
}

void MujocoRobot::command_neck(const Vec2& q, const Vec2& qd) {
  for (int i = 0; i < 2; ++i) {
    auto& a = *neck_axes_[static_cast<std::size_t>(i)];
    a.target = clamp_joint(d_.neck.joints[i], q[i]);
    a.target_velocity = a.target == q[i] ? qd[i] : 0.0;
  }
}

void MujocoRobot::command_arm(const control::Vec6d& q) {
  for (int i = 0; i < 6; ++i) arm_axes_[static_cast<std::size_t>(i)]->target = clamp_joint(d_.right_arm.joints[i], q[i]);
}

void MujocoRobot::command_gripper(double opening_m) {
  hand_axis_->target = 0.5 * std::clamp(opening_m, d_.gripper.min_rad, d_.gripper.max_rad);
}

void MujocoRobot::command_steps(const std::vector<control::StepCommand>& steps) {
  queue_.assign(steps.begin(), steps.end());
  state_.steps_queued = static_cast<int>(queue_.size());
  state_.standing_still = !walking_ && queue_.empty();
}

void MujocoRobot::stop_walking() {
  queue_.clear();
  state_.steps_queued = 0;
  state_.standing_still = !walking_;
}

Pose MujocoRobot::true_X_WB() const { return model_->body_pose(pelvis_); }

void MujocoRobot::start_step(const control::StepCommand& s) {
  // The arc (forward or back) first, then the sideways part as a side step of its own; a
  // step with no length is the side step alone.
  if (s.length_m == 0.0) {
    start_side_step(s.lateral_m);
    return;
  }
  control::WalkingParams P = o_.walking;
  P.step_length_m = std::abs(s.length_m);
  backwards_ = s.length_m < 0;
  const control::PathMap path = std::isfinite(s.turn_radius_m) ? control::PathMap::arc(s.turn_radius_m) : control::PathMap();
  gen_->reset(control::make_footstep_plan(P, 2, path));
  X_W_plan_end_ = X_W_plan_ * control::step_displacement({s.length_m, s.turn_radius_m, 0.0});
  pending_lateral_m_ = s.lateral_m;
  walking_ = true;
  legs_->sync(*model_);
  if (stabiliser_) stabiliser_->reset();
}

void MujocoRobot::start_side_step(double lateral_m) {
  gen_->reset(control::make_side_step_plan(o_.walking, lateral_m));
  backwards_ = false;
  X_W_plan_end_ = X_W_plan_ * Pose(Eigen::Translation3d(0.0, lateral_m, 0.0));
  pending_lateral_m_ = 0.0;
  walking_ = true;
  legs_->sync(*model_);
  if (stabiliser_) stabiliser_->reset();
}

void MujocoRobot::walk_tick() {
  const double dt = o_.walking.dt_s;
  auto& m = *model_;
  const Pose X = m.body_pose(pelvis_);
  if (X.translation().z() < 0.45 || X.linear()(2, 2) < std::cos(0.52)) fallen_ = true;
  if (!walking_ && !queue_.empty() && !fallen_) {
    if (pause_left_ > 0) {
      pause_left_ -= dt;
    } else {
      start_step(queue_.front());
      queue_.pop_front();
    }
  }
  if (walking_) {
    control::WalkingReference r;
    if (!gen_->next(r)) {
      walking_ = false;
      X_W_plan_ = X_W_plan_end_;
      if (pending_lateral_m_ != 0.0) {
        start_side_step(pending_lateral_m_);  // the step's sideways part, from where the arc ended
      } else {
        ++state_.steps_done;
        pause_left_ = o_.step_pause_s;
      }
    } else {
      // The plan's references in W: mirrored for a back step, then in the plan's frame.
      auto place = [&](const Pose& X_P) { return X_W_plan_ * (backwards_ ? mirrored(X_P) : X_P); };
      ref_ = r;
      ref_.p_W_com = place(Pose(Eigen::Translation3d(r.p_W_com))).translation();
      ref_.a_W_com = place(Pose(Eigen::Translation3d(r.a_W_com))).translation() - place(Pose::Identity()).translation();
      ref_.p_W_zmp_ref = place(Pose(Eigen::Translation3d(r.p_W_zmp_ref.x(), r.p_W_zmp_ref.y(), 0.0))).translation().head<2>();
      ref_.X_WF_right = place(r.X_WF_right);
      ref_.X_WF_left = place(r.X_WF_left);
      const Pose heading = place(Pose(Eigen::AngleAxisd(r.pelvis_yaw_rad, Vec3::UnitZ())));
      ref_.pelvis_yaw_rad = std::atan2(heading.linear()(1, 0), heading.linear()(0, 0));
      control::WalkingReference commanded = ref_;
      if (stabiliser_) {
        const control::BalanceOutput& out = stabiliser_->update(balance_input(), dt);
        commanded.X_WF_right = control::BalanceStabiliser::adjusted(ref_.X_WF_right, out.foot_tilt_rad[0], out.foot_dz_m[0]);
        commanded.X_WF_left = control::BalanceStabiliser::adjusted(ref_.X_WF_left, out.foot_tilt_rad[1], out.foot_dz_m[1]);
      }
      if (!fallen_ && legs_->solve(commanded)) {
        X_WB_cmd_ = legs_->X_WB();
        const Eigen::VectorXd& q_right = legs_->q_right();
        const Eigen::VectorXd& q_left = legs_->q_left();
        for (std::size_t i = 0; i < 6; ++i) {
          auto& a = *right_axes_[i];
          auto& b = *left_axes_[i];
          const auto j = static_cast<Eigen::Index>(i);
          a.target_velocity = (q_right[j] - a.target) / dt;
          b.target_velocity = (q_left[j] - b.target) / dt;
          a.target = q_right[j];
          b.target = q_left[j];
        }
      }
    }
  }
  if (!walking_)
    for (std::size_t i = 0; i < 6; ++i) right_axes_[i]->target_velocity = left_axes_[i]->target_velocity = 0.0;
  control::Vec6d qr, ql;
  for (int i = 0; i < 6; ++i) {
    qr[i] = m.qpos(leg_right_[i]);
    ql[i] = m.qpos(leg_left_[i]);
  }
  odometry_.update(qr, ql, walking_ ? ref_.phase : control::SupportPhase::kDouble, m.sensor_vec3(gyro_), dt);
}

control::BalanceInput MujocoRobot::balance_input() const {
  control::BalanceInput in;
  in.zmp_ref = ref_.p_W_zmp_ref;
  in.phase = ref_.phase;
  const Pose& X_WB = odometry_.X_WB();
  in.pelvis_error_m = (X_WB.translation() - X_WB_cmd_.translation()).head<2>();
  in.soles = soles(X_WB);
  return in;
}

void MujocoRobot::step(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("MujocoRobot::step: dt must be > 0");
  auto& m = *model_;
  const double h = m.model()->opt.timestep;
  const double end = m.time() + dt - 0.5 * h;
  while (m.time() < end) {
    if (tick_left_ <= 0) {
      walk_tick();
      tick_left_ += o_.walking.dt_s;
    }
    servo_.apply(m);
    m.step();
    tick_left_ -= h;
    // The IMU's attitude filter at the physics' rate (a gyro sampled at the control tick
    // aliases the servos' vibration into a drift); the pelvis's own acceleration as far as
    // the robot knows it: the reference CoM's.
    attitude_.update(m.sensor_vec3(gyro_), m.sensor_vec3(accel_), h, walking_ ? ref_.a_W_com : Vec3::Zero());
  }
  read_state();
}

void MujocoRobot::read_state() {
  const auto& m = *model_;
  control::RobotState& s = state_;
  s.t_s = m.time();
  for (int i = 0; i < 2; ++i) {
    s.q_neck[i] = m.qpos(neck_[i]);
    s.qd_neck[i] = m.qvel(neck_[i]);
  }
  for (int i = 0; i < 6; ++i) s.q_arm[i] = m.qpos(arm_[i]);
  s.gripper_opening_m = m.qpos(finger_) + m.qpos(finger_b_);  // the inner faces' distance
  s.X_WB = odometry_.X_WB();
  s.phase = walking_ ? ref_.phase : control::SupportPhase::kDouble;
  s.steps_queued = static_cast<int>(queue_.size());
  s.standing_still = !walking_ && queue_.empty();
  // The walking sample: the references, and the ZMP of the ankle sensors placed by the odometry.
  s.has_walking = true;
  control::WalkingSample& w = s.walking;
  const Vec2 c = s.X_WB.translation().head<2>();
  w.p_W_com_ref = walking_ ? ref_.p_W_com : Vec3(c.x(), c.y(), o_.walking.com_height_m);
  w.p_W_zmp_ref = walking_ ? ref_.p_W_zmp_ref : c;
  const std::optional<Vec2> zmp = combined_cop(soles(s.X_WB));
  w.has_zmp_measured = zmp.has_value();
  if (zmp) w.p_W_zmp_measured = *zmp;
  s.has_imu = true;
  s.down_B = attitude_.down_B();
  s.gyro_B = m.sensor_vec3(gyro_);
}

std::array<control::SoleMeasurement, 2> MujocoRobot::soles(const Pose& X_WB) const {
  std::array<control::SoleMeasurement, 2> out;
  for (std::size_t k = 0; k < 2; ++k) {
    const std::vector<int>& joints = k == 0 ? leg_right_ : leg_left_;
    control::Vec6d q;
    for (std::size_t i = 0; i < 6; ++i) q[static_cast<Eigen::Index>(i)] = model_->qpos(joints[i]);
    out[k] = sole_measurement(*model_, force_[k], torque_[k], X_WB * control::forward_kinematics(k == 0 ? d_.right_leg : d_.left_leg, q));
  }
  return out;
}

}  // namespace vgrasp::sim

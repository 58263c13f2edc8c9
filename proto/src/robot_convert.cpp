#include "vgrasp/proto/robot_convert.hpp"

#include <cmath>
#include <sstream>

#include "vgrasp/proto/convert.hpp"

namespace vgrasp::proto {

namespace {

constexpr double kMaxAngle = 2 * M_PI;
constexpr double kMaxRate = 20.0;
constexpr int kMaxSteps = 64;
constexpr int kMaxWalkingSamples = 512;

template <class Repeated>
void check_values(std::ostringstream& err, const char* field, const Repeated& v, int count, double max_abs) {
  if (v.size() != count) {
    err << field << ": expected " << count << " values, got " << v.size() << "; ";
    return;
  }
  for (int i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]) || std::abs(v[i]) > max_abs) {
      err << field << "[" << i << "]: expected a finite value within +-" << max_abs << ", got " << v[i] << "; ";
      return;
    }
}

/// A finite point within 1 km of the origin.
bool usable_point(const v1::Vector3& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()) && std::abs(p.x()) <= 1e3 &&
         std::abs(p.y()) <= 1e3 && std::abs(p.z()) <= 1e3;
}

void set_point(v1::Vector3& out, double x, double y, double z) {
  out.set_x(x);
  out.set_y(y);
  out.set_z(z);
}

std::string join(const std::ostringstream& s) {
  std::string out = s.str();
  if (out.size() >= 2) out.resize(out.size() - 2);
  return out;
}

std::string validate_step(const v1::WalkStep& s) {
  std::ostringstream err;
  if (!std::isfinite(s.length_m()) || s.length_m() < -0.2 || s.length_m() > 0.5)
    err << "length_m: expected -0.2..0.5, got " << s.length_m() << "; ";
  if (!std::isfinite(s.lateral_m()) || std::abs(s.lateral_m()) > 0.2)
    err << "lateral_m: expected -0.2..0.2, got " << s.lateral_m() << "; ";
  if (std::isnan(s.turn_radius_m()) || std::abs(s.turn_radius_m()) < 0.05)
    err << "turn_radius_m: expected |r_c| >= 0.05 or +-inf, got " << s.turn_radius_m() << "; ";
  return join(err);
}

}  // namespace

std::string validate(const v1::WalkingSample& w) {
  std::ostringstream err;
  if (!std::isfinite(w.t_s()) || w.t_s() < 0) err << "t_s: expected a finite time >= 0, got " << w.t_s() << "; ";
  if (!usable_point(w.p_w_com_ref())) err << "p_W_com_ref: expected a finite point within 1 km; ";
  if (!usable_point(w.p_w_zmp_ref())) err << "p_W_zmp_ref: expected a finite point within 1 km; ";
  if (w.has_p_w_zmp_measured() && !usable_point(w.p_w_zmp_measured()))
    err << "p_W_zmp_measured: expected a finite point within 1 km; ";
  return join(err);
}

std::string validate(const v1::ControlStatus& s) {
  std::ostringstream err;
  if (s.state().empty() || s.state().size() > 32) err << "state: expected 1..32 characters, got " << s.state().size() << "; ";
  if (s.reason().size() > 4096) err << "reason: expected at most 4096 characters, got " << s.reason().size() << "; ";
  if (s.robot_name().size() > 64) err << "robot_name: expected at most 64 characters, got " << s.robot_name().size() << "; ";
  if (!std::isfinite(s.t_s())) err << "t_s: expected a finite time, got " << s.t_s() << "; ";
  if (s.has_robot())
    if (const std::string p = validate(s.robot()); !p.empty()) err << "robot." << p << "; ";
  if (s.planned_steps_size() > kMaxSteps)
    err << "planned_steps: expected at most " << kMaxSteps << " steps, got " << s.planned_steps_size() << "; ";
  else
    for (int i = 0; i < s.planned_steps_size(); ++i)
      if (const std::string p = validate_step(s.planned_steps(i)); !p.empty()) {
        err << "planned_steps[" << i << "]." << p << "; ";
        break;
      }
  if (!std::isfinite(s.gaze_error_x()) || !std::isfinite(s.gaze_error_y()) || std::abs(s.gaze_error_x()) > 1e3 ||
      std::abs(s.gaze_error_y()) > 1e3)
    err << "gaze_error: expected finite normalised coordinates; ";
  if (s.has_x_wo())
    if (const std::string p = validate_pose(s.x_wo()); !p.empty()) err << "X_WO." << p << "; ";
  if (!std::isfinite(s.table_half_width_m()) || s.table_half_width_m() < 0 || s.table_half_width_m() > 10)
    err << "table_half_width_m: expected 0..10, got " << s.table_half_width_m() << "; ";
  if (s.walking_size() > kMaxWalkingSamples)
    err << "walking: expected at most " << kMaxWalkingSamples << " samples, got " << s.walking_size() << "; ";
  else
    for (int i = 0; i < s.walking_size(); ++i)
      if (const std::string p = validate(s.walking(i)); !p.empty()) {
        err << "walking[" << i << "]." << p << "; ";
        break;
      }
  return join(err);
}

std::string validate(const v1::RobotCommand& c) {
  std::ostringstream err;
  switch (c.command_case()) {
    case v1::RobotCommand::kNeck:
      check_values(err, "neck.q_rad", c.neck().q_rad(), 2, kMaxAngle);
      check_values(err, "neck.qd_rad_s", c.neck().qd_rad_s(), 2, kMaxRate);
      break;
    case v1::RobotCommand::kArm:
      check_values(err, "arm.q_rad", c.arm().q_rad(), 6, kMaxAngle);
      break;
    case v1::RobotCommand::kGripper:
      if (!std::isfinite(c.gripper().opening_m()) || c.gripper().opening_m() < 0 || c.gripper().opening_m() > 0.5)
        err << "gripper.opening_m: expected 0..0.5, got " << c.gripper().opening_m() << "; ";
      break;
    case v1::RobotCommand::kSteps:
      if (c.steps().steps_size() > kMaxSteps)
        err << "steps: expected at most " << kMaxSteps << " steps, got " << c.steps().steps_size() << "; ";
      else
        for (int i = 0; i < c.steps().steps_size(); ++i) {
          const std::string p = validate_step(c.steps().steps(i));
          if (!p.empty()) {
            err << "steps[" << i << "]." << p << "; ";
            break;
          }
        }
      break;
    case v1::RobotCommand::kStopWalking:
      break;
    case v1::RobotCommand::COMMAND_NOT_SET:
      err << "command: not set; ";
      break;
  }
  return join(err);
}

std::string validate(const v1::RobotState& s) {
  std::ostringstream err;
  if (!std::isfinite(s.t_s()) || s.t_s() < 0) err << "t_s: expected a finite time >= 0, got " << s.t_s() << "; ";
  check_values(err, "q_neck_rad", s.q_neck_rad(), 2, kMaxAngle);
  check_values(err, "qd_neck_rad_s", s.qd_neck_rad_s(), 2, kMaxRate);
  check_values(err, "q_arm_rad", s.q_arm_rad(), 6, kMaxAngle);
  if (!std::isfinite(s.gripper_opening_m()) || s.gripper_opening_m() < 0 || s.gripper_opening_m() > 0.5)
    err << "gripper_opening_m: expected 0..0.5, got " << s.gripper_opening_m() << "; ";
  if (!s.has_x_wb()) err << "X_WB: missing; ";
  else if (const std::string p = validate_pose(s.x_wb()); !p.empty()) err << "X_WB." << p << "; ";
  else if (s.x_wb().translation_m().x() * s.x_wb().translation_m().x() +
               s.x_wb().translation_m().y() * s.x_wb().translation_m().y() > 1e6)
    err << "X_WB.translation_m: more than 1 km from the origin; ";
  if (s.has_walking())
    if (const std::string p = validate(s.walking()); !p.empty()) err << "walking." << p << "; ";
  if (s.has_imu()) {
    const auto& d = s.imu().down_b();
    const double n2 = d.x() * d.x() + d.y() * d.y() + d.z() * d.z();
    if (!s.imu().has_down_b() || !(std::abs(n2 - 1.0) < 0.01))
      err << "imu.down_B: expected a unit vector (gravity's direction in the pelvis frame); ";
    const auto& w = s.imu().gyro_b_rad_s();
    if (!(std::abs(w.x()) <= kMaxRate && std::abs(w.y()) <= kMaxRate && std::abs(w.z()) <= kMaxRate))
      err << "imu.gyro_B_rad_s: expected finite rates up to " << kMaxRate << " rad/s; ";
  }
  return join(err);
}

std::string validate(const v1::SimCameraFrame& f) {
  std::ostringstream err;
  if (f.width_px() < 1 || f.width_px() > 8192 || f.height_px() < 1 || f.height_px() > 8192)
    err << "width_px/height_px: expected 1..8192, got " << f.width_px() << "x" << f.height_px() << "; ";
  else if (f.bgr8().size() != static_cast<std::size_t>(f.width_px()) * f.height_px() * 3)
    err << "bgr8: expected " << static_cast<std::size_t>(f.width_px()) * f.height_px() * 3 << " bytes for "
        << f.width_px() << "x" << f.height_px() << " BGR, got " << f.bgr8().size() << "; ";
  if (!std::isfinite(f.sim_time_s()) || f.sim_time_s() < 0) err << "sim_time_s: expected >= 0, got " << f.sim_time_s() << "; ";
  return join(err);
}

std::string validate(const v1::SimAdvance& a) {
  if (!std::isfinite(a.dt_s()) || a.dt_s() <= 0 || a.dt_s() > 0.1)
    return "dt_s: expected 0 < dt_s <= 0.1, got " + std::to_string(a.dt_s());
  return "";
}

void apply(const v1::RobotCommand& c, control::RobotInterface& robot) {
  switch (c.command_case()) {
    case v1::RobotCommand::kNeck:
      robot.command_neck(Vec2(c.neck().q_rad(0), c.neck().q_rad(1)), Vec2(c.neck().qd_rad_s(0), c.neck().qd_rad_s(1)));
      break;
    case v1::RobotCommand::kArm: {
      control::Vec6d q;
      for (int i = 0; i < 6; ++i) q[i] = c.arm().q_rad(i);
      robot.command_arm(q);
      break;
    }
    case v1::RobotCommand::kGripper:
      robot.command_gripper(c.gripper().opening_m());
      break;
    case v1::RobotCommand::kSteps: {
      std::vector<control::StepCommand> steps;
      steps.reserve(static_cast<std::size_t>(c.steps().steps_size()));
      for (const auto& st : c.steps().steps()) steps.push_back(from_proto(st));
      robot.command_steps(steps);
      break;
    }
    case v1::RobotCommand::kStopWalking:
      robot.stop_walking();
      break;
    case v1::RobotCommand::COMMAND_NOT_SET:
      break;
  }
}

v1::SupportPhase to_proto(control::SupportPhase p) {
  switch (p) {
    case control::SupportPhase::kLeftSupport: return v1::LEFT_SUPPORT;
    case control::SupportPhase::kRightSupport: return v1::RIGHT_SUPPORT;
    default: return v1::DOUBLE_SUPPORT;
  }
}

control::SupportPhase from_proto(v1::SupportPhase p) {
  switch (p) {
    case v1::LEFT_SUPPORT: return control::SupportPhase::kLeftSupport;
    case v1::RIGHT_SUPPORT: return control::SupportPhase::kRightSupport;
    default: return control::SupportPhase::kDouble;
  }
}

void to_proto(const control::RobotState& s, v1::RobotState& out) {
  out.set_t_s(s.t_s);
  out.clear_q_neck_rad();
  out.clear_qd_neck_rad_s();
  out.clear_q_arm_rad();
  for (int i = 0; i < 2; ++i) {
    out.add_q_neck_rad(s.q_neck[i]);
    out.add_qd_neck_rad_s(s.qd_neck[i]);
  }
  for (int i = 0; i < 6; ++i) out.add_q_arm_rad(s.q_arm[i]);
  out.set_gripper_opening_m(s.gripper_opening_m);
  to_proto(s.X_WB, *out.mutable_x_wb());
  out.set_phase(to_proto(s.phase));
  out.set_standing_still(s.standing_still);
  out.set_steps_done(s.steps_done);
  out.set_steps_queued(static_cast<std::uint32_t>(std::max(0, s.steps_queued)));
  if (s.has_walking) to_proto(s.walking, s.t_s, *out.mutable_walking());
  else out.clear_walking();
  if (s.has_imu) {
    set_point(*out.mutable_imu()->mutable_down_b(), s.down_B.x(), s.down_B.y(), s.down_B.z());
    set_point(*out.mutable_imu()->mutable_gyro_b_rad_s(), s.gyro_B.x(), s.gyro_B.y(), s.gyro_B.z());
  } else {
    out.clear_imu();
  }
}

void to_proto(const control::WalkingSample& w, double t_s, v1::WalkingSample& out) {
  out.set_t_s(t_s);
  set_point(*out.mutable_p_w_com_ref(), w.p_W_com_ref.x(), w.p_W_com_ref.y(), w.p_W_com_ref.z());
  set_point(*out.mutable_p_w_zmp_ref(), w.p_W_zmp_ref.x(), w.p_W_zmp_ref.y(), 0.0);
  if (w.has_zmp_measured) set_point(*out.mutable_p_w_zmp_measured(), w.p_W_zmp_measured.x(), w.p_W_zmp_measured.y(), 0.0);
  else out.clear_p_w_zmp_measured();
}

control::WalkingSample from_proto(const v1::WalkingSample& w) {
  control::WalkingSample r;
  r.p_W_com_ref = Vec3(w.p_w_com_ref().x(), w.p_w_com_ref().y(), w.p_w_com_ref().z());
  r.p_W_zmp_ref = Vec2(w.p_w_zmp_ref().x(), w.p_w_zmp_ref().y());
  r.has_zmp_measured = w.has_p_w_zmp_measured();
  if (r.has_zmp_measured) r.p_W_zmp_measured = Vec2(w.p_w_zmp_measured().x(), w.p_w_zmp_measured().y());
  return r;
}

control::RobotState from_proto(const v1::RobotState& s) {
  control::RobotState r;
  r.t_s = s.t_s();
  for (int i = 0; i < 2; ++i) {
    r.q_neck[i] = s.q_neck_rad(i);
    r.qd_neck[i] = s.qd_neck_rad_s(i);
  }
  for (int i = 0; i < 6; ++i) r.q_arm[i] = s.q_arm_rad(i);
  r.gripper_opening_m = s.gripper_opening_m();
  r.X_WB = from_proto(s.x_wb());
  r.phase = from_proto(s.phase());
  r.standing_still = s.standing_still();
  r.steps_done = s.steps_done();
  r.steps_queued = static_cast<int>(s.steps_queued());
  r.has_walking = s.has_walking();
  if (r.has_walking) r.walking = from_proto(s.walking());
  r.has_imu = s.has_imu();
  if (r.has_imu) {
    const auto& d = s.imu().down_b();
    const auto& w = s.imu().gyro_b_rad_s();
    r.down_B = Vec3(d.x(), d.y(), d.z());
    r.gyro_B = Vec3(w.x(), w.y(), w.z());
  }
  return r;
}

void to_proto(const control::StepCommand& s, v1::WalkStep& out) {
  out.set_length_m(s.length_m);
  out.set_turn_radius_m(s.turn_radius_m);
  out.set_lateral_m(s.lateral_m);
}

control::StepCommand from_proto(const v1::WalkStep& s) { return {s.length_m(), s.turn_radius_m(), s.lateral_m()}; }

}  // namespace vgrasp::proto

#include "vgrasp/control/gaze.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vgrasp/control/kinematics.hpp"

namespace vgrasp::control {

Mat26 point_interaction_matrix(double x, double y, double Z) {
  if (!(Z > 0)) throw std::invalid_argument("point_interaction_matrix: depth must be > 0, got " + std::to_string(Z));
  Mat26 L;
  L << -1 / Z, 0, x / Z, x * y, -(1 + x * x), y,  //
      0, -1 / Z, y / Z, 1 + y * y, -x * y, -x;
  return L;
}

void GazeParams::validate() const {
  std::string e;
  if (!(lambda_per_s > 0)) e += "\n  gaze.lambda_per_s: must be > 0, got " + std::to_string(lambda_per_s);
  if (!(default_depth_m > 0)) e += "\n  gaze.default_depth_m: must be > 0, got " + std::to_string(default_depth_m);
  if (!(limit_margin_rad >= 0)) e += "\n  gaze.limit_margin_rad: must be >= 0, got " + std::to_string(limit_margin_rad);
  if (!e.empty()) throw std::invalid_argument("invalid gaze parameters:" + e);
}

Eigen::Matrix<double, 6, 1> camera_twist_from_body(const RobotDescription& robot, const Vec2& q_neck,
                                                   const BodyMotion& body) {
  const Pose X_BC = camera_in_pelvis(robot, q_neck.x(), q_neck.y());
  const Mat3 R_WC = body.X_WB.linear() * X_BC.linear();
  const Vec3 p_BC_W = body.X_WB.linear() * X_BC.translation();
  Eigen::Matrix<double, 6, 1> V;
  V.head<3>() = R_WC.transpose() * (body.v_WB + body.w_WB.cross(p_BC_W));
  V.tail<3>() = R_WC.transpose() * body.w_WB;
  return V;
}

GazeCommand gaze_control(const RobotDescription& robot, const GazeParams& p, const Vec2& q, const GazeMeasurement& m,
                         const BodyMotion* body, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("gaze_control: dt must be > 0, got " + std::to_string(dt));
  const double Z = m.depth_m > 0 ? m.depth_m : p.default_depth_m;
  const Vec2& e = m.s;  // desired feature: the image centre (0, 0)
  const Mat26 L = point_interaction_matrix(e.x(), e.y(), Z);
  Eigen::Matrix<double, 6, 1> V_body = Eigen::Matrix<double, 6, 1>::Zero();
  if (p.feed_forward && body != nullptr) V_body = camera_twist_from_body(robot, q, *body);
  const Vec2 e_body = L * V_body;  // image motion the body would cause

  GazeCommand c;
  if (p.mode == GazeMode::kThesis) {
    // Eq. (5.17): w = -lambda L^-1 e, L = [[0, -1], [1, 0]], L^-1 = [[0, 1], [-1, 0]].
    const Vec2 target = -(p.lambda_per_s * e + e_body);
    const double wx = target.y(), wy = -target.x();
    c.q_dot = Vec2(-wy, wx);  // pan from -w_y, tilt from w_x
  } else {
    ChainFrames f;
    ChainJacobian J;
    geometric_jacobian(robot.neck, q, J, f);
    const Mat3 R_CB = f.X_BT.linear().transpose();
    Eigen::Matrix<double, 6, 2> J_C;
    J_C.topRows<3>() = R_CB * J.topRows<3>();
    J_C.bottomRows<3>() = R_CB * J.bottomRows<3>();
    const Eigen::Matrix2d M = L * J_C;
    const Vec2 rhs = -(p.lambda_per_s * e + e_body);
    // Damped inverse: exact when M is well conditioned, bounded near singular gazes.
    const Eigen::Matrix2d MtM = M.transpose() * M;
    c.q_dot = (MtM + 1e-6 * Eigen::Matrix2d::Identity()).ldlt().solve(M.transpose() * rhs);
  }
  // Velocity saturation (direction kept), then the joint limits on the next command.
  double scale = 1.0;
  for (int i = 0; i < 2; ++i) {
    const double vmax = robot.neck.joints[static_cast<std::size_t>(i)].max_velocity_rad_s;
    if (std::abs(c.q_dot[i]) > vmax) scale = std::min(scale, vmax / std::abs(c.q_dot[i]));
  }
  c.velocity_saturated = scale < 1.0;
  c.q_dot *= scale;
  for (int i = 0; i < 2; ++i) {
    const JointSpec& j = robot.neck.joints[static_cast<std::size_t>(i)];
    const double lo = j.min_rad + p.limit_margin_rad, hi = j.max_rad - p.limit_margin_rad;
    const double next = q[i] + c.q_dot[i] * dt;
    c.q_next[i] = std::clamp(next, lo, hi);
    if (c.q_next[i] != next) {
      c.at_limit = true;
      c.q_dot[i] = (c.q_next[i] - q[i]) / dt;
    }
  }
  return c;
}

}  // namespace vgrasp::control

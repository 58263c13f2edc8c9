#include "vgrasp/control/kinematics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vgrasp::control {
namespace {

void check_size(const DhChain& chain, Eigen::Index n) {
  if (n != chain.size()) {
    throw std::invalid_argument(chain.name + ": expected " + std::to_string(chain.size()) + " joint angles, got " +
                                std::to_string(n));
  }
}

}  // namespace

Pose dh_transform(const DhLink& l, double q) {
  const double th = q + l.theta_offset_rad;
  const double ct = std::cos(th), st = std::sin(th);
  const double ca = std::cos(l.alpha_rad), sa = std::sin(l.alpha_rad);
  Pose X;
  Eigen::Matrix4d& M = X.matrix();
  M << ct, -st * ca, st * sa, l.a_m * ct,  //
      st, ct * ca, -ct * sa, l.a_m * st,   //
      0, sa, ca, l.d_m,                    //
      0, 0, 0, 1;
  return X;
}

Pose forward_kinematics(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_size(chain, q.size());
  Pose X = chain.X_B0;
  for (int i = 0; i < chain.size(); ++i) X = X * dh_transform(chain.links[static_cast<std::size_t>(i)], q[i]);
  return X * chain.X_nT;
}

void chain_frames(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, ChainFrames& out) {
  check_size(chain, q.size());
  out.n = chain.size();
  out.X_Bi[0] = chain.X_B0;
  for (int i = 0; i < out.n; ++i) {
    out.X_Bi[i + 1] = out.X_Bi[i] * dh_transform(chain.links[static_cast<std::size_t>(i)], q[i]);
  }
  out.X_BT = out.X_Bi[out.n] * chain.X_nT;
}

void geometric_jacobian(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, ChainJacobian& J,
                        ChainFrames& f) {
  chain_frames(chain, q, f);
  J.resize(6, f.n);
  const Vec3 p_T = f.X_BT.translation();
  for (int i = 0; i < f.n; ++i) {
    const Vec3 z = f.X_Bi[i].linear().col(2);
    J.block<3, 1>(0, i) = z.cross(p_T - f.X_Bi[i].translation());
    J.block<3, 1>(3, i) = z;
  }
}

Pose camera_in_pelvis(const RobotDescription& robot, double pan_rad, double tilt_rad) {
  const Eigen::Vector2d q(pan_rad, tilt_rad);
  return forward_kinematics(robot.neck, q);
}

Pose object_in_pelvis(const RobotDescription& robot, double pan_rad, double tilt_rad, const Pose& X_CO) {
  return camera_in_pelvis(robot, pan_rad, tilt_rad) * X_CO;
}

bool within_limits(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, double margin_rad) {
  check_size(chain, q.size());
  for (int i = 0; i < chain.size(); ++i) {
    const JointSpec& j = chain.joints[static_cast<std::size_t>(i)];
    if (!(q[i] >= j.min_rad + margin_rad && q[i] <= j.max_rad - margin_rad)) return false;
  }
  return true;
}

double limit_margin(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_size(chain, q.size());
  double m = 1e300;
  for (int i = 0; i < chain.size(); ++i) {
    const JointSpec& j = chain.joints[static_cast<std::size_t>(i)];
    m = std::min(m, std::min(q[i] - j.min_rad, j.max_rad - q[i]));
  }
  return m;
}

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

Vec6 pose_error(const Pose& X_target, const Pose& X) {
  Vec6 e;
  e.head<3>() = X_target.translation() - X.translation();
  e.tail<3>() = rotation_log(X_target.linear() * X.linear().transpose());
  return e;
}

}  // namespace vgrasp::control

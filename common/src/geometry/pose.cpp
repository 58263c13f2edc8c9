#include "vgrasp/geometry/pose.hpp"

#include <algorithm>
#include <cmath>

namespace vgrasp {

Pose make_pose(const Vec3& translation_m, const Eigen::Quaterniond& rotation) {
  Pose X = Pose::Identity();
  X.linear() = rotation.normalized().toRotationMatrix();
  X.translation() = translation_m;
  return X;
}

Mat3 rotation_exp(const Vec3& omega) {
  const double theta = omega.norm();
  if (theta < 1e-12) {
    Mat3 W;
    W << 0, -omega.z(), omega.y(), omega.z(), 0, -omega.x(), -omega.y(), omega.x(), 0;
    return Mat3::Identity() + W;
  }
  return Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
}

Mat3 rotation_left_jacobian(const Vec3& phi) {
  const double theta = phi.norm();
  Mat3 W;
  W << 0, -phi.z(), phi.y(), phi.z(), 0, -phi.x(), -phi.y(), phi.x(), 0;
  if (theta < 1e-6) return Mat3::Identity() + 0.5 * W + W * W / 6.0;  // series to second order
  const double t2 = theta * theta;
  return Mat3::Identity() + (1 - std::cos(theta)) / t2 * W + (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

Pose pose_from_rvec_tvec(const Vec3& rvec, const Vec3& tvec) {
  Pose X = Pose::Identity();
  X.linear() = rotation_exp(rvec);
  X.translation() = tvec;
  return X;
}

Vec3 rotation_log(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

double rotation_angle_between(const Pose& a, const Pose& b) {
  const Mat3 R = a.linear().transpose() * b.linear();
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c);
}

bool is_valid_pose(const Pose& X, double tol) {
  if (!X.matrix().allFinite()) return false;
  const Mat3 R = X.linear();
  if (!(R * R.transpose()).isApprox(Mat3::Identity(), tol)) return false;
  return std::abs(R.determinant() - 1.0) < tol;
}

}  // namespace vgrasp

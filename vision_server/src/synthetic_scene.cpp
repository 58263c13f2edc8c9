#include "vgrasp/vision_server/synthetic_scene.hpp"

#include <cmath>

namespace vgrasp::vision_server {

Pose synthetic_trajectory_X_CO(double t) {
  const Vec3 p(0.15 * std::sin(0.31 * t), 0.08 * std::sin(0.23 * t + 0.5), 1.0 + 0.3 * std::sin(0.17 * t));
  // Facing the camera: O = C turned half a turn about x (x right, y up, z towards the camera).
  const Eigen::AngleAxisd face(M_PI, Vec3::UnitX());
  const Eigen::AngleAxisd yaw(0.35 * std::sin(0.21 * t), Vec3::UnitY());
  const Eigen::AngleAxisd pitch(0.25 * std::sin(0.19 * t + 1.0), Vec3::UnitX());
  const Eigen::AngleAxisd roll(0.3 * std::sin(0.13 * t), Vec3::UnitZ());
  Pose X = Pose::Identity();
  X.linear() = (yaw * pitch * roll * face).toRotationMatrix();
  X.translation() = p;
  return X;
}

}  // namespace vgrasp::vision_server

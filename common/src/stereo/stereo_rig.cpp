#include "vgrasp/stereo/stereo_rig.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "vgrasp/vision/projection.hpp"

namespace vgrasp::stereo {
namespace {

std::string check_camera(const StereoCamera& c, const char* side, int width, int height) {
  const std::string f = std::string(side);
  if (!c.P.allFinite()) return f + ".P: expected finite numbers";
  const double det = c.P.leftCols<3>().determinant();
  if (!(std::abs(det) > 1e-12 * std::pow(c.P.leftCols<3>().norm(), 3)))
    return f + ".P: left 3x3 block is singular (not a finite camera)";
  if (!c.intrinsics) return {};
  const vision::CameraIntrinsics& in = *c.intrinsics;
  const std::string problem = in.validate();
  if (!problem.empty()) return f + ".intrinsics: " + problem;
  if (in.width != width || in.height != height)
    return f + ".intrinsics: image size " + std::to_string(in.width) + "x" +
           std::to_string(in.height) + " differs from the rig's " + std::to_string(width) + "x" +
           std::to_string(height);
  const Mat3 K = decompose(c.P).K;
  const Mat3 Ki = in.K();
  if ((K - Ki).cwiseAbs().maxCoeff() > 1e-3 * Ki(0, 0))
    return f + ".intrinsics: camera_matrix disagrees with the K of P's decomposition";
  return {};
}

bool has_distortion(const StereoCamera& c) {
  if (!c.intrinsics) return false;
  for (double d : c.intrinsics->distortion)
    if (d != 0.0) return true;
  return false;
}

}  // namespace

std::string validate(const StereoRig& rig) {
  if (rig.width <= 0 || rig.height <= 0)
    return "image_width/image_height: expected > 0, found " + std::to_string(rig.width) + "x" +
           std::to_string(rig.height);
  if (auto e = check_camera(rig.left, "left", rig.width, rig.height); !e.empty()) return e;
  if (auto e = check_camera(rig.right, "right", rig.width, rig.height); !e.empty()) return e;
  const Vec3 cL = decompose(rig.left.P).p_WC, cR = decompose(rig.right.P).p_WC;
  if (!((cL - cR).norm() > 1e-9)) return "P_L/P_R: both cameras have the same centre (no baseline)";
  return {};
}

Vec2 to_ideal_pixel(const StereoRig& rig, int i, const Vec2& uv) {
  const StereoCamera& c = rig.camera(i);
  if (!has_distortion(c)) return uv;
  const Vec2 xn = vision::undistort_pixel(*c.intrinsics, uv);
  const Mat3 K = c.intrinsics->K();
  const Vec3 h = K * Vec3(xn.x(), xn.y(), 1.0);
  return h.head<2>() / h.z();
}

Vec2 to_measured_pixel(const StereoRig& rig, int i, const Vec2& uv) {
  const StereoCamera& c = rig.camera(i);
  if (!has_distortion(c)) return uv;
  const Vec3 xn = c.intrinsics->K().inverse() * Vec3(uv.x(), uv.y(), 1.0);
  return vision::normalized_to_pixel(*c.intrinsics, xn.head<2>() / xn.z());
}

StereoRig rig_from_opencv(const vision::CameraIntrinsics& left,
                          const vision::CameraIntrinsics& right, const Mat3& R_RL,
                          const Vec3& t_RL_m, double rms_px) {
  StereoRig rig;
  rig.width = left.width;
  rig.height = left.height;
  rig.world_frame = "left_camera_optical";
  rig.rms_px = rms_px;
  rig.left.intrinsics = left;
  rig.right.intrinsics = right;
  Mat34 E = Mat34::Zero();
  E.leftCols<3>() = Mat3::Identity();
  rig.left.P = left.K() * E;
  E.leftCols<3>() = R_RL;
  E.col(3) = t_RL_m;
  rig.right.P = right.K() * E;
  return rig;
}

}  // namespace vgrasp::stereo

#pragma once
// A calibrated stereo pair as the modelling pipeline uses it: the two 3×4
// projection matrices (world W → ideal pixels) and, when the calibration
// came from OpenCV (chessboard route), each camera's intrinsics with Brown
// distortion so measured pixels can be undistorted before triangulation.
// The linear route (3D–2D pairs, the paper's Eq. (1)) gives P only. World
// unit: metres.

#include <optional>
#include <string>

#include "vgrasp/stereo/camera_matrix.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::stereo {

struct StereoCamera {
  Mat34 P = Mat34::Zero();  ///< W → ideal (undistorted) pixels
  /// Intrinsics and distortion of the measured image; K must agree with P's
  /// decomposition. std::nullopt: the images are taken as distortion-free.
  std::optional<vision::CameraIntrinsics> intrinsics;
};

struct StereoRig {
  StereoCamera left, right;
  int width = 0, height = 0;  ///< image size both cameras were calibrated at (pixels)
  std::string world_frame = "W";
  double rms_px = -1;  ///< calibration RMS reprojection error when known, else −1
  const StereoCamera& camera(int i) const { return i == 0 ? left : right; }
};

/// Empty when usable, otherwise what is wrong naming the field ("left.P:
/// not finite", "right.P: left 3×3 block is singular", "width: expected > 0").
std::string validate(const StereoRig& rig);

/// Measured (distorted) pixel → ideal pixel of camera `i` (identity without
/// distortion).
Vec2 to_ideal_pixel(const StereoRig& rig, int i, const Vec2& uv_measured);
/// Ideal pixel → measured (distorted) pixel, for drawing on the input images.
Vec2 to_measured_pixel(const StereoRig& rig, int i, const Vec2& uv_ideal);

/// The rig of two OpenCV-calibrated cameras: left camera at the world origin
/// (W = left optical frame), right camera at X_RL = [R | T] (OpenCV's
/// stereoCalibrate convention, p_R = R·p_L + T).
StereoRig rig_from_opencv(const vision::CameraIntrinsics& left,
                          const vision::CameraIntrinsics& right, const Mat3& R_RL,
                          const Vec3& t_RL_m, double rms_px = -1);

}  // namespace vgrasp::stereo

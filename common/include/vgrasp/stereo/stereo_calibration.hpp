#pragma once
// Stereo calibration, the two routes of the modelling system, both ending in
// a StereoRig (saved by io/stereo_calibration_yaml.hpp):
//  * chessboard pairs through OpenCV: each camera by Zhang's method
//    (vision::calibrate_chessboard, cv::calibrateCamera), then
//    cv::stereoCalibrate with the intrinsics fixed for the rig's R, T; the
//    world is the left camera's optical frame;
//  * known 3-D points and their pixels (the paper's calibration plate,
//    §4.1): a 3×4 matrix per camera by normalised DLT or the paper's
//    11-parameter h34 = 1 fit, with the reprojection error.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/stereo/camera_matrix.hpp"
#include "vgrasp/stereo/stereo_rig.hpp"
#include "vgrasp/vision/calibration.hpp"

namespace vgrasp::stereo {

struct StereoChessboardResult {
  bool ok = false;
  std::string error;
  StereoRig rig;
  Mat3 R_RL = Mat3::Identity();  ///< p_R = R_RL·p_L + t_RL
  Vec3 t_RL_m = Vec3::Zero();
  double rms_px = 0;     ///< stereoCalibrate's RMS over both images of the pairs used
  int pairs_used = 0;
  vision::CalibrationResult left, right;
};

/// `left[k]` and `right[k]` show the same board pose. Pairs where either
/// image's board was not found (or was dropped as an outlier) are skipped;
/// needs `options.min_images` usable pairs.
StereoChessboardResult calibrate_stereo_chessboard(const std::vector<cv::Mat>& left,
                                                   const std::vector<cv::Mat>& right,
                                                   const vision::CalibrationOptions& options);

enum class LinearMethod { kNormalisedDlt, kH34 };

struct LinearStereoResult {
  StereoRig rig;
  ReprojectionReport report[2];
  CameraDecomposition decomposition[2];
};

/// Throws std::invalid_argument (from calibrate_*) on fewer than 6 points or
/// mismatched sizes; the rig's image size is `width` × `height`.
LinearStereoResult calibrate_stereo_linear(const std::vector<Vec3>& p_W_left, const std::vector<Vec2>& uv_left,
                                           const std::vector<Vec3>& p_W_right, const std::vector<Vec2>& uv_right,
                                           int width, int height, LinearMethod method = LinearMethod::kNormalisedDlt);

}  // namespace vgrasp::stereo

#pragma once
// Stereo calibration files (OpenCV FileStorage YAML), one format for both
// calibration routes of the modelling system:
//   format: "vgrasp.stereo_calibration/1"
//   image_width, image_height            integers (pixels)
//   world_frame                          string (optional)
//   P_L, P_R                             3x4 opencv-matrix: world (metres) → ideal pixels
//   rms                                  optional RMS reprojection error (pixels)
// and, from the chessboard route (calibrateCamera + stereoCalibrate), optionally
//   camera_matrix_L, distortion_coefficients_L, camera_matrix_R, distortion_coefficients_R
// (then K must agree with P's decomposition), R, T (right from left, p_R = R·p_L + T).
// Every field is checked on load; errors name the file (or the given source
// name) and the field.
#include <optional>
#include <string>

#include "vgrasp/stereo/stereo_rig.hpp"

namespace vgrasp::io {

/// Throws std::runtime_error("NAME: FIELD: what was expected").
stereo::StereoRig load_stereo_calibration(const std::string& path);
/// The same from YAML text held in memory (`name` is used in messages).
stereo::StereoRig parse_stereo_calibration(const std::string& yaml_text, const std::string& name);

/// Writes the file; with R/T when given. Throws std::runtime_error when the
/// rig is invalid or the file cannot be written.
void save_stereo_calibration(const std::string& path, const stereo::StereoRig& rig,
                             const std::optional<std::pair<Mat3, Vec3>>& R_T_RL = std::nullopt);

}  // namespace vgrasp::io

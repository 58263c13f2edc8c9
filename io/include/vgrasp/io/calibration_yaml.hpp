#pragma once
// Camera calibration files in OpenCV FileStorage YAML, the format OpenCV's own
// calibration tools write: camera_matrix (3x3), distortion_coefficients (1xN or
// Nx1, N = 4, 5 or 8), image_width, image_height and optionally rms /
// avg_reprojection_error. Errors are std::runtime_error naming the file and field.

#include <optional>
#include <string>

#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::io {

struct CameraCalibrationFile {
  vision::CameraIntrinsics intrinsics;
  std::optional<double> rms_px;  ///< overall RMS reprojection error, when recorded
};

/// Throws std::runtime_error("FILE: FIELD: what was expected, what was found").
CameraCalibrationFile load_camera_calibration(const std::string& path);

/// Writes the file (overwriting); throws std::runtime_error when it cannot.
void save_camera_calibration(const std::string& path, const vision::CameraIntrinsics& intrinsics,
                             std::optional<double> rms_px = std::nullopt);

}  // namespace vgrasp::io

#pragma once
// Calibrating the simulated head camera as a user calibrates a real one: chessboard
// views (9 × 6 inner corners, 25 mm squares, on a white margin in front of a grey wall)
// rendered through the camera's true intrinsics at seeded random poses — 0.45–0.75 m
// away, tilted up to 43°, spread over the image — with blur and sensor noise, then
// the same calibration as the `calibrate` tool (vision::calibrate_chessboard). The
// vision side of the trials and the demo uses the result, never the renderer's values,
// so calibration error reaches every figure.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/vision/calibration.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::sim {

struct CalibrationViewsOptions {
  int views = 15;             ///< the fewest the usual advice accepts (15–25)
  double noise_sigma = 3.0;    ///< grey levels
  double blur_sigma_px = 0.8;
  std::uint64_t seed = 1;
};

/// The board views (BGR), each with every inner corner inside the image.
std::vector<cv::Mat> render_calibration_views(const vision::CameraIntrinsics& truth,
                                              const CalibrationViewsOptions& options = {});

/// render_calibration_views, then vision::calibrate_chessboard with the board's layout.
vision::CalibrationResult calibrate_simulated_camera(const vision::CameraIntrinsics& truth,
                                                     const CalibrationViewsOptions& options = {});

}  // namespace vgrasp::sim

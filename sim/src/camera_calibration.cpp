#include "vgrasp/sim/camera_calibration.hpp"

#include <stdexcept>
#include <string>

#include "vgrasp/vision/renderer.hpp"

namespace vgrasp::sim {

std::vector<cv::Mat> render_calibration_views(const vision::CameraIntrinsics& truth,
                                              const CalibrationViewsOptions& options) {
  if (options.views < 3)
    throw std::invalid_argument("render_calibration_views: views: expected >= 3, got " + std::to_string(options.views));
  vision::RenderOptions ro;
  ro.noise_sigma = options.noise_sigma;
  ro.blur_sigma_px = options.blur_sigma_px;
  return vision::render_chessboard_views(truth, options.views, options.seed, ro);
}

vision::CalibrationResult calibrate_simulated_camera(const vision::CameraIntrinsics& truth,
                                                     const CalibrationViewsOptions& options) {
  vision::CalibrationOptions co;  // the board above: 9 × 6, 25 mm
  vision::CalibrationResult r = vision::calibrate_chessboard(render_calibration_views(truth, options), co);
  if (r.ok) r.camera.frame_id = truth.frame_id;
  return r;
}

}  // namespace vgrasp::sim

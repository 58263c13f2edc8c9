#include "vgrasp/sim/camera_calibration.hpp"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

#include "vgrasp/vision/renderer.hpp"

namespace vgrasp::sim {

std::vector<cv::Mat> render_calibration_views(const vision::CameraIntrinsics& truth,
                                              const CalibrationViewsOptions& options) {
  if (options.views < 3) throw std::invalid_argument("render_calibration_views: views: expected >= 3, got " +
                                                     std::to_string(options.views));
  vision::RenderWorkspace ws;
  vision::RenderOptions ro;
  ro.noise_sigma = options.noise_sigma;
  ro.blur_sigma_px = options.blur_sigma_px;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> U(-1, 1);
  vision::ChessboardScene board;  // 9 × 6 inner corners, 25 mm
  std::vector<cv::Mat> out;
  for (int attempt = 0; static_cast<int>(out.size()) < options.views; ++attempt) {
    if (attempt > 50 * options.views) throw std::runtime_error("render_calibration_views: no board pose fits the image");
    const double z = 0.6 + 0.15 * U(rng);
    Pose X_CB = Pose::Identity();
    const Vec3 axis = Vec3(U(rng), U(rng), 0).normalized();
    X_CB.linear() = Eigen::AngleAxisd(0.25 * U(rng), Vec3::UnitZ()).toRotationMatrix() *
                    Eigen::AngleAxisd(0.75 * std::abs(U(rng)), axis).toRotationMatrix();
    const Vec3 centre_B(4 * board.square_m, 2.5 * board.square_m, 0);
    const Vec3 target_C(0.12 * U(rng) * z, 0.1 * U(rng) * z, z);
    X_CB.translation() = target_C - X_CB.linear() * centre_B;
    ro.seed = rng();
    board.X_CB = X_CB;
    const vision::ChessboardRender r = vision::render_chessboard(truth, board, ro, ws);
    if (r.all_corners_in_image) out.push_back(r.image.clone());
  }
  return out;
}

vision::CalibrationResult calibrate_simulated_camera(const vision::CameraIntrinsics& truth,
                                                     const CalibrationViewsOptions& options) {
  vision::CalibrationOptions co;  // the board above: 9 × 6, 25 mm
  vision::CalibrationResult r = vision::calibrate_chessboard(render_calibration_views(truth, options), co);
  if (r.ok) r.camera.frame_id = truth.frame_id;
  return r;
}

}  // namespace vgrasp::sim

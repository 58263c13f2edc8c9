#include "vgrasp/vision/calibration.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "vgrasp/vision/renderer.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
// Board views spread over the image with tilts up to ~45°, 0.45–0.8 m (the renderer's
// calibration views), σ = 2 grey levels, 0.6 px blur.
std::vector<cv::Mat> render_views(const CameraIntrinsics& cam, int n, std::uint64_t seed) {
  RenderOptions ro;
  ro.noise_sigma = 2;
  ro.blur_sigma_px = 0.6;
  return render_chessboard_views(cam, n, seed, ro);
}
}  // namespace

TEST(Calibration, RecoversKnownIntrinsicsAndDistortionFromRenderedBoards) {
  const CameraIntrinsics truth = default_synthetic_camera();
  const std::vector<cv::Mat> views = render_views(truth, 14, 5);
  CalibrationOptions opt;
  const CalibrationResult r = calibrate_chessboard(views, opt);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.images_used, 14);
  std::printf("calibration: rms %.3f px, fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f p1 %.5f p2 %.5f\n", r.rms_px,
              r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy, r.camera.distortion[0], r.camera.distortion[1],
              r.camera.distortion[2], r.camera.distortion[3]);
  // Documented tolerances: focal 0.5 %, principal point 2 px, k1 0.02, k2 0.06, p1/p2 1e-3, RMS < 0.1 px.
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.005 * truth.fx);
  EXPECT_NEAR(r.camera.fy, truth.fy, 0.005 * truth.fy);
  EXPECT_NEAR(r.camera.cx, truth.cx, 2.0);
  EXPECT_NEAR(r.camera.cy, truth.cy, 2.0);
  EXPECT_NEAR(r.camera.distortion[0], truth.distortion[0], 0.02);
  EXPECT_NEAR(r.camera.distortion[1], truth.distortion[1], 0.06);
  EXPECT_NEAR(r.camera.distortion[2], truth.distortion[2], 1e-3);
  EXPECT_NEAR(r.camera.distortion[3], truth.distortion[3], 1e-3);
  EXPECT_LT(r.rms_px, 0.1);
  EXPECT_EQ(r.camera.distortion.size(), 4u);
  for (const auto& info : r.images) {
    EXPECT_TRUE(info.used);
    EXPECT_GE(info.subpix_half_window, opt.min_window);
    EXPECT_LE(info.subpix_half_window, opt.max_window);
    EXPECT_NEAR(info.subpix_half_window, std::clamp(std::lround(0.3 * info.min_corner_distance_px), 2L, 11L), 0);
  }
}

TEST(Calibration, CorruptedImagesAreSkippedWithReasonsAndAnOutlierIsDropped) {
  const CameraIntrinsics truth = default_synthetic_camera();
  std::vector<cv::Mat> views = render_views(truth, 8, 9);
  // Corrupt: blank, wrong size, empty, and one view whose corners are perturbed (outlier):
  // a board rendered with a different camera (focal 10 % longer) pretends to be from this one.
  views.push_back(cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)));
  views.push_back(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0)));
  views.push_back(cv::Mat());
  CameraIntrinsics other = truth;
  other.fx *= 1.25;
  other.distortion = {0.3, 0, 0, 0};
  const std::vector<cv::Mat> odd = render_views(other, 1, 13);
  views.push_back(odd[0]);
  CalibrationOptions opt;
  opt.drop_outliers = true;
  const CalibrationResult r = calibrate_chessboard(views, opt);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.images[8].skip_reason, "board not found");
  EXPECT_NE(r.images[9].skip_reason.find("differs"), std::string::npos) << r.images[9].skip_reason;
  EXPECT_EQ(r.images[10].skip_reason, "empty image");
  EXPECT_TRUE(r.images[11].outlier);
  EXPECT_TRUE(r.recalibrated);
  EXPECT_FALSE(r.images[11].used);
  EXPECT_EQ(r.images_used, 8);
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.01 * truth.fx);
  // The per-image residual map shows the bad image: its largest residual exceeds every used one's.
  auto largest = [](const CalibrationImageInfo& info) {
    double m = 0;
    for (const cv::Point2f& d : info.residuals_px) m = std::max(m, static_cast<double>(std::hypot(d.x, d.y)));
    return m;
  };
  ASSERT_EQ(r.images[11].residuals_px.size(), 54u);
  for (int n = 0; n < 8; ++n) {
    ASSERT_EQ(r.images[static_cast<size_t>(n)].residuals_px.size(), 54u);
    EXPECT_LT(largest(r.images[static_cast<size_t>(n)]), largest(r.images[11]) / 3) << n;
  }
}

TEST(Calibration, TooFewUsableImagesIsAnErrorNamingEachImage) {
  std::vector<cv::Mat> views = {cv::Mat(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(255, 255, 255))};
  const CalibrationResult r = calibrate_chessboard(views, CalibrationOptions{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("[0] empty image"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("[1] board not found"), std::string::npos) << r.error;
  CalibrationOptions bad;
  bad.square_m = 0;
  EXPECT_THROW(calibrate_chessboard(views, bad), std::invalid_argument);
}

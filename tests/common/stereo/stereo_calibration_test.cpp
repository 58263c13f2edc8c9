// Both stereo calibration routes against ground truth: chessboard pairs
// rendered through a distorted OpenCV-style pair (calibrateCamera +
// stereoCalibrate), and the paper's calibration plate points through its
// printed H_L / H_R (normalised DLT and the h34 = 1 fit).
#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vgrasp/experiments/example_scene.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/stereo_calibration.hpp"
#include "vgrasp/stereo/triangulation.hpp"
#include "vgrasp/vision/renderer.hpp"

namespace vgrasp::stereo {
namespace {

TEST(StereoCalibration, ChessboardPairsRecoverTheRig) {
  ExampleOptions eo;
  eo.rig = ExampleRig::kOpenCv;
  eo.two_views = false;
  const StereoRig truth = make_example_scene(eo).rig;
  const vision::CameraIntrinsics camL = *truth.left.intrinsics, camR = *truth.right.intrinsics;
  const Mat3 R_RL = decompose(truth.right.P).R_CW;  // left = world
  const Vec3 t_RL = R_RL * -decompose(truth.right.P).p_WC;
  Pose X_RL = Pose::Identity();
  X_RL.linear() = R_RL;
  X_RL.translation() = t_RL;
  vision::RenderWorkspace wsL, wsR;
  vision::RenderOptions ro;
  ro.noise_sigma = 2;
  ro.blur_sigma_px = 0.6;
  vision::ChessboardScene cb;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<cv::Mat> L, R;
  int tries = 0;
  while (L.size() < 12 && ++tries < 500) {
    const double z = 0.55 + 0.12 * U(rng);
    Pose X = Pose::Identity();
    const Vec3 axis = Vec3(U(rng), U(rng), 0).normalized();
    X.linear() = Eigen::AngleAxisd(0.25 * U(rng), Vec3::UnitZ()).toRotationMatrix() *
                 Eigen::AngleAxisd(0.6 * std::abs(U(rng)), axis).toRotationMatrix();
    X.translation() = Vec3(0.06 + 0.08 * U(rng) * z, 0.08 * U(rng) * z, z) - X.linear() * Vec3(4 * cb.square_m, 2.5 * cb.square_m, 0);
    ro.seed = rng();
    cb.X_CB = X;
    const auto l = vision::render_chessboard(camL, cb, ro, wsL);
    cb.X_CB = X_RL * X;
    const auto r = vision::render_chessboard(camR, cb, ro, wsR);
    if (!l.all_corners_in_image || !r.all_corners_in_image) continue;
    cv::Mat gl, gr;
    cv::cvtColor(l.image, gl, cv::COLOR_BGR2GRAY);
    cv::cvtColor(r.image, gr, cv::COLOR_BGR2GRAY);
    L.push_back(gl);
    R.push_back(gr);
  }
  ASSERT_EQ(L.size(), 12u);
  vision::CalibrationOptions opt;
  const StereoChessboardResult res = calibrate_stereo_chessboard(L, R, opt);
  ASSERT_TRUE(res.ok) << res.error;
  EXPECT_EQ(res.pairs_used, 12);
  EXPECT_LT(res.rms_px, 0.3);
  EXPECT_LT((res.t_RL_m - t_RL).norm(), 1.5e-3) << res.t_RL_m.transpose();
  EXPECT_LT(Eigen::AngleAxisd(res.R_RL * R_RL.transpose()).angle(), 0.1 * M_PI / 180);
  EXPECT_TRUE(validate(res.rig).empty());
  // A point 0.55 m ahead triangulates where it is.
  const Vec3 p(0.05, 0.02, 0.55);
  const Vec2 uL = project(truth.left.P, p), uR = project(truth.right.P, p);
  const Vec3 q = *triangulate(res.rig.left.P, res.rig.right.P, uL, uR);
  EXPECT_LT((q - p).norm(), 2e-3);
  // Mismatched inputs are an error, not a crash.
  EXPECT_FALSE(calibrate_stereo_chessboard(L, {R[0]}, opt).ok);
}

TEST(StereoCalibration, PlatePointsThroughThePapersMatricesByBothLinearFits) {
  const auto pts = paper::calibration_plate_points_m();
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0, 0.2);
  std::vector<Vec2> uvL, uvR;
  for (const Vec3& p : pts) {
    uvL.push_back(project(paper::H_L_m(), p) + Vec2(N(rng), N(rng)));
    uvR.push_back(project(paper::H_R_m(), p) + Vec2(N(rng), N(rng)));
  }
  for (LinearMethod m : {LinearMethod::kNormalisedDlt, LinearMethod::kH34}) {
    const LinearStereoResult r = calibrate_stereo_linear(pts, uvL, pts, uvR, 640, 480, m);
    EXPECT_TRUE(validate(r.rig).empty());
    EXPECT_LT(r.report[0].rms_px, 0.3);
    EXPECT_LT(r.report[1].rms_px, 0.3);
    const Vec3 c = decompose(paper::H_L_m()).p_WC;
    EXPECT_LT((r.decomposition[0].p_WC - c).norm(), 3e-3);  // camera centre within 3 mm at ~0.36 m
  }
  EXPECT_THROW(calibrate_stereo_linear({pts.begin(), pts.begin() + 4}, {uvL.begin(), uvL.begin() + 4}, pts, uvR, 640, 480),
               std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::stereo

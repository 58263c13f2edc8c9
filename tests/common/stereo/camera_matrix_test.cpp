#include "vgrasp/stereo/camera_matrix.hpp"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "vgrasp/experiments/paper_constants.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(CameraMatrix, DecomposesPaperMatricesToPublishedFigures) {
  const CameraDecomposition L = decompose(paper::H_L_m());
  const CameraDecomposition R = decompose(paper::H_R_m());
  std::printf("left : fx %.1f fy %.1f skew %.2f c (%.1f, %.1f) centre [m] %.4f %.4f %.4f\n",
              L.K(0, 0), L.K(1, 1), L.K(0, 1), L.K(0, 2), L.K(1, 2), L.p_WC.x(), L.p_WC.y(),
              L.p_WC.z());
  std::printf("right: fx %.1f fy %.1f skew %.2f c (%.1f, %.1f) centre [m] %.4f %.4f %.4f\n",
              R.K(0, 0), R.K(1, 1), R.K(0, 1), R.K(0, 2), R.K(1, 2), R.p_WC.x(), R.p_WC.y(),
              R.p_WC.z());
  const paper::AxesCrossing x = paper::optical_axes_crossing(paper::H_L_m(), paper::H_R_m());
  std::printf("baseline %.1f mm, axes %.2f deg apart, crossing %.3f / %.3f m (gap %.1f mm) at "
              "[%.4f %.4f %.4f] m\n",
              (L.p_WC - R.p_WC).norm() * 1e3, x.angle_rad / kDeg, x.distance_L_m, x.distance_R_m,
              x.gap_m * 1e3, x.p_W.x(), x.p_W.y(), x.p_W.z());
  EXPECT_NEAR(L.K(0, 0), 1955, 5);
  EXPECT_NEAR(R.K(0, 0), 1928, 5);
  EXPECT_NEAR(L.K(1, 1), 2068, 5);
  EXPECT_NEAR(R.K(1, 1), 2060, 5);
  EXPECT_NEAR(L.K(0, 2), 258, 3);
  EXPECT_NEAR(L.K(1, 2), 174, 3);
  EXPECT_NEAR(R.K(0, 2), 285, 3);
  EXPECT_NEAR(R.K(1, 2), 171, 3);
  EXPECT_LT(std::abs(L.K(0, 1)), 0.02 * L.K(0, 0));
  EXPECT_LT(std::abs(R.K(0, 1)), 0.02 * R.K(0, 0));
  EXPECT_NEAR((L.p_WC - R.p_WC).norm(), 0.261, 0.002);
  EXPECT_NEAR(x.angle_rad / kDeg, 40.6, 0.3);
  EXPECT_GT(std::min(x.distance_L_m, x.distance_R_m), 0.355);
  EXPECT_LT(std::max(x.distance_L_m, x.distance_R_m), 0.395);
  // "Right" camera is on the −x side of the "left" one (seeds README).
  EXPECT_LT(R.p_WC.x(), L.p_WC.x());
  EXPECT_NEAR(L.R_CW.determinant(), 1.0, 1e-12);
  EXPECT_LT((L.R_CW * L.R_CW.transpose() - Mat3::Identity()).norm(), 1e-12);
}

TEST(CameraMatrix, ComposeInvertsDecompose) {
  for (const Mat34& P : {paper::H_L_m(), paper::H_R_m()}) {
    const CameraDecomposition d = decompose(P);
    EXPECT_LT((compose(d.K, d.R_CW, d.p_WC) - P).norm(), 1e-9 * P.norm());
    EXPECT_LT((d.scale * d.K * (Mat34() << d.R_CW, -d.R_CW * d.p_WC).finished() - P).norm(),
              1e-9 * P.norm());
  }
}

TEST(CameraMatrix, PlatePointsAreInsideBothImagesAndInFront) {
  const auto pts = paper::calibration_plate_points_m();
  ASSERT_EQ(pts.size(), 99u);
  for (const Vec3& p : pts) {
    for (const Mat34& P : {paper::H_L_m(), paper::H_R_m()}) {
      const Vec2 uv = project(P, p);
      EXPECT_GT(depth_in_camera(P, p), 0.2);
      EXPECT_GE(uv.x(), 0);
      EXPECT_LT(uv.x(), paper::kImageWidth);
      EXPECT_GE(uv.y(), 0);
      EXPECT_LT(uv.y(), paper::kImageHeight);
    }
  }
}

TEST(CameraMatrix, BothLinearFitsRecoverPaperMatrixFromExactPoints) {
  const auto pts = paper::calibration_plate_points_m();
  std::vector<Vec2> uv;
  for (const Vec3& p : pts) uv.push_back(project(paper::H_L_m(), p));
  const Mat34 P1 = calibrate_h34(pts, uv), P2 = calibrate_dlt(pts, uv);
  EXPECT_LT((P1 - paper::H_L_m()).norm(), 1e-6 * paper::H_L_m().norm());
  EXPECT_LT((P2 - paper::H_L_m()).norm(), 1e-6 * paper::H_L_m().norm());
  EXPECT_LT(reprojection_error(P1, pts, uv).max_px, 1e-6);
  EXPECT_LT(reprojection_error(P2, pts, uv).max_px, 1e-6);
}

TEST(CameraMatrix, NoisyCalibrationReprojectsAtNoiseLevel) {
  const auto pts = paper::calibration_plate_points_m();
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.3);
  std::vector<Vec2> uv;
  for (const Vec3& p : pts) uv.push_back(project(paper::H_R_m(), p) + Vec2(n(rng), n(rng)));
  const Mat34 P1 = calibrate_h34(pts, uv), P2 = calibrate_dlt(pts, uv);
  const double r1 = reprojection_error(P1, pts, uv).rms_px;
  const double r2 = reprojection_error(P2, pts, uv).rms_px;
  std::printf("sigma 0.3 px: rms h34 %.4f px, DLT %.4f px\n", r1, r2);
  // Per-point error norm of 2-D Gaussian noise: rms = sqrt(2)·sigma·sqrt(1 − 11/198).
  EXPECT_NEAR(r1, std::sqrt(2.0) * 0.3, 0.05);
  EXPECT_NEAR(r2, std::sqrt(2.0) * 0.3, 0.05);
  EXPECT_LE(r2, r1 + 1e-3);
  const CameraDecomposition d = decompose(P2), t = decompose(paper::H_R_m());
  EXPECT_LT((d.p_WC - t.p_WC).norm(), 0.01);  // within 1 cm from 99 points at 0.3 px
}

TEST(CameraMatrix, ThrowsOnTooFewOrMismatchedPoints) {
  std::vector<Vec3> p(5, Vec3::Zero());
  std::vector<Vec2> uv(5, Vec2::Zero());
  EXPECT_THROW(calibrate_h34(p, uv), std::invalid_argument);
  EXPECT_THROW(calibrate_dlt(p, uv), std::invalid_argument);
  p.resize(7);
  EXPECT_THROW(calibrate_dlt(p, uv), std::invalid_argument);
  EXPECT_THROW(decompose(Mat34::Zero()), std::invalid_argument);
  EXPECT_THROW(reprojection_error(paper::H_L_m(), p, uv), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::stereo

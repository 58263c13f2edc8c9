#include "vgrasp/stereo/triangulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "vgrasp/experiments/paper_constants.hpp"

namespace vgrasp::stereo {
namespace {

struct ErrorStats {
  double mean_m = 0, max_m = 0;
};

// The 99-point check of §4.1: project the plate points through H_L/H_R, add
// Gaussian pixel noise (sigma per coordinate), triangulate, compare in 3D.
ErrorStats plate_errors(double sigma_px, int trials, bool refine, unsigned seed = 11) {
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  const auto pts = paper::calibration_plate_points_m();
  const int n = static_cast<int>(pts.size());
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix2Xd uvL(2, n), uvR(2, n);
  Eigen::Matrix3Xd X(3, n);
  ErrorStats s;
  for (int t = 0; t < trials; ++t) {
    for (int i = 0; i < n; ++i) {
      uvL.col(i) = project(PL, pts[i]) + sigma_px * Vec2(g(rng), g(rng));
      uvR.col(i) = project(PR, pts[i]) + sigma_px * Vec2(g(rng), g(rng));
    }
    if (refine)
      triangulate_batch_refined(PL, PR, uvL, uvR, X);
    else
      triangulate_batch(PL, PR, uvL, uvR, X);
    for (int i = 0; i < n; ++i) {
      const double e = (X.col(i) - pts[i]).norm();
      s.mean_m += e;
      s.max_m = std::max(s.max_m, e);
    }
  }
  s.mean_m /= static_cast<double>(n) * trials;
  return s;
}

TEST(Triangulation, ZeroNoiseIsExactOnThe99PlatePoints) {
  const ErrorStats lin = plate_errors(0.0, 1, false), ref = plate_errors(0.0, 1, true);
  EXPECT_LT(lin.max_m, 1e-10);
  EXPECT_LT(ref.max_m, 1e-10);
}

TEST(Triangulation, ErrorGrowsWithNoiseAndSigmaForPapersHalfMillimetreIsReported) {
  std::printf("sigma_px  linear mean/max [mm]   refined mean/max [mm]  (99 points x 50 trials)\n");
  double prev_mean = -1;
  for (double sigma : {0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0}) {
    const ErrorStats lin = plate_errors(sigma, 50, false), ref = plate_errors(sigma, 50, true);
    std::printf("%6.2f    %7.4f / %7.4f      %7.4f / %7.4f\n", sigma, lin.mean_m * 1e3,
                lin.max_m * 1e3, ref.mean_m * 1e3, ref.max_m * 1e3);
    EXPECT_GT(lin.mean_m, prev_mean);
    EXPECT_LE(ref.mean_m, lin.mean_m * 1.01);
    prev_mean = lin.mean_m;
  }
  // Paper: "errors less than 0.6 mm over the field of view" for the 99 test
  // points (one set, so one trial): the sigma at which the max error of one
  // 99-point set reaches 0.6 mm (median over seeds), by bisection.
  std::vector<double> sig;
  for (unsigned seed = 1; seed <= 9; ++seed) {
    double lo = 0.0, hi = 2.0;
    for (int it = 0; it < 30; ++it) {
      const double mid = 0.5 * (lo + hi);
      (plate_errors(mid, 1, false, seed).max_m < 0.6e-3 ? lo : hi) = mid;
    }
    sig.push_back(lo);
  }
  std::sort(sig.begin(), sig.end());
  std::printf("max error of one 99-point set reaches 0.6 mm at sigma = %.3f px (median of 9 "
              "seeds; range %.3f..%.3f)\n",
              sig[4], sig.front(), sig.back());
  EXPECT_GT(sig[4], 0.05);
  EXPECT_LT(sig[4], 1.0);
}

// The paper's whole procedure (§4.1): calibrate both cameras from the 99
// plate points with pixel noise sigma (11-parameter h34 = 1 fit, or
// normalised DLT), then triangulate ANOTHER 99 points (the grid shifted by
// 5 / 4 / 5 mm) measured with fresh noise, and take the max 3-D error.
double calibrate_then_measure_max_error(double sigma_px, bool dlt, unsigned seed) {
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  const auto cal = paper::calibration_plate_points_m();
  std::vector<Vec3> test = cal;
  for (Vec3& p : test) p += Vec3(0.005, 0.004, 0.005);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, sigma_px);
  std::vector<Vec2> uL, uR;
  for (const Vec3& p : cal) {
    uL.push_back(project(PL, p) + Vec2(g(rng), g(rng)));
    uR.push_back(project(PR, p) + Vec2(g(rng), g(rng)));
  }
  const Mat34 FL = dlt ? calibrate_dlt(cal, uL) : calibrate_h34(cal, uL);
  const Mat34 FR = dlt ? calibrate_dlt(cal, uR) : calibrate_h34(cal, uR);
  double worst = 0;
  for (const Vec3& p : test) {
    const Vec2 a = project(PL, p) + Vec2(g(rng), g(rng)), b = project(PR, p) + Vec2(g(rng), g(rng));
    worst = std::max(worst, (*triangulate(FL, FR, a, b) - p).norm());
  }
  return worst;
}

TEST(Triangulation, CalibrateThenMeasureReproducesPapersErrorAtAboutHalfAPixel) {
  std::printf("sigma_px  max 3-D error over 99 test points [mm], median of 9 seeds: h34 fit / DLT\n");
  double prev = 0;
  for (double sigma : {0.05, 0.1, 0.2, 0.3, 0.5}) {
    std::vector<double> a, b;
    for (unsigned seed = 1; seed <= 9; ++seed) {
      a.push_back(calibrate_then_measure_max_error(sigma, false, seed));
      b.push_back(calibrate_then_measure_max_error(sigma, true, seed));
    }
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    std::printf("%6.2f    %.3f / %.3f\n", sigma, a[4] * 1e3, b[4] * 1e3);
    EXPECT_GT(a[4], prev);
    prev = a[4];
  }
  // Sigma at which the median max error reaches 0.6 mm (bisection).
  double lo = 0.0, hi = 2.0;
  for (int it = 0; it < 25; ++it) {
    const double mid = 0.5 * (lo + hi);
    std::vector<double> a;
    for (unsigned seed = 1; seed <= 9; ++seed) a.push_back(calibrate_then_measure_max_error(mid, false, seed));
    std::sort(a.begin(), a.end());
    (a[4] < 0.6e-3 ? lo : hi) = mid;
  }
  std::printf("calibrate-then-measure: max error reaches the paper's 0.6 mm at sigma = %.3f px\n", lo);
  EXPECT_GT(lo, 0.05);
  EXPECT_LT(lo, 1.0);
  EXPECT_EQ(calibrate_then_measure_max_error(0.0, false, 1) < 1e-9, true);
}

TEST(Triangulation, BatchMatchesSinglePointSolve) {
  const auto pts = paper::calibration_plate_points_m();
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.5);
  Eigen::Matrix2Xd uvL(2, pts.size()), uvR(2, pts.size());
  Eigen::Matrix3Xd X(3, pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    uvL.col(i) = project(PL, pts[i]) + Vec2(g(rng), g(rng));
    uvR.col(i) = project(PR, pts[i]) + Vec2(g(rng), g(rng));
  }
  EXPECT_EQ(triangulate_batch(PL, PR, uvL, uvR, X), 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto one = triangulate(PL, PR, uvL.col(i), uvR.col(i));
    ASSERT_TRUE(one.has_value());
    EXPECT_LT((*one - X.col(i)).norm(), 1e-12);
  }
}

TEST(Triangulation, AgreesWithOpenCvTriangulatePoints) {
  const auto pts = paper::calibration_plate_points_m();
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  std::mt19937 rng(8);
  std::normal_distribution<double> g(0.0, 0.3);
  const int n = static_cast<int>(pts.size());
  Eigen::Matrix2Xd uvL(2, n), uvR(2, n);
  cv::Mat cvL(2, n, CV_64F), cvR(2, n, CV_64F), out;
  for (int i = 0; i < n; ++i) {
    uvL.col(i) = project(PL, pts[i]) + Vec2(g(rng), g(rng));
    uvR.col(i) = project(PR, pts[i]) + Vec2(g(rng), g(rng));
    for (int r = 0; r < 2; ++r) {
      cvL.at<double>(r, i) = uvL(r, i);
      cvR.at<double>(r, i) = uvR(r, i);
    }
  }
  cv::Mat PLc(3, 4, CV_64F), PRc(3, 4, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      PLc.at<double>(r, c) = PL(r, c);
      PRc.at<double>(r, c) = PR(r, c);
    }
  cv::triangulatePoints(PLc, PRc, cvL, cvR, out);
  Eigen::Matrix3Xd X(3, n);
  triangulate_batch(PL, PR, uvL, uvR, X);
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 c(out.at<double>(0, i) / out.at<double>(3, i),
                 out.at<double>(1, i) / out.at<double>(3, i),
                 out.at<double>(2, i) / out.at<double>(3, i));
    worst = std::max(worst, (c - X.col(i)).norm());
  }
  std::printf("max |ours - cv::triangulatePoints| at 0.3 px noise: %.3g m\n", worst);
  EXPECT_LT(worst, 1e-6);  // both algebraic; differ only by the homogeneous vs w=1 constraint
}

TEST(Triangulation, RefinementLowersReprojectionErrorAndConverges) {
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  const Vec3 p = paper::calibration_plate_points_m()[40];
  const Vec2 uL = project(PL, p) + Vec2(0.7, -0.4), uR = project(PR, p) + Vec2(-0.5, 0.6);
  const Vec3 lin = *triangulate(PL, PR, uL, uR);
  const RefinedPoint ref = refine_reprojection(PL, PR, uL, uR, lin);
  const auto rms = [&](const Vec3& X) {
    return std::sqrt(((project(PL, X) - uL).squaredNorm() + (project(PR, X) - uR).squaredNorm()) / 2);
  };
  EXPECT_LE(ref.rms_px, rms(lin) + 1e-12);
  EXPECT_NEAR(ref.rms_px, rms(ref.p_W), 1e-12);
  EXPECT_LT(ref.iterations, 10);
  // At the optimum the gradient vanishes: a small move does not lower the cost.
  for (int k = 0; k < 3; ++k)
    for (double h : {-1e-6, 1e-6}) EXPECT_GE(rms(ref.p_W + h * Vec3::Unit(k)), ref.rms_px - 1e-12);
}

TEST(Triangulation, ParallelRaysAreReportedNotSolved) {
  // Two identical cameras: the rays coincide, AᵀA is singular.
  const Mat34 P = paper::H_L_m();
  const Vec2 uv(300, 200);
  EXPECT_FALSE(triangulate(P, P, uv, uv).has_value());
  Eigen::Matrix2Xd a(2, 1);
  a.col(0) = uv;
  Eigen::Matrix3Xd X(3, 1);
  EXPECT_EQ(triangulate_batch(P, P, a, a, X), 1);
  EXPECT_TRUE(std::isnan(X(0, 0)));
  Eigen::Matrix3Xd wrong(3, 2);
  EXPECT_THROW(triangulate_batch(P, P, a, a, wrong), std::invalid_argument);
}

TEST(Triangulation, UndistortionFirstRemovesLensDistortionError) {
  const Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  auto camera_of = [](const Mat34& P) {
    const CameraDecomposition d = decompose(P);
    vision::CameraIntrinsics c;
    c.width = paper::kImageWidth;
    c.height = paper::kImageHeight;
    c.fx = d.K(0, 0);
    c.fy = d.K(1, 1);
    c.skew = d.K(0, 1);
    c.cx = d.K(0, 2);
    c.cy = d.K(1, 2);
    c.distortion = {-0.25, 0.1, 0.001, -0.0005, 0.0};
    return std::pair{c, d};
  };
  const auto [cL, dL] = camera_of(PL);
  const auto [cR, dR] = camera_of(PR);
  const auto pts = paper::calibration_plate_points_m();
  auto distort = [&](const vision::CameraIntrinsics& c, const CameraDecomposition& d) {
    std::vector<cv::Point3d> obj;
    for (const Vec3& p : pts) obj.emplace_back(p.x(), p.y(), p.z());
    cv::Matx33d R;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) R(r, k) = d.R_CW(r, k);
    cv::Vec3d rvec;
    cv::Rodrigues(R, rvec);
    const Vec3 t = -d.R_CW * d.p_WC;
    std::vector<cv::Point2d> img;
    cv::projectPoints(obj, rvec, cv::Vec3d(t.x(), t.y(), t.z()), c.K_cv(), c.distortion_cv(), img);
    std::vector<Vec2> out;
    for (const auto& q : img) out.emplace_back(q.x, q.y);
    return out;
  };
  const auto rawL = distort(cL, dL), rawR = distort(cR, dR);
  const auto idL = undistort_pixels(cL, rawL), idR = undistort_pixels(cR, rawR);
  double raw_err = 0, fixed_err = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    raw_err = std::max(raw_err, (*triangulate(PL, PR, rawL[i], rawR[i]) - pts[i]).norm());
    fixed_err = std::max(fixed_err, (*triangulate(PL, PR, idL[i], idR[i]) - pts[i]).norm());
  }
  std::printf("max 3D error: distorted pixels %.3f mm, undistorted %.2g mm\n", raw_err * 1e3,
              fixed_err * 1e3);
  EXPECT_LT(fixed_err, 1e-6);
  EXPECT_GT(raw_err, 100 * fixed_err);
  vision::CameraIntrinsics bad = cL;
  bad.fx = -1;
  EXPECT_THROW(undistort_pixels(bad, rawL), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::stereo

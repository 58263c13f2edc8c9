#include "vgrasp/vision/pose_lm.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "vgrasp/vision/marker_types.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
constexpr double kFx = 600, kFy = 610, kSide = 0.1;

Pose random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1, 1);
  Pose X = Pose::Identity();
  const Vec3 axis = Vec3(U(rng), U(rng), 0).normalized();
  X.linear() = Eigen::AngleAxisd(0.6 * U(rng), Vec3::UnitZ()).toRotationMatrix() * Eigen::Vector3d(1, -1, -1).asDiagonal() *
               Eigen::AngleAxisd(1.0 * std::abs(U(rng)), axis).toRotationMatrix();
  X.translation() = Vec3(0.3 * U(rng), 0.2 * U(rng), 1.0 + 0.7 * U(rng));
  return X;
}

Vec3 random_axis(std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  return Vec3(N(rng), N(rng), N(rng)).normalized();
}

std::array<Vec2, 4> project(const Pose& X, double noise_px, std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  const auto O = marker_corners_O(kSide);
  std::array<Vec2, 4> c;
  for (int k = 0; k < 4; ++k) {
    const Vec3 p = X * O[k];
    c[k] = Vec2(p.x() / p.z() + noise_px * N(rng) / kFx, p.y() / p.z() + noise_px * N(rng) / kFy);
  }
  return c;
}
}  // namespace

TEST(PoseLm, AnalyticJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(1);
  const auto O = marker_corners_O(kSide);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose X = random_pose(rng);
    const auto c = project(random_pose(rng), 0, rng);  // arbitrary observations
    Eigen::Matrix<double, 8, 1> r0, rp, rm;
    Eigen::Matrix<double, 8, 6> J;
    pose_residuals_jacobian(O, c, kFx, kFy, X, r0, &J);
    const double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d(i) = h;
      auto apply = [&](const Eigen::Matrix<double, 6, 1>& delta) {
        Pose Y = X;
        Y.translation() += delta.head<3>();
        Y.linear() = rotation_exp(delta.tail<3>()) * X.linear();
        return Y;
      };
      pose_residuals_jacobian(O, c, kFx, kFy, apply(d), rp, nullptr);
      pose_residuals_jacobian(O, c, kFx, kFy, apply(-d), rm, nullptr);
      const Eigen::Matrix<double, 8, 1> fd = (rp - rm) / (2 * h);
      EXPECT_LT((fd - J.col(i)).norm(), 1e-4 * (1 + J.col(i).norm())) << "column " << i;
    }
  }
}

TEST(PoseLm, RecoversGroundTruthFromExactCorners) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    const Pose X = random_pose(rng);
    const PoseLmResult r = estimate_square_pose(project(X, 0, rng), kSide, kFx, kFy, std::nullopt);
    ASSERT_TRUE(r.ok);
    EXPECT_LT((r.X_CO.translation() - X.translation()).norm(), 1e-9);
    EXPECT_LT(rotation_angle_between(r.X_CO, X), 1e-7);  // acos resolution
    EXPECT_LT(r.reprojection_rms_px, 1e-6);
  }
}

TEST(PoseLm, AgreesWithOpenCvIterativeSolvePnPOnNoisyCorners) {
  std::mt19937 rng(3);
  const auto O = marker_corners_O(kSide);
  int compared = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const Pose X = random_pose(rng);
    const auto c = project(X, 0.3, rng);
    const PoseLmResult r = estimate_square_pose(c, kSide, kFx, kFy, X);  // prior = truth: the right branch
    ASSERT_TRUE(r.ok);
    // OpenCV's LM from the same starting point minimises the same pixel cost.
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (int k = 0; k < 4; ++k) obj.emplace_back(O[k].x(), O[k].y(), 0), img.emplace_back(kFx * c[k].x(), kFy * c[k].y());
    const cv::Matx33d K(kFx, 0, 0, 0, kFy, 0, 0, 0, 1);
    const Vec3 rv = rotation_log(r.X_CO.linear());
    cv::Mat rvec = (cv::Mat_<double>(3, 1) << rv.x(), rv.y(), rv.z());
    cv::Mat tvec = (cv::Mat_<double>(3, 1) << r.X_CO.translation().x(), r.X_CO.translation().y(), r.X_CO.translation().z());
    cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    const Pose Xcv = pose_from_rvec_tvec(Vec3(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
                                         Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
    EXPECT_LT((Xcv.translation() - r.X_CO.translation()).norm(), 1e-4);
    EXPECT_LT(rotation_angle_between(Xcv, r.X_CO), 1e-3);
    // Ours converges at least as far as OpenCV's (looser) termination criteria.
    Eigen::Matrix<double, 8, 1> r_ours, r_cv;
    pose_residuals_jacobian(O, c, kFx, kFy, r.X_CO, r_ours, nullptr);
    pose_residuals_jacobian(O, c, kFx, kFy, Xcv, r_cv, nullptr);
    EXPECT_LE(r_ours.squaredNorm(), r_cv.squaredNorm() * (1 + 1e-6) + 1e-9);
    // And stays close to the truth (0.3 px noise at 1–1.7 m).
    EXPECT_LT((r.X_CO.translation() - X.translation()).norm(), 0.02 * X.translation().norm());
    ++compared;
  }
  EXPECT_EQ(compared, 100);
}

TEST(PoseLm, PriorPoseResolvesThePlanarFlipAndCovarianceIsConsistent) {
  std::mt19937 rng(4);
  int flips_without = 0, flips_with = 0, prior_chose_worse_fit = 0;
  std::vector<double> z_err, z_sd;
  for (int trial = 0; trial < 200; ++trial) {
    Pose X = random_pose(rng);
    X.translation().z() = 2.8;  // far: weak perspective, the two IPPE branches are close in error
    const auto c = project(X, 0.2, rng);
    const PoseLmResult a = estimate_square_pose(c, kSide, kFx, kFy, std::nullopt);
    // The prior a track would have: the previous frame's pose, 3° and 2 cm from this one.
    Pose prior = X;
    prior.linear() = Eigen::AngleAxisd(3 * M_PI / 180, random_axis(rng)).toRotationMatrix() * X.linear();
    prior.translation() += 0.02 * random_axis(rng);
    const PoseLmResult b = estimate_square_pose(c, kSide, kFx, kFy, prior);
    ASSERT_TRUE(a.ok && b.ok);
    flips_without += rotation_angle_between(a.X_CO, X) > 10 * M_PI / 180;
    flips_with += rotation_angle_between(b.X_CO, X) > 10 * M_PI / 180;
    // Without a prior the better fit is chosen: the ratio to the other solution is <= 1.
    EXPECT_GE(a.ambiguity_ratio, 0.0);
    EXPECT_LE(a.ambiguity_ratio, 1.0);
    if (b.has_other && b.reprojection_rms_px > b.other_rms_px) {
      ++prior_chose_worse_fit;
      EXPECT_GT(b.ambiguity_ratio, 1.0);  // the ratio describes the published pose
    }
    z_err.push_back(b.X_CO.translation().z() - X.translation().z());
    z_sd.push_back(std::sqrt(b.covariance(2, 2)));
    EXPECT_TRUE(b.covariance.isApprox(b.covariance.transpose(), 1e-9));
  }
  std::printf("planar flips at 2.8 m, 0.2 px noise: %d/200 without prior, %d/200 with a prior 3 deg / 2 cm off "
              "(it chose the worse fit in %d)\n", flips_without, flips_with, prior_chose_worse_fit);
  // Some noisy far views have no minimum near the truth at all (rotation of a 21 px square
  // is weakly observed): the prior cannot help there (measured 47 → 8 of 200 with > 10°).
  EXPECT_GT(flips_without, 20);
  EXPECT_LE(flips_with, 12);
  // Normalised depth errors have roughly unit spread (sigma is estimated from 2 dof, so loose).
  double s = 0;
  for (size_t i = 0; i < z_err.size(); ++i) s += (z_err[i] / z_sd[i]) * (z_err[i] / z_sd[i]);
  const double chi = std::sqrt(s / z_err.size());
  std::printf("rms of depth error / predicted sigma: %.2f\n", chi);
  EXPECT_GT(chi, 0.2);
  EXPECT_LT(chi, 5.0);
}

TEST(PoseLm, InvalidArgumentsThrow) {
  std::array<Vec2, 4> c{};
  EXPECT_THROW(estimate_square_pose(c, -1, kFx, kFy, std::nullopt), std::invalid_argument);
  EXPECT_THROW(estimate_square_pose(c, kSide, 0, kFy, std::nullopt), std::invalid_argument);
  const PoseLmResult r = estimate_square_pose(c, kSide, kFx, kFy, std::nullopt);  // degenerate corners
  EXPECT_FALSE(r.ok);
}

// The scale of a static object from the camera's motion: synthetic estimates of a square of
// known true size taken for one of another size (p = c + k (p_true - c) plus noise), seen
// from a camera walking towards it; the fit is checked against the generating k and
// against Eigen's least-squares solution of the same linear system.
#include "vgrasp/geometry/static_scale.hpp"

#include <random>

#include <Eigen/QR>
#include <gtest/gtest.h>

namespace vgrasp {
namespace {

struct Walk {
  std::vector<Vec3> c, p;
};

/// A camera 1.5 m up walking from the origin 0.6 m towards an object 2 m ahead (swaying
/// +-5 cm sideways), estimating it at scale k with noise sigma (m).
Walk walk(double k, double sigma, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, sigma);
  const Vec3 p_true(2.0, 0.3, 0.8);
  Walk w;
  for (int i = 0; i < n; ++i) {
    const double s = 0.6 * i / (n - 1);
    const Vec3 c(s, 0.05 * std::sin(10 * s), 1.5);
    w.c.push_back(c);
    w.p.push_back(c + k * (p_true - c) + Vec3(N(rng), N(rng), N(rng)));
  }
  return w;
}

TEST(StaticScale, ASmallerSquareTakenForTheMarkerRecedesAndItsScaleIsRecovered) {
  for (const double k : {1.0, 1.25, 1.54, 4.0}) {
    const Walk w = walk(k, 0.01, 30, 7);
    const StaticScaleFit f = fit_static_scale(w.c, w.p);
    EXPECT_NEAR(f.scale, k, 4 * f.scale_sigma + 1e-9) << k;
    EXPECT_LT(f.scale_sigma, 0.1);
    EXPECT_GT(f.scale_sigma, 0.0);
    EXPECT_NEAR(f.spread_m, 0.18, 0.02);
    EXPECT_LT((f.p_true - Vec3(2.0, 0.3, 0.8)).norm(), 0.05 * k);
    // From a new camera position the object appears where the model says.
    const Vec3 c(0.8, -0.1, 1.5);
    EXPECT_LT((apparent_position(f, c) - (c + k * (Vec3(2.0, 0.3, 0.8) - c))).norm(), 0.05 * k);
  }
}

TEST(StaticScale, AgreesWithEigensLeastSquaresOnTheSameSystem) {
  const Walk w = walk(1.54, 0.02, 25, 3);
  const StaticScaleFit f = fit_static_scale(w.c, w.p);
  // Unknowns (a, b): rows p_i = a c_i + b.
  const int n = static_cast<int>(w.c.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3 * n, 4);
  Eigen::VectorXd y(3 * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j) {
      A(3 * i + j, 0) = w.c[static_cast<std::size_t>(i)][j];
      A(3 * i + j, 1 + j) = 1.0;
      y(3 * i + j) = w.p[static_cast<std::size_t>(i)][j];
    }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(y);
  EXPECT_NEAR(f.scale, 1.0 - x(0), 1e-9);
  EXPECT_LT((f.p_true * f.scale - x.tail<3>()).norm(), 1e-9);
}

TEST(StaticScale, WithoutCameraMotionNothingIsClaimed) {
  const std::vector<Vec3> c(5, Vec3(0, 0, 1.5));
  const std::vector<Vec3> p(5, Vec3(2, 0, 0.8));
  const StaticScaleFit f = fit_static_scale(c, p);
  EXPECT_EQ(f.scale, 1.0);
  EXPECT_EQ(f.spread_m, 0.0);
  EXPECT_EQ(f.p_true, Vec3(2, 0, 0.8));
  EXPECT_EQ(fit_static_scale({}, {}).samples, 0);
  EXPECT_THROW(fit_static_scale(c, {}), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp

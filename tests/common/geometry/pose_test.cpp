#include "vgrasp/geometry/pose.hpp"

#include <random>

#include <gtest/gtest.h>

namespace vgrasp {
namespace {

TEST(Pose, ExpLogRoundTripsOverRandomRotations) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    Vec3 axis(u(rng), u(rng), u(rng));
    axis.normalize();
    const double angle = 3.1 * std::abs(u(rng));
    const Vec3 w = axis * angle;
    const Vec3 back = rotation_log(rotation_exp(w));
    EXPECT_LT((back - w).norm(), 1e-9) << "angle " << angle;
  }
}

TEST(Pose, ComposeWithInverseIsIdentity) {
  const Pose X_AB = make_pose(Vec3(0.1, -0.2, 1.5), Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2));
  const Pose I = X_AB * X_AB.inverse();
  EXPECT_TRUE(I.matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_TRUE(is_valid_pose(X_AB));
  EXPECT_NEAR(rotation_angle_between(X_AB, X_AB), 0.0, 1e-7);
}

TEST(Pose, RejectsNonFiniteOrNonOrthonormal) {
  Pose X = Pose::Identity();
  X.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(is_valid_pose(X));
  Pose Y = Pose::Identity();
  Y.linear()(0, 0) = 2.0;
  EXPECT_FALSE(is_valid_pose(Y));
}

// exp(phi + d) ≈ exp(J_l(phi)·d)·exp(phi): checked by finite differences, near zero, at a
// generic angle and near a half turn.
TEST(Pose, LeftJacobianMapsRotationVectorPerturbationsToLeftIncrements) {
  for (const Vec3& phi : {Vec3(1e-8, 0, 0), Vec3(0.3, -0.2, 0.1), Vec3(-1.1, 0.7, 1.9), Vec3(0, 3.0, 0.1)}) {
    const Mat3 J = rotation_left_jacobian(phi);
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-6;
      const Vec3 d = h * Vec3::Unit(k);
      const Vec3 increment = rotation_log(rotation_exp(phi + d) * rotation_exp(phi).transpose()) / h;
      EXPECT_LT((increment - J.col(k)).norm(), 1e-5) << "phi " << phi.transpose() << " column " << k;
    }
  }
}

}  // namespace
}  // namespace vgrasp

// The uncertainty a consumer takes from an observation: the published covariance, but
// never below what the detector reports for perfect corners of that marker at that pose.
#include <gtest/gtest.h>

#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision/pose_lm.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::proto {
namespace {

v1::MarkerObservation observation_at(const Pose& X_CO, double side, const std::array<double, 36>* cov) {
  v1::MarkerObservation o;
  o.set_status(v1::FOUND);
  o.set_marker_side_m(side);
  to_proto(X_CO, *o.mutable_x_co());
  if (cov)
    for (double c : *cov) o.add_pose_covariance(c);
  return o;
}

TEST(ObservationSigma, AZeroCovarianceReadsAsTheDetectorsBestNotAsCertainty) {
  Pose X_CO = Pose::Identity();
  X_CO.linear() = Eigen::AngleAxisd(0.4, Vec3(0.2, 1, 0).normalized()).toRotationMatrix();
  X_CO.translation() = Vec3(0.1, -0.05, 1.5);
  const double side = 0.05, fx = 600, fy = 600;
  const std::array<double, 36> zero{};
  const auto s = observation_sigma(observation_at(X_CO, side, &zero), fx, fy);
  // The detector's own covariance for exact corners (its sigma floor, 0.05 px).
  std::array<Vec2, 4> corners_n;
  const auto pts = vision::marker_corners_O(side);
  for (int i = 0; i < 4; ++i) {
    const Vec3 p = X_CO * pts[static_cast<std::size_t>(i)];
    corners_n[static_cast<std::size_t>(i)] = Vec2(p.x() / p.z(), p.y() / p.z());
  }
  const vision::PoseLmResult r = vision::estimate_square_pose(corners_n, side, fx, fy, std::nullopt);
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(s.position_m, std::sqrt(r.covariance.topLeftCorner<3, 3>().trace()), 1e-6);
  EXPECT_NEAR(s.rotation_rad, std::sqrt(r.covariance.bottomRightCorner<3, 3>().trace()), 1e-6);
  EXPECT_GT(s.position_m, 1e-4) << "a 5 cm marker at 1.5 m: depth to a fraction of a millimetre at best";
  // Without a camera the published value stands (the safety layer floors it again).
  EXPECT_EQ(observation_sigma(observation_at(X_CO, side, &zero), 0, 0).position_m, 0.0);
  // A published covariance above the floor is kept as it is.
  std::array<double, 36> big{};
  for (int i = 0; i < 6; ++i) big[static_cast<std::size_t>(7 * i)] = 1e-4;
  const auto b = observation_sigma(observation_at(X_CO, side, &big), fx, fy);
  EXPECT_NEAR(b.position_m, std::sqrt(3e-4), 1e-12);
  EXPECT_NEAR(b.rotation_rad, std::sqrt(3e-4), 1e-12);
}

}  // namespace
}  // namespace vgrasp::proto

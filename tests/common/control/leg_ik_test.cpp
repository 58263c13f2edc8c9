#include "vgrasp/control/leg_ik.hpp"

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

namespace vgrasp::control {
namespace {

using Vec6d = Eigen::Matrix<double, 6, 1>;

Vec6d walking_like_configuration(const DhChain& leg, std::mt19937& rng) {
  // Hip and ankle ranges of a walking gait (every joint inside its Table 3.2 range).
  std::uniform_real_distribution<double> yaw(deg2rad(-30), deg2rad(30)), roll(deg2rad(-15), deg2rad(15)),
      pitch(deg2rad(-60), deg2rad(20)), knee(deg2rad(5), deg2rad(120)), apitch(deg2rad(-60), deg2rad(15)),
      aroll(deg2rad(-15), deg2rad(25));
  Vec6d q(yaw(rng), roll(rng), pitch(rng), knee(rng), apitch(rng), aroll(rng));
  EXPECT_TRUE(within_limits(leg, q));
  return q;
}

TEST(LegIk, RoundTripsThroughForwardKinematics) {
  const RobotDescription robot = suralp_description();
  for (const DhChain* leg : {&robot.right_leg, &robot.left_leg}) {
    std::mt19937 rng(17);
    int solved = 0, same = 0;
    const int n = 10000;
    for (int i = 0; i < n; ++i) {
      const Vec6d q = walking_like_configuration(*leg, rng);
      const Pose X_BF = forward_kinematics(*leg, q);
      const IkResult r = solve_leg_ik(*leg, X_BF, Vec6d::Zero());
      ASSERT_EQ(r.status, IkStatus::kSolved) << leg->name << " q " << q.transpose();
      // seeded near the original (as in walking, seeded with the previous tick): the same branch
      const IkResult near = solve_leg_ik(*leg, X_BF, q + Vec6d::Constant(0.01));
      ASSERT_EQ(near.status, IkStatus::kSolved);
      same += (near.q - q).norm() < 1e-7;
      const Pose X = forward_kinematics(*leg, r.q);
      EXPECT_LT((X.translation() - X_BF.translation()).norm(), 1e-9);
      EXPECT_LT((X.linear() - X_BF.linear()).norm(), 1e-9);
      EXPECT_TRUE(within_limits(*leg, r.q));
      ++solved;
    }
    std::printf("[%s] solved %d / %d, seeded near the original: same configuration %d\n", leg->name.c_str(), solved, n, same);
    EXPECT_GE(same, n * 999 / 1000);
  }
}

TEST(LegIk, StandingPostureWithBentKneesIsSymmetric) {
  const RobotDescription robot = suralp_description();
  Pose X_BF = Pose::Identity();
  X_BF.translation() = Vec3(0.0, -0.10, -robot.com_height_m);  // pelvis at the CoM height, foot flat
  const IkResult r = solve_leg_ik(robot.right_leg, X_BF, Vec6d::Zero());
  ASSERT_EQ(r.status, IkStatus::kSolved);
  EXPECT_GT(r.q[3], deg2rad(30));  // knee bent positive
  EXPECT_NEAR(r.q[0], 0.0, 1e-9);
  EXPECT_NEAR(r.q[1], 0.0, 1e-9);
  EXPECT_NEAR(r.q[5], 0.0, 1e-9);
}

TEST(LegIk, FootOutOfReachIsUnreachable) {
  const RobotDescription robot = suralp_description();
  Pose X_BF = Pose::Identity();
  X_BF.translation() = Vec3(0.0, -0.10, -0.9);
  EXPECT_EQ(solve_leg_ik(robot.right_leg, X_BF, Vec6d::Zero()).status, IkStatus::kUnreachable);
}

}  // namespace
}  // namespace vgrasp::control

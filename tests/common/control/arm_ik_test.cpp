#include "vgrasp/control/arm_ik.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace vgrasp::control {
namespace {

Vec6d random_in_limits(const DhChain& c, std::mt19937& rng) {
  Vec6d q;
  for (int i = 0; i < 6; ++i) {
    std::uniform_real_distribution<double> u(c.joints[static_cast<std::size_t>(i)].min_rad,
                                             c.joints[static_cast<std::size_t>(i)].max_rad);
    q[i] = u(rng);
  }
  return q;
}

void expect_reaches(const DhChain& arm, const IkResult& r, const Pose& target, double margin = 0.0) {
  const Pose X = forward_kinematics(arm, r.q);
  EXPECT_LT((X.translation() - target.translation()).norm(), 1e-6);
  EXPECT_LT(rotation_angle_between(X, target), 1e-6);
  EXPECT_TRUE(within_limits(arm, r.q, margin - 1e-12));
}

TEST(ArmIk, RoundTripsTenThousandRandomInLimitConfigurations) {
  const RobotDescription robot = suralp_description();
  for (const DhChain* arm : {&robot.right_arm, &robot.left_arm}) {
    std::mt19937 rng(2024);
    const int n = 10000;
    int solved = 0, wrong = 0;
    std::vector<double> us;
    us.reserve(n);
    for (int i = 0; i < n; ++i) {
      const Vec6d q = random_in_limits(*arm, rng);
      const Pose target = forward_kinematics(*arm, q);
      const Vec6d seed = Vec6d::Zero();
      const auto t0 = std::chrono::steady_clock::now();
      const IkResult r = solve_arm_ik(*arm, target, seed);
      const auto t1 = std::chrono::steady_clock::now();
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (r.status != IkStatus::kSolved) continue;
      ++solved;
      const Pose X = forward_kinematics(*arm, r.q);
      if ((X.translation() - target.translation()).norm() > 1e-6 || rotation_angle_between(X, target) > 1e-6 ||
          !within_limits(*arm, r.q)) {
        ++wrong;
      }
    }
    std::sort(us.begin(), us.end());
    std::printf("[%s] solved %d / %d (%.3f %%), wrong %d, median %.2f us, p95 %.2f us\n", arm->name.c_str(), solved,
                n, 100.0 * solved / n, wrong, us[n / 2], us[n * 95 / 100]);
    EXPECT_GE(solved, n * 999 / 1000);
    EXPECT_EQ(wrong, 0);
  }
}

TEST(ArmIk, PrefersTheSolutionNearestTheSeed) {
  const RobotDescription robot = suralp_description();
  std::mt19937 rng(5);
  int same = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec6d q = random_in_limits(robot.right_arm, rng);
    const Vec6d seed = q + 0.01 * Vec6d::Ones();
    const IkResult r = solve_arm_ik(robot.right_arm, forward_kinematics(robot.right_arm, q), seed);
    ASSERT_EQ(r.status, IkStatus::kSolved);
    same += (r.q - q).norm() < 1e-6;
  }
  EXPECT_GE(same, 195);  // the rest sit at singular branches where the solution is a family
}

TEST(ArmIk, SolvesSingularStraightElbowTargets) {
  const RobotDescription robot = suralp_description();
  Vec6d q;
  q << 0.3, 0.4, -0.2, 0.0, 0.5, 0.2;  // elbow exactly straight
  const Pose target = forward_kinematics(robot.right_arm, q);
  const IkResult r = solve_arm_ik(robot.right_arm, target, Vec6d::Zero());
  ASSERT_EQ(r.status, IkStatus::kSolved);
  expect_reaches(robot.right_arm, r, target);
}

TEST(ArmIk, ReportsFarTargetsAsUnreachable) {
  const RobotDescription robot = suralp_description();
  Pose target = Pose::Identity();
  target.translation() = Vec3(1.2, -0.2, 0.3);
  const IkResult r = solve_arm_ik(robot.right_arm, target, Vec6d::Zero());
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
}

TEST(ArmIk, NeverReturnsAWrongSolutionForRandomTargets) {
  const RobotDescription robot = suralp_description();
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int solved = 0, unreachable = 0, outside = 0;
  for (int i = 0; i < 5000; ++i) {
    Pose target = Pose::Identity();
    target.linear() = rotation_exp(Vec3(u(rng), u(rng), u(rng)) * 3.0);
    target.translation() = robot.right_arm.X_B0.translation() + 0.6 * Vec3(u(rng), u(rng), u(rng));
    const IkResult r = solve_arm_ik(robot.right_arm, target, Vec6d::Zero());
    if (r.status == IkStatus::kSolved) {
      ++solved;
      expect_reaches(robot.right_arm, r, target);
    } else if (r.status == IkStatus::kUnreachable) {
      ++unreachable;
      EXPECT_GT((target.translation() - target.linear() * Vec3(0, 0, 0.10) - robot.right_arm.X_B0.translation()).norm(),
                0.219 - 0.255 - 1e-9);
    } else {
      ++outside;
    }
  }
  std::printf("random targets: solved %d, outside limits %d, unreachable %d\n", solved, outside, unreachable);
  EXPECT_GT(solved, 0);
  EXPECT_GT(unreachable, 0);
  EXPECT_GT(outside, 0);
}

TEST(ArmIk, OutsideLimitsVerdictIsConfirmedByMultiStartLm) {
  // Targets the analytic solver calls "outside limits": a multi-start LM restricted to the
  // limits (an independent solver) must not find an in-limit solution either.
  const RobotDescription robot = suralp_description();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0, contradicted = 0;
  for (int i = 0; i < 4000 && checked < 40; ++i) {
    Pose target = Pose::Identity();
    target.linear() = rotation_exp(Vec3(u(rng), u(rng), u(rng)) * 3.0);
    target.translation() = robot.right_arm.X_B0.translation() + 0.4 * Vec3(u(rng), u(rng), u(rng));
    const IkResult r = solve_arm_ik(robot.right_arm, target, Vec6d::Zero());
    if (r.status != IkStatus::kOutsideLimits) continue;
    ++checked;
    for (int s = 0; s < 30; ++s) {
      const IkResult lm = solve_ik_dls(robot.right_arm, target, random_in_limits(robot.right_arm, rng));
      if (lm.status == IkStatus::kSolved) {
        ++contradicted;
        break;
      }
    }
  }
  EXPECT_GT(checked, 20);
  EXPECT_EQ(contradicted, 0);
}

TEST(ArmIk, LmFallbackSolvesReachableTargetsFromANearbySeed) {
  const RobotDescription robot = suralp_description();
  std::mt19937 rng(6);
  int solved = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec6d q = random_in_limits(robot.right_arm, rng);
    const Pose target = forward_kinematics(robot.right_arm, q);
    const IkResult r = solve_ik_dls(robot.right_arm, target, q + 0.05 * Vec6d::Ones());
    if (r.status == IkStatus::kSolved) {
      ++solved;
      expect_reaches(robot.right_arm, r, target);
    }
  }
  EXPECT_GE(solved, 190);
}

TEST(ArmIk, LimitMarginIsRespected) {
  const RobotDescription robot = suralp_description();
  std::mt19937 rng(8);
  IkOptions opt;
  opt.limit_margin_rad = deg2rad(5);
  for (int i = 0; i < 1000; ++i) {
    const Vec6d q = random_in_limits(robot.right_arm, rng);
    const Pose target = forward_kinematics(robot.right_arm, q);
    const IkResult r = solve_arm_ik(robot.right_arm, target, Vec6d::Zero(), opt);
    if (r.status == IkStatus::kSolved) expect_reaches(robot.right_arm, r, target, opt.limit_margin_rad);
  }
}

Pose marker_facing_robot(const Vec3& p_BO) {
  Pose X = Pose::Identity();
  X.linear().col(0) = Vec3(0, -1, 0);  // x_O: right as seen by the robot
  X.linear().col(1) = Vec3(0, 0, 1);   // y_O: up
  X.linear().col(2) = Vec3(-1, 0, 0);  // z_O: towards the robot
  X.translation() = p_BO;
  return X;
}

TEST(Grasp, TargetIsAtTheBoxCentreApproachingTheMarkedFace) {
  const BoxDimensions box{0.06, 0.12, 0.06};
  const Pose X_BO = marker_facing_robot(Vec3(0.35, -0.25, 0.15));
  const GraspTarget t = grasp_target_from_box(X_BO, box, GraspApproach::kFront, 0.08);
  EXPECT_LT((t.X_BG.translation() - Vec3(0.38, -0.25, 0.15)).norm(), 1e-12);
  EXPECT_LT((t.X_BG.linear().col(2) - Vec3(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((t.X_BG_pregrasp.translation() - Vec3(0.30, -0.25, 0.15)).norm(), 1e-12);
  EXPECT_NEAR(t.opening_m, 0.07, 1e-12);
  EXPECT_TRUE(is_valid_pose(t.X_BG));
  EXPECT_THROW(grasp_target_from_box(X_BO, BoxDimensions{0, 0.1, 0.1}, GraspApproach::kFront), std::invalid_argument);
}

TEST(Grasp, BoxInFrontOfTheRightArmIsGraspableAndFarBoxIsNot) {
  const RobotDescription robot = suralp_description();
  const BoxDimensions box{0.06, 0.12, 0.06};
  const GraspDecision near = decide_grasp(robot, marker_facing_robot(Vec3(0.30, -0.25, 0.10)), box, Vec6d::Zero());
  EXPECT_TRUE(near.graspable) << near.reason;
  EXPECT_TRUE(within_limits(robot.right_arm, near.q_grasp, deg2rad(5) - 1e-12));
  EXPECT_LT((forward_kinematics(robot.right_arm, near.q_grasp).translation() - near.target.X_BG.translation()).norm(),
            1e-6);
  const GraspDecision far = decide_grasp(robot, marker_facing_robot(Vec3(1.0, -0.25, 0.10)), box, Vec6d::Zero());
  EXPECT_FALSE(far.graspable);
  EXPECT_EQ(far.status, IkStatus::kUnreachable);
  EXPECT_NE(far.reason.find("unreachable"), std::string::npos);
  const GraspDecision wide = decide_grasp(robot, marker_facing_robot(Vec3(0.30, -0.25, 0.10)),
                                          BoxDimensions{0.09, 0.1, 0.1}, Vec6d::Zero());
  EXPECT_FALSE(wide.graspable);
  EXPECT_NE(wide.reason.find("wider"), std::string::npos);
}

}  // namespace
}  // namespace vgrasp::control

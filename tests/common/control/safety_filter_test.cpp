// The safety layer (issue 7) in front of the kinematic robot: non-finite values
// in every field of every command are dropped, limits are enforced, steps are
// refused and walking stops on a stale, uncertain or jumping object pose, and
// the gripper closes only at a verified grasp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "vgrasp/control/safety_filter.hpp"

namespace vgrasp::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

class Safety : public ::testing::Test {
 protected:
  RobotDescription desc = suralp_description();
  KinematicRobot robot{desc};
  SafetyFilter safety{robot, desc};
  std::vector<std::string> kinds;
  void SetUp() override {
    safety.on_event = [this](const std::string& k, const std::string&) { kinds.push_back(k); };
  }
  void run(double seconds) {
    for (int i = 0; i < static_cast<int>(seconds * 100); ++i) robot.step(0.01);
  }
  void see_object(double t, const Vec3& p = Vec3(1.0, 0, 0.8), double sigma = 0.01) { safety.note_observation(t, p, sigma); }
};

TEST_F(Safety, NonFiniteValueInAnyFieldDropsTheWholeCommand) {
  const RobotState before = robot.read();
  for (int i = 0; i < 2; ++i)
    for (double bad : {kNaN, kInf, -kInf}) {
      Vec2 q = Vec2(0.1, 0.1), qd = Vec2::Zero();
      q[i] = bad;
      safety.command_neck(q, qd);
      q = Vec2(0.1, 0.1);
      qd[i] = bad;
      safety.command_neck(q, qd);
    }
  for (int i = 0; i < 6; ++i)
    for (double bad : {kNaN, kInf}) {
      Vec6d q = Vec6d::Constant(0.1);
      q[i] = bad;
      safety.command_arm(q);
    }
  safety.command_gripper(kNaN);
  safety.command_gripper(kInf);
  see_object(0.0);
  safety.command_steps({{kNaN, kInf}});
  safety.command_steps({{0.05, kNaN}});
  safety.command_steps({{kInf, kInf}});
  Vec6d qv = Vec6d::Zero();
  qv[2] = kNaN;
  safety.note_verified_grasp(qv, 0.07);
  safety.note_observation(kNaN, Vec3::Zero(), 0.01);
  safety.note_observation(0.1, Vec3(kNaN, 0, 0), 0.01);
  safety.note_observation(0.1, Vec3::Zero(), kInf);
  run(1.0);
  const RobotState after = robot.read();
  EXPECT_EQ(after.q_neck, before.q_neck);
  EXPECT_EQ(after.q_arm, before.q_arm);
  EXPECT_EQ(after.gripper_opening_m, before.gripper_opening_m);
  EXPECT_EQ(after.steps_done, 0u);
  EXPECT_TRUE(after.standing_still);
  EXPECT_EQ(safety.counters().rejected_non_finite, 12u + 12u + 2u + 3u + 1u);
  EXPECT_EQ(safety.counters().observations_rejected, 3u);
}

TEST_F(Safety, JointPositionAndVelocityLimitsAreEnforced) {
  const auto& pan = desc.neck.joints[0];
  safety.command_neck(Vec2(pan.max_rad + 1.0, 0), Vec2(100, -100));
  Vec6d q = Vec6d::Zero();
  q[3] = desc.right_arm.joints[3].min_rad - 2.0;
  safety.command_arm(q);
  safety.command_gripper(10.0);
  EXPECT_EQ(safety.counters().clamped, 3u);
  run(20.0);
  const RobotState rs = robot.read();
  EXPECT_NEAR(rs.q_neck[0], pan.max_rad, 1e-9);
  EXPECT_NEAR(rs.q_arm[3], desc.right_arm.joints[3].min_rad, 1e-9);
  EXPECT_NEAR(rs.gripper_opening_m, desc.gripper.max_rad, 1e-9);
}

TEST_F(Safety, StepsNeedAFreshCertainConsistentPose) {
  safety.command_steps({{0.08, kInf}});
  EXPECT_EQ(safety.counters().steps_refused, 1u) << "no observation yet";
  see_object(0.0);
  safety.command_steps({{0.08, kInf}});
  run(0.2);
  EXPECT_FALSE(robot.read().standing_still) << "fresh pose: the step runs";
  run(3.0);
  // Stale: the last observation is 3.2 s old.
  const auto done = robot.read().steps_done;
  safety.command_steps({{0.08, kInf}});
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done);
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "steps_refused"), kinds.end());
  // Uncertain.
  see_object(robot.read().t_s, Vec3(1.0, 0, 0.8), 0.5);
  safety.command_steps({{0.08, kInf}});
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done);
  EXPECT_NE(safety.walking_blocked_reason(robot.read().t_s - 2.0).find("uncertainty"), std::string::npos)
      << safety.walking_blocked_reason(robot.read().t_s - 2.0);
  // A jump in W: refused until three consistent observations.
  see_object(robot.read().t_s, Vec3(1.0, 0, 0.8));
  see_object(robot.read().t_s, Vec3(2.5, 1.0, 0.8));
  safety.command_steps({{0.08, kInf}});
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done);
  for (int i = 0; i < 3; ++i) see_object(robot.read().t_s, Vec3(2.5, 1.0, 0.8));
  safety.command_steps({{0.08, kInf}});
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done + 1);
  // Out-of-limit steps (checked before the pose: each names the limit).
  see_object(robot.read().t_s);
  kinds.clear();
  safety.command_steps({{0.8, kInf}});
  safety.command_steps({{0.05, 0.01}});
  safety.command_steps({{-0.2, kInf}});         // back beyond max_back_step_m
  safety.command_steps({{0.0, kInf, 0.3}});     // sideways beyond max_side_step_m
  safety.command_steps({{0.0, kInf, kNaN}});
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), "step_refused"), 4);
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), "non_finite"), 1);
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done + 1);
  // Within the limits, back and side steps run.
  for (int i = 0; i < 3; ++i) see_object(robot.read().t_s);  // consistent again after the jump back
  safety.command_steps({{-0.05, kInf, 0.05}});
  run(2.0);
  EXPECT_EQ(robot.read().steps_done, done + 2);
}

TEST_F(Safety, StalePoseStopsAQueueTheCurrentStepFinishes) {
  see_object(0.0);
  safety.command_steps({{0.08, kInf}, {0.08, kInf}, {0.08, kInf}, {0.08, kInf}});
  run(0.3);
  ASSERT_FALSE(robot.read().standing_still);
  ASSERT_GT(robot.read().steps_queued, 0);
  safety.check(robot.read().t_s);  // 0.3 s: still fresh
  EXPECT_GT(robot.read().steps_queued, 0);
  run(0.2);
  safety.check(robot.read().t_s);  // 0.5 s > 0.4 s
  EXPECT_EQ(robot.read().steps_queued, 0);
  EXPECT_EQ(safety.counters().stops, 1u);
  run(5.0);
  EXPECT_EQ(robot.read().steps_done, 1u) << "the step in progress finished, nothing after it";
}

TEST_F(Safety, ObjectJumpWhileWalkingStopsWalking) {
  see_object(0.0);
  safety.command_steps({{0.08, kInf}, {0.08, kInf}, {0.08, kInf}});
  run(0.1);
  see_object(robot.read().t_s, Vec3(1.0, 0.6, 0.8));  // 0.6 m sideways in 0.1 s
  EXPECT_EQ(robot.read().steps_queued, 0);
  EXPECT_EQ(safety.counters().stops, 1u);
}

TEST_F(Safety, GripperClosesOnlyAtTheVerifiedGrasp) {
  safety.command_gripper(desc.gripper.max_rad);
  run(5.0);
  const double open = robot.read().gripper_opening_m;
  safety.command_gripper(0.03);  // no verified grasp
  run(2.0);
  EXPECT_EQ(robot.read().gripper_opening_m, open);
  EXPECT_EQ(safety.counters().gripper_close_refused, 1u);
  Vec6d q_grasp;
  for (int i = 0; i < 6; ++i) q_grasp[i] = 0.4 * desc.right_arm.joints[i].min_rad + 0.6 * desc.right_arm.joints[i].max_rad;
  safety.note_verified_grasp(q_grasp, 0.07);
  safety.command_gripper(0.07);  // pre-shape: allowed anywhere
  run(2.0);
  EXPECT_NEAR(robot.read().gripper_opening_m, 0.07, 1e-9);
  safety.command_gripper(0.05);  // arm not there yet
  run(2.0);
  EXPECT_NEAR(robot.read().gripper_opening_m, 0.07, 1e-9);
  safety.command_arm(q_grasp);
  run(10.0);
  safety.command_gripper(0.05);
  run(2.0);
  EXPECT_NEAR(robot.read().gripper_opening_m, 0.05, 1e-9);
}

TEST(SafetyLimits, InvalidLimitsAreRejectedNamingTheField) {
  SafetyLimits l;
  l.pose_freshness_s = 0;
  EXPECT_NE(l.validate().find("pose_freshness_s"), std::string::npos);
  const RobotDescription d = suralp_description();
  KinematicRobot r(d);
  EXPECT_THROW(SafetyFilter(r, d, l), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::control

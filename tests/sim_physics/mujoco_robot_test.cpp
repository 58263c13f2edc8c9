// The robot under physics behind RobotInterface: the step commands a control client sends
// (forward, on an arc, backwards) are walked without a fall, one after the other; read()
// reports the robot's own odometry, which stays within a centimetre of the physics' truth,
// and where the steps' arcs say it should be; the neck, the arm and the gripper go where
// they are told; the walking sample carries the references and a measured ZMP.
#include "vgrasp/sim/mujoco_robot.hpp"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "vgrasp/control/safety_filter.hpp"

namespace vgrasp::sim {
namespace {

MujocoRobotOptions options() {
  MujocoRobotOptions o;
  o.walking.step_period_s = 0.5;  // the control client's gait
  o.walking.double_support_s = 0.1;
  o.walking.start_time_s = o.walking.stop_time_s = 0.5;
  o.walking.standing_before_s = o.walking.standing_after_s = 0.5;
  return o;
}

double yaw(const Pose& X) { return std::atan2(X.linear()(1, 0), X.linear()(0, 0)); }

/// Commands `steps` and runs the physics until the robot stands again (at most 30 s),
/// failing the test on a fall; returns the body's displacement the steps' arcs plan.
Pose walk(MujocoRobot& robot, const std::vector<control::StepCommand>& steps) {
  robot.command_steps(steps);
  Pose planned = Pose::Identity();
  for (const auto& s : steps) planned = planned * control::step_displacement(s);
  while (!robot.read().standing_still && robot.read().t_s < 30.0) {
    robot.step(0.02);
    if (robot.fallen()) {
      ADD_FAILURE() << "fell at t = " << robot.read().t_s;
      break;
    }
  }
  return planned;
}

TEST(MujocoRobot, WalksTheCommandedStepsAndKnowsWhereItIs) {
  const auto d = control::suralp_description();
  MujocoRobotOptions o = options();
  o.walking.com_height_m = d.com_height_m;
  MujocoRobot robot(d, o);
  const std::vector<control::StepCommand> steps = {{0.10, INFINITY}, {0.10, INFINITY}, {0.10, 0.6}, {-0.06, INFINITY}};
  robot.command_steps(steps);
  Pose planned = Pose::Identity();
  for (const auto& s : steps) planned = planned * control::step_displacement(s);
  int samples_with_zmp = 0;
  while (!robot.read().standing_still && robot.read().t_s < 30.0) {
    robot.step(0.02);
    samples_with_zmp += robot.read().walking.has_zmp_measured ? 1 : 0;
    ASSERT_FALSE(robot.fallen()) << "at t = " << robot.read().t_s;
  }
  const auto s = robot.read();
  const Pose truth = robot.true_X_WB();
  const double yaw_now = yaw(s.X_WB), planned_yaw = yaw(planned);
  const double odo_err = (s.X_WB.translation() - truth.translation()).head<2>().norm();
  const double plan_err = (s.X_WB.translation() - planned.translation()).head<2>().norm();
  std::printf("4 steps in %.1f s: odometry %.1f mm from the truth, %.1f mm and %.2f deg from the steps' arcs\n", s.t_s,
              odo_err * 1e3, plan_err * 1e3, (yaw_now - planned_yaw) * 57.3);
  EXPECT_EQ(s.steps_done, 4u);
  EXPECT_LT(odo_err, 0.01);
  EXPECT_LT(plan_err, 0.03);
  EXPECT_LT(std::abs(yaw_now - planned_yaw), 2.0 * M_PI / 180);
  EXPECT_GT(samples_with_zmp, 100);
}

TEST(MujocoRobot, WalksSideStepsAndAStepsSidewaysPart) {
  // A side step left, one right, and a step 6 cm forward then 4 cm right, as a control
  // client's corrective steps are: no fall, each counted once, the odometry within a
  // centimetre of the truth and the body where the steps put it.
  const auto d = control::suralp_description();
  MujocoRobot robot(d, options());
  const Pose start = robot.true_X_WB();
  const std::vector<control::StepCommand> steps = {{0.0, INFINITY, 0.06}, {0.0, INFINITY, -0.06}, {0.06, INFINITY, -0.04}};
  const Pose planned = walk(robot, steps);
  ASSERT_FALSE(robot.fallen());
  const auto s = robot.read();
  const Pose truth = robot.true_X_WB();
  const double odo_err = (s.X_WB.translation() - truth.translation()).head<2>().norm();
  const Vec2 moved = (start.inverse() * truth).translation().head<2>();
  std::printf("side steps in %.1f s: moved (%.1f, %.1f) mm (planned (%.1f, %.1f)); odometry %.1f mm from the truth\n", s.t_s,
              moved.x() * 1e3, moved.y() * 1e3, planned.translation().x() * 1e3, planned.translation().y() * 1e3, odo_err * 1e3);
  EXPECT_EQ(s.steps_done, 3u);
  EXPECT_LT(odo_err, 0.01);
  EXPECT_LT((moved - planned.translation().head<2>()).norm(), 0.02);
}

TEST(MujocoRobot, TurnsOnTheSpotWithAForwardAndABackArc) {
  // The control client's turning steps at the stand point: 10 cm forward turning left as
  // tight as walking.min_turn_radius_m allows (19 degrees), then 8 cm back turning left
  // further (15 degrees). No fall; the body ends turned 34 degrees near where it started.
  const auto d = control::suralp_description();
  MujocoRobot robot(d, options());
  const Pose start = robot.true_X_WB();
  const std::vector<control::StepCommand> steps = {{0.10, -0.30, 0.0}, {-0.08, 0.30, 0.0}};
  const Pose planned = walk(robot, steps);
  ASSERT_FALSE(robot.fallen());
  const auto s = robot.read();
  const Pose moved = start.inverse() * robot.true_X_WB();
  std::printf("turn on the spot in %.1f s: moved (%.1f, %.1f) mm, turned %.1f deg (planned (%.1f, %.1f) mm, %.1f deg)\n",
              s.t_s, moved.translation().x() * 1e3, moved.translation().y() * 1e3, yaw(moved) * 180 / M_PI,
              planned.translation().x() * 1e3, planned.translation().y() * 1e3, yaw(planned) * 180 / M_PI);
  EXPECT_EQ(s.steps_done, 2u);
  EXPECT_NEAR(yaw(planned), 34.4 * M_PI / 180, 0.5 * M_PI / 180);
  EXPECT_NEAR(yaw(moved), yaw(planned), 3.0 * M_PI / 180);
  EXPECT_LT((moved.translation() - planned.translation()).head<2>().norm(), 0.02);
  EXPECT_LT(planned.translation().head<2>().norm(), 0.05) << "near where it started";
}

TEST(MujocoRobot, TheNeckTheArmAndTheGripperGoWhereTheyAreTold) {
  const auto d = control::suralp_description();
  MujocoRobot robot(d, options());
  robot.command_neck(Vec2(0.4, -0.2), Vec2::Zero());
  control::Vec6d arm;
  arm << 0.2, 0.5, -0.3, 0.8, 0.1, 0.3;
  robot.command_arm(arm);
  robot.command_gripper(0.03);
  for (int i = 0; i < 100; ++i) robot.step(0.01);
  const auto s = robot.read();
  std::printf("after 1 s: neck %.4f %.4f rad, arm error %.4f rad, gripper %.4f m\n", s.q_neck[0], s.q_neck[1],
              (s.q_arm - arm).cwiseAbs().maxCoeff(), s.gripper_opening_m);
  EXPECT_NEAR(s.q_neck[0], 0.4, 0.01);
  EXPECT_NEAR(s.q_neck[1], -0.2, 0.01);
  EXPECT_LT((s.q_arm - arm).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_NEAR(s.gripper_opening_m, 0.03, 0.002);
  EXPECT_FALSE(robot.fallen());
  EXPECT_TRUE(s.standing_still);
}

TEST(MujocoRobot, ItsImuTellsTheSafetyLayerOfAFallInTimeForASafeStop) {
  // Walking four steps through the safety layer, the robot is pushed 1200 N sideways for
  // 0.1 s in its first step: it falls, with or without a safe stop (no stop saves a robot
  // pushed that hard; 1000 N it still recovers from). The fall detector, on the IMU in
  // RobotState, must see it coming while there is time to stop (no further steps, the
  // behaviour told), and must not trip on the same steps unpushed.
  const auto d = control::suralp_description();
  struct Case {
    const char* name;
    bool push, safe_stop;
  };
  for (const Case c : {Case{"not pushed", false, true}, Case{"pushed, no safe stop", true, false},
                       Case{"pushed, safe stop", true, true}}) {
    SCOPED_TRACE(c.name);
    MujocoRobot robot(d, options());
    control::SafetyLimits limits;
    if (!c.safe_stop) limits.fall.max_tilt_rad = limits.fall.onset_tilt_rad = 1.5;  // never trips
    control::SafetyFilter safety(robot, d, limits);
    auto tick = [&] {
      robot.step(0.01);
      const double t = robot.read().t_s;
      safety.note_observation(t, Pose(Eigen::Translation3d(2.0, 0, 0.8)), {0.01, 0.01});  // a fresh pose: steps allowed
      safety.check(t);
    };
    tick();
    safety.command_steps({{0.10, INFINITY}, {0.10, INFINITY}, {0.10, INFINITY}, {0.10, INFINITY}});
    ASSERT_EQ(robot.read().steps_queued, 4);
    double detected_at = -1, fell_at = -1, max_tilt = 0;
    while (robot.read().t_s < 20.0 && fell_at < 0 && !(robot.read().steps_done == 4 && robot.read().standing_still)) {
      const double t = robot.read().t_s;
      auto* f = robot.model().data()->xfrc_applied + 6 * robot.model().body("pelvis");
      f[1] = c.push && t >= 1.6 && t < 1.7 ? 1200.0 : 0.0;
      tick();
      ASSERT_TRUE(robot.read().has_imu);
      max_tilt = std::max(max_tilt, std::acos(std::clamp(robot.true_X_WB().linear()(2, 2), -1.0, 1.0)));
      if (detected_at < 0 && !safety.fault().empty()) detected_at = robot.read().t_s;
      if (robot.fallen()) fell_at = robot.read().t_s;
    }
    std::printf("%s: %s at %.2f s; fall detected at %.2f s (%s); largest tilt %.1f deg; %d steps done\n", c.name,
                fell_at > 0 ? "fell" : "on its feet", fell_at, detected_at, safety.fault().c_str(), max_tilt * 57.2958,
                static_cast<int>(robot.read().steps_done));
    if (!c.push) {
      EXPECT_LT(fell_at, 0.0);
      EXPECT_TRUE(safety.fault().empty()) << safety.fault();
      EXPECT_EQ(robot.read().steps_done, 4u);
      continue;
    }
    EXPECT_GT(fell_at, 0.0) << "the push was meant to topple it";
    if (!c.safe_stop) continue;
    ASSERT_GT(detected_at, 1.6) << "not detected";
    EXPECT_GT(fell_at - detected_at, 0.2) << "detected too late to stop";
    EXPECT_EQ(robot.read().steps_queued, 0) << "no further steps";
    EXPECT_EQ(safety.counters().falls, 1u);
  }
}

}  // namespace
}  // namespace vgrasp::sim

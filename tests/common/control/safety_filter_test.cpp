// The safety layer in front of the kinematic robot: non-finite values in every
// field of every command are dropped, limits are enforced (positions, and the speed
// and acceleration of the streamed setpoints), steps are refused and walking stops on
// a stale, uncertain or moving object pose, observation times ahead of the robot's
// clock or going backwards are refused, the arm does not reach on a stale pose, and
// the gripper closes only at a verified grasp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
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
  /// Control ticks at 100 Hz: the robot moves, the filter streams its setpoints.
  void run(double seconds) {
    for (int i = 0; i < static_cast<int>(std::lround(seconds * 100)); ++i) {
      robot.step(0.01);
      safety.check(robot.read().t_s);
    }
  }
  static Pose at(const Vec3& p) {
    Pose X = Pose::Identity();
    X.translation() = p;
    return X;
  }
  void see_object(double t, const Vec3& p = Vec3(1.0, 0, 0.8), double sigma = 0.01) {
    safety.note_observation(t, at(p), {sigma, 0.01});
  }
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
  safety.note_observation(kNaN, at(Vec3::Zero()), {0.01, 0.01});
  safety.note_observation(0.0, at(Vec3(kNaN, 0, 0)), {0.01, 0.01});
  safety.note_observation(0.0, at(Vec3::Zero()), {kInf, 0.01});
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
  // A jump in W (in no time at all): refused until three consistent observations.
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
  for (int i = 0; i < 1000; ++i) {  // reaching needs a fresh pose all the way
    see_object(robot.read().t_s);
    run(0.01);
  }
  safety.command_arm(q_grasp);
  for (int i = 0; i < 1000; ++i) {
    see_object(robot.read().t_s);
    run(0.01);
  }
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

namespace vgrasp::control {
namespace {

// Feeds a sequence of observations at `hz` and counts how often the filter judged the
// object to be moving.
struct Feed {
  RobotDescription desc = suralp_description();
  KinematicRobot robot{desc};
  SafetyFilter safety{robot, desc};
  std::uint64_t motions() const { return safety.counters().object_motion; }
  void at(double t, const Vec3& p, double sigma, const Vec3& axis = Vec3::UnitZ(), double angle = 0.0) {
    while (robot.read().t_s < t - 1e-9) robot.step(0.01);
    Pose X = Pose::Identity();
    X.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    X.translation() = p;
    safety.note_observation(t, X, {sigma, 0.005});
  }
};

TEST(SafetyObjectMotion, APoseDriftingTwentyNineCentimetresPerFrameIsCaught) {
  // Under the old per-observation jump limit of 0.30 m this drift passed every check.
  Feed f;
  for (int k = 0; k < 30; ++k) f.at(k / 30.0, Vec3(1.0 + 0.29 * k, 0, 0.8), 0.005);
  EXPECT_GE(f.motions(), 29u) << "every drifted observation is a motion";
  EXPECT_NE(f.safety.walking_blocked_reason(f.robot.read().t_s).find("seemed to move"), std::string::npos);
  // A slow drift too: 0.5 m/s in 1 cm steps at 50 Hz, each step within the noise allowance.
  Feed slow;
  for (int k = 0; k < 50; ++k) slow.at(k / 50.0, Vec3(1.0 + 0.01 * k, 0, 0.8), 0.005);
  EXPECT_GE(slow.motions(), 1u) << "judged against the whole window, not the previous frame only";
}

TEST(SafetyObjectMotion, NoiseOfAStaticObjectIsNotMotion) {
  // 1 m away, the detector's depth noise is a few millimetres: 10 s at 30 Hz of it, with
  // the sigma the observations state, never trips.
  Feed f;
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sigma = 0.004;
  for (int k = 0; k < 300; ++k)
    f.at(k / 30.0, Vec3(1.0, 0, 0.8) + Vec3(n(rng), n(rng), n(rng)) * (sigma / std::sqrt(3.0)), sigma, Vec3::UnitZ(),
         0.003 * n(rng));
  EXPECT_EQ(f.motions(), 0u);
  EXPECT_EQ(f.safety.walking_blocked_reason(f.robot.read().t_s), "");
}

TEST(SafetyObjectMotion, ATurningPoseIsCaught) {
  Feed f;
  for (int k = 0; k < 30; ++k) f.at(k / 30.0, Vec3(1.0, 0, 0.8), 0.002, Vec3::UnitZ(), 0.05 * k);  // 1.5 rad/s
  EXPECT_GE(f.motions(), 1u);
}

TEST(SafetyObjectMotion, AZeroCovarianceIsFlooredNotTakenAsCertainty) {
  // Two observations 2 mm apart in 10 ms, claiming zero uncertainty: the floor
  // (0.5 mm each) still calls that motion (0.2 m/s beyond 3 sigma), but 1 mm is noise.
  Feed a;
  a.at(0.00, Vec3(1.0, 0, 0.8), 0.0);
  a.at(0.01, Vec3(1.001, 0, 0.8), 0.0);
  EXPECT_EQ(a.motions(), 0u) << "1 mm is within 3 x the floor";
  a.at(0.02, Vec3(1.005, 0, 0.8), 0.0);
  EXPECT_EQ(a.motions(), 1u);
}

TEST(SafetyObservationTime, FutureDatedOrBackwardsObservationsAreRefusedAndTheNextFreshOneAccepted) {
  Feed f;
  f.robot.step(1.0);
  f.at(1.0, Vec3(1.0, 0, 0.8), 0.01);
  EXPECT_EQ(f.safety.check_observation_time(1000.0).find("ahead of the robot's clock") != std::string::npos, true);
  f.safety.note_observation(1000.0, Pose::Identity(), {0.01, 0.01});
  EXPECT_EQ(f.safety.counters().observations_future, 2u);
  // The forged time did not keep the pose fresh: 1 s later it is stale.
  f.robot.step(1.0);
  EXPECT_NE(f.safety.walking_blocked_reason(f.robot.read().t_s).find("old"), std::string::npos);
  // Backwards within what was accepted: refused.
  EXPECT_NE(f.safety.check_observation_time(0.5), "");
  EXPECT_EQ(f.safety.counters().observations_backwards, 1u);
  // The next fresh one is accepted and walking may go on.
  f.at(f.robot.read().t_s, Vec3(1.0, 0, 0.8), 0.01);
  EXPECT_EQ(f.safety.walking_blocked_reason(f.robot.read().t_s), "");
}

TEST(SafetySetpoints, ArmAndNeckMoveWithinTheirSpeedAndAccelerationLimits) {
  RobotDescription desc = suralp_description();
  KinematicRobot robot{desc};
  SafetyFilter safety{robot, desc};
  Vec6d far = Vec6d::Zero();
  far[1] = 1.5;  // shoulder pitch, 86 degrees away: a jump in one command
  far[3] = 1.2;
  safety.command_arm(far);
  safety.command_neck(Vec2(2.0, 0.4), Vec2::Zero());
  Vec6d q_prev = robot.read().q_arm, v_prev = Vec6d::Zero();
  Vec2 n_prev = robot.read().q_neck, nv_prev = Vec2::Zero();
  const double dt = 0.01;
  double max_v = 0, max_a = 0, max_nv = 0, max_na = 0;
  for (int k = 0; k < 400; ++k) {
    robot.step(dt);
    safety.check(robot.read().t_s);
    const Vec6d q = robot.read().q_arm, v = (q - q_prev) / dt;
    const Vec2 n = robot.read().q_neck, nv = (n - n_prev) / dt;
    if (k > 0) {
      max_a = std::max(max_a, ((v - v_prev).cwiseAbs().array() / dt).maxCoeff());
      max_na = std::max(max_na, ((nv - nv_prev).cwiseAbs().array() / dt).maxCoeff());
    }
    max_v = std::max(max_v, v.cwiseAbs().maxCoeff());
    max_nv = std::max(max_nv, nv.cwiseAbs().maxCoeff());
    q_prev = q, v_prev = v, n_prev = n, nv_prev = nv;
  }
  const auto& arm = desc.right_arm.joints[1];
  const auto& pan = desc.neck.joints[0];
  EXPECT_LE(max_v, arm.max_velocity_rad_s * (1 + 1e-9));
  EXPECT_GT(max_v, 0.9 * arm.max_velocity_rad_s) << "and it does use the speed it has";
  // One tick of the robot's own step can add one a·dt on top of the setpoint's.
  EXPECT_LE(max_a, 2.0 * arm.max_acceleration_rad_s2 * (1 + 1e-9));
  EXPECT_LE(max_nv, pan.max_velocity_rad_s * (1 + 1e-9));
  EXPECT_LE(max_na, 2.0 * pan.max_acceleration_rad_s2 * (1 + 1e-9));
  EXPECT_NEAR(robot.read().q_arm[1], 1.5, 1e-9) << "the target is reached exactly";
  EXPECT_NEAR(robot.read().q_neck[0], 2.0, 1e-9);
}

TEST(SafetySetpoints, NoReachingTowardTheGraspOnAStalePose) {
  RobotDescription desc = suralp_description();
  KinematicRobot robot{desc};
  SafetyFilter safety{robot, desc};
  Vec6d grasp = Vec6d::Zero();
  grasp[1] = 1.0;
  safety.note_verified_grasp(grasp, 0.07);
  safety.note_observation(0.0, Pose::Identity(), {0.01, 0.01});
  safety.command_arm(grasp);
  for (int k = 0; k < 100; ++k) {  // 1 s: the pose goes stale after 0.4 s
    robot.step(0.01);
    safety.check(robot.read().t_s);
  }
  const double reached = robot.read().q_arm[1];
  EXPECT_LT(reached, 0.9) << "the arm stopped short of the grasp";
  EXPECT_GT(reached, 0.2) << "it moved while the pose was fresh";
  EXPECT_EQ(safety.counters().arm_holds, 1u);
  // Moving away from the grasp is always allowed.
  Vec6d away = Vec6d::Zero();
  safety.command_arm(away);
  for (int k = 0; k < 50; ++k) {
    robot.step(0.01);
    safety.check(robot.read().t_s);
  }
  EXPECT_LT(robot.read().q_arm[1], reached);
  // A fresh pose: the reach resumes and ends at the grasp.
  safety.command_arm(grasp);
  for (int k = 0; k < 150; ++k) {
    robot.step(0.01);
    safety.note_observation(robot.read().t_s, Pose::Identity(), {0.01, 0.01});
    safety.check(robot.read().t_s);
  }
  EXPECT_NEAR(robot.read().q_arm[1], 1.0, 1e-9);
}

TEST(SetpointLimiter, ReachesTheTargetWithinSpeedAndAccelerationAndStopsOnIt) {
  SetpointLimiter<1> l(Eigen::Matrix<double, 1, 1>(2.0), Eigen::Matrix<double, 1, 1>(5.0));
  l.reset(Eigen::Matrix<double, 1, 1>(0.0), 0.0);
  l.set_target(Eigen::Matrix<double, 1, 1>(3.0));
  double prev = 0, v_prev = 0, t = 0;
  for (int k = 0; k < 300; ++k) {
    t += 0.01;
    const double x = l.advance(t)[0], v = (x - prev) / 0.01;
    EXPECT_LE(std::abs(v), 2.0 + 1e-9);
    EXPECT_LE(std::abs(v - v_prev) / 0.01, 5.0 + 1e-6) << "at t=" << t;
    EXPECT_LE(x, 3.0 + 1e-12) << "never past the target";
    prev = x, v_prev = v;
  }
  EXPECT_EQ(l.setpoint()[0], 3.0);
  EXPECT_TRUE(l.at_target());
}

}  // namespace
}  // namespace vgrasp::control

namespace vgrasp::control {
namespace {

// The kinematic robot with an IMU the test sets: it tips about its y axis at `rate` from
// `tip_from_s` on (the gyro reads the rate, gravity's direction follows the tilt), and
// sways +-sway_deg at 1 Hz before.
class TippingRobot final : public RobotInterface {
 public:
  explicit TippingRobot(const RobotDescription& d) : robot_(d) {}
  KinematicRobot& inner() { return robot_; }
  double tip_from_s = 1e9, rate_rad_s = 0.0, sway_rad = 0.0;
  RobotState read() const override {
    RobotState s = robot_.read();
    const double t = s.t_s;
    double tilt = sway_rad * std::sin(2 * M_PI * t), rate = sway_rad * 2 * M_PI * std::cos(2 * M_PI * t);
    if (t > tip_from_s) {
      tilt = rate_rad_s * (t - tip_from_s);
      rate = rate_rad_s;
    }
    s.has_imu = true;
    s.down_B = Eigen::AngleAxisd(tilt, Vec3::UnitY()).toRotationMatrix().transpose() * Vec3(0, 0, -1);
    s.gyro_B = Vec3(0, rate, 0);
    return s;
  }
  void command_neck(const Vec2& q, const Vec2& qd) override { robot_.command_neck(q, qd); }
  void command_arm(const Vec6d& q) override { robot_.command_arm(q); }
  void command_gripper(double o) override { robot_.command_gripper(o); }
  void command_steps(const std::vector<StepCommand>& s) override { robot_.command_steps(s); }
  void stop_walking() override { robot_.stop_walking(); }

 private:
  KinematicRobot robot_;
};

struct FallRig {
  RobotDescription desc = suralp_description();
  TippingRobot robot{desc};
  SafetyFilter safety{robot, desc};
  std::vector<std::string> kinds;
  FallRig() {
    safety.on_event = [this](const std::string& k, const std::string&) { kinds.push_back(k); };
  }
  void run(double seconds) {
    for (int i = 0; i < static_cast<int>(std::lround(seconds * 100)); ++i) {
      robot.inner().step(0.01);
      safety.check(robot.read().t_s);
    }
  }
};

TEST(SafetyFall, WalkingSwayIsNotAFall) {
  FallRig r;
  r.robot.sway_rad = 2.0 * M_PI / 180;  // twice the largest tilt seen walking under physics
  r.safety.note_observation(0.0, Pose::Identity(), {0.01, 0.01});
  r.run(10.0);
  EXPECT_TRUE(r.safety.fault().empty()) << r.safety.fault();
  EXPECT_EQ(r.safety.counters().falls, 0u);
}

TEST(SafetyFall, AFallStopsTheWalkBrakesTheArmAndRefusesEverythingAfter) {
  FallRig r;
  r.safety.note_observation(0.0, Pose::Identity(), {0.01, 0.01});
  r.safety.command_steps({{0.08, kInf}, {0.08, kInf}, {0.08, kInf}, {0.08, kInf}});
  Vec6d far = Vec6d::Zero();
  far[0] = -1.0;
  r.robot.tip_from_s = 0.5;
  r.robot.rate_rad_s = 40.0 * M_PI / 180;
  for (int i = 0; i < 100 && r.safety.fault().empty(); ++i) {
    if (i == 45) r.safety.command_arm(far);  // a long arm motion under way when the robot tips
    r.robot.inner().step(0.01);
    r.safety.note_observation(r.robot.read().t_s, Pose::Identity(), {0.01, 0.01});
    r.safety.check(r.robot.read().t_s);
  }
  const std::string fault = r.safety.fault();
  ASSERT_FALSE(fault.empty()) << "40 deg/s past 5 degrees is a fall";
  const double t_detect = r.robot.read().t_s;
  // 5 degrees at 40 deg/s: 0.125 s after the tip began, within a tick.
  EXPECT_NEAR(t_detect, 0.5 + 5.0 / 40.0, 0.02) << fault;
  EXPECT_NE(fault.find("fall detected"), std::string::npos) << fault;
  EXPECT_EQ(r.safety.counters().falls, 1u);
  EXPECT_EQ(r.robot.read().steps_queued, 0) << "no further steps";
  const Vec6d arm_at_stop = r.robot.read().q_arm;
  r.run(3.0);
  // The arm braked to rest near where it was: at 120 deg/s and 360 deg/s^2 the stopping
  // distance is at most v^2 / 2a = 20 degrees; the commanded target was 57 degrees away.
  EXPECT_LT((r.robot.read().q_arm - arm_at_stop).cwiseAbs().maxCoeff(), 0.35);
  EXPECT_GT((r.robot.read().q_arm - far).cwiseAbs().maxCoeff(), 0.3);
  const RobotState before = r.robot.read();
  r.safety.command_steps({{0.08, kInf}});
  r.safety.command_arm(Vec6d::Zero());
  r.safety.command_neck(Vec2(0.3, 0.3), Vec2::Zero());
  r.safety.command_gripper(0.0);
  r.run(2.0);
  const RobotState after = r.robot.read();
  EXPECT_EQ(after.steps_queued, 0);
  EXPECT_EQ(after.steps_done, before.steps_done);
  EXPECT_EQ(after.q_arm, before.q_arm);
  EXPECT_EQ(after.q_neck, before.q_neck);
  EXPECT_EQ(after.gripper_opening_m, before.gripper_opening_m);
  EXPECT_EQ(r.safety.counters().refused_after_fault, 4u);
  EXPECT_NE(r.safety.walking_blocked_reason(after.t_s).find("safe stop"), std::string::npos);
  EXPECT_NE(std::find(r.kinds.begin(), r.kinds.end(), "fall"), r.kinds.end());
  EXPECT_EQ(r.safety.fault(), fault) << "latched";
}

TEST(SafetyFall, ARobotWithoutAnImuIsNeverJudgedFallen) {
  const RobotDescription d = suralp_description();
  KinematicRobot robot(d);
  SafetyFilter safety(robot, d);
  for (int i = 0; i < 100; ++i) {
    robot.step(0.01);
    safety.check(robot.read().t_s);
  }
  EXPECT_FALSE(robot.read().has_imu);
  EXPECT_TRUE(safety.fault().empty());
  SafetyLimits bad;
  bad.fall.onset_tilt_rad = 1.0;  // above max_tilt_rad
  EXPECT_NE(bad.validate().find("fall.onset_tilt_rad"), std::string::npos) << bad.validate();
}

}  // namespace
}  // namespace vgrasp::control

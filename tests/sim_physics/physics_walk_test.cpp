// The walking generator's gait under physics as the simulated robot walks it (the whole
// body's CoM on the reference, the balance stabiliser on): six swings straight and on a
// 90-degree arc, with the thesis's parameters and with the control client's faster ones,
// end on their feet, where the plan ends (within 3 cm and 2 degrees), and the ZMP the ankle
// sensors give agrees with the centre of pressure of the contact forces themselves (within
// 5 mm rms): the sensor model the stabiliser closes its loop on; the robot's leg odometry
// stays within 3 mm and 0.1 deg per swing of the truth. Against the same gait open loop the
// stabiliser keeps the contact forces' centre of pressure at least 15 mm inside the support
// polygon in >= 98 % of the ticks and cuts the ZMP's error against the reference by at least
// a quarter. Pushed at the pelvis in single support (100 N for 0.1 s, four directions) it
// walks on.
#include "vgrasp/sim/physics_walk.hpp"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

namespace vgrasp::sim {
namespace {

struct Gait {
  const char* name;
  double period_s, double_support_s, turn_radius_m;
};
// 6 swings of 0.10 m walk control::arc_path_length of path (0.5 m: the first and last
// swings are half steps); this radius turns them through 90 degrees to the left (0.32 m).
const double kR90 = -control::arc_path_length(6, 0.10) / (M_PI / 2);
const Gait kGaits[] = {{"thesis, straight", 1.0, 0.2, INFINITY},
                       {"thesis, 90 deg arc", 1.0, 0.2, kR90},
                       {"control client, straight", 0.5, 0.1, INFINITY},
                       {"control client, 90 deg arc", 0.5, 0.1, kR90}};

/// As MujocoRobot walks.
PhysicsWalkOptions robots_gait(const control::RobotDescription& robot) {
  PhysicsWalkOptions o;
  o.walking.com_height_m = robot.com_height_m;
  o.whole_body_com = true;
  o.balance = control::BalanceOptions{};
  return o;
}

TEST(PhysicsWalk, SixSwingsStraightAndOnANinetyDegreeArcWithoutAFall) {
  const auto robot = control::suralp_description();
  for (const Gait& c : kGaits) {
    SCOPED_TRACE(c.name);
    PhysicsWalkOptions o = robots_gait(robot);
    o.walking.step_period_s = c.period_s;
    o.walking.double_support_s = c.double_support_s;
    o.turn_radius_m = c.turn_radius_m;
    o.swings = 6;
    const PhysicsWalkResult r = walk_under_physics(robot, o);
    std::printf("%s: %s, ZMP vs reference %.1f mm rms, sensors vs contacts %.1f mm rms, end %.1f mm and %.2f deg "
                "from the plan (heading %.1f deg); leg odometry off the truth by %.1f mm and %.2f deg\n",
                c.name, r.fell ? "FELL" : "on its feet", r.zmp_rms_m * 1e3, r.sensor_vs_contacts_rms_m * 1e3,
                r.final_position_error_m * 1e3, (r.final_yaw_rad - r.planned_yaw_rad) * 57.2958, r.final_yaw_rad * 57.2958,
                r.odometry_position_error_m * 1e3, r.odometry_yaw_error_rad * 57.2958);
    EXPECT_FALSE(r.fell) << r.reason;
    EXPECT_TRUE(r.reason.empty()) << r.reason;
    EXPECT_NEAR(r.simulated_s, r.duration_s, 0.02) << "the whole plan ran";
    EXPECT_LT(r.final_position_error_m, 0.03);
    EXPECT_LT(std::abs(r.final_yaw_rad - r.planned_yaw_rad), 2.0 * M_PI / 180);
    if (std::isfinite(c.turn_radius_m)) {
      EXPECT_NEAR(r.planned_yaw_rad, M_PI / 2, 0.05);
    }
    EXPECT_LT(r.sensor_vs_contacts_rms_m, 0.005);
    EXPECT_GT(r.sensor_vs_contacts_rms_m, 0.0) << "measured at all";
    // The robot's own leg odometry (encoders, the gait's phase, gyro) against the truth:
    // within 3 mm and 0.1 deg per swing (measured up to 1.6 mm per swing on the arc).
    EXPECT_EQ(r.odometry_support_changes, 6u);
    EXPECT_LT(r.odometry_position_error_m, 6 * 0.003);
    EXPECT_LT(r.odometry_yaw_error_rad, 6 * 0.1 * M_PI / 180);
    // The IMU's attitude filter against the truth (measured 0.04-0.14 deg rms, worst 0.5),
    // and no fall detected on a walk that does not fall.
    EXPECT_LT(r.tilt_error_rms_rad, 0.3 * M_PI / 180);
    EXPECT_LT(r.tilt_error_max_rad, 1.0 * M_PI / 180);
    EXPECT_LT(r.fall_detected_at_s, 0.0) << r.fall_detection;
  }
}

TEST(PhysicsWalk, TheStabiliserKeepsTheZmpInsideTheSolesAndCutsItsErrorAgainstOpenLoop) {
  const auto robot = control::suralp_description();
  for (const Gait& c : kGaits) {
    SCOPED_TRACE(c.name);
    PhysicsWalkOptions o = robots_gait(robot);
    o.walking.step_period_s = c.period_s;
    o.walking.double_support_s = c.double_support_s;
    o.turn_radius_m = c.turn_radius_m;
    const PhysicsWalkResult closed = walk_under_physics(robot, o);
    o.balance.reset();
    const PhysicsWalkResult open = walk_under_physics(robot, o);
    std::printf("%s: ZMP vs reference %.1f mm rms open loop, %.1f mm with the stabiliser; contact ZMP >= 15 mm inside "
                "the support polygon in %.1f %% / %.1f %% of the ticks\n",
                c.name, open.zmp_rms_m * 1e3, closed.zmp_rms_m * 1e3, 100 * open.margin_15mm_share,
                100 * closed.margin_15mm_share);
    ASSERT_FALSE(closed.fell) << closed.reason;
    EXPECT_TRUE(closed.reason.empty()) << closed.reason;
    EXPECT_GE(closed.margin_15mm_share, 0.98);
    EXPECT_LT(closed.zmp_rms_m, 0.75 * open.zmp_rms_m);
    EXPECT_LT(closed.zmp_rms_m, 0.040);
    EXPECT_NEAR(static_cast<double>(closed.trace.size()), closed.duration_s / o.walking.dt_s, 2.0) << "one sample per tick";
  }
}

TEST(PhysicsWalk, PushedAtThePelvisWhileWalkingItStaysOnItsFeet) {
  const auto robot = control::suralp_description();
  // 100 N for 0.1 s in single support (the thesis's gait at t = 4.2 s, on the right foot),
  // forward, backward and to either side.
  for (const Vec3& push : {Vec3(100, 0, 0), Vec3(-100, 0, 0), Vec3(0, 100, 0), Vec3(0, -100, 0)}) {
    PhysicsWalkOptions o = robots_gait(robot);
    o.swings = 6;
    o.push_n = push;
    o.push_at_s = 4.2;
    const PhysicsWalkResult r = walk_under_physics(robot, o);
    std::printf("walking, pushed %+.0f %+.0f N: %s, largest tilt %.2f deg, end %.1f mm from the plan\n", push.x(), push.y(),
                r.fell ? "FELL" : "on its feet", r.max_tilt_rad * 57.3, r.final_position_error_m * 1e3);
    EXPECT_FALSE(r.fell) << r.reason;
    EXPECT_LT(r.final_position_error_m, 0.03);
    EXPECT_LT(r.fall_detected_at_s, 0.0) << "a push it recovers from is no fall: " << r.fall_detection;
  }
}

TEST(PhysicsWalk, APushThatTopplesItIsDetectedWellBeforeThePelvisIsDown) {
  // 1000 N for 0.1 s sideways in single support (800 N it still recovers from, tilting 6
  // degrees): the IMU's fall detector must fire while there is time for a safe stop.
  const auto robot = control::suralp_description();
  PhysicsWalkOptions o = robots_gait(robot);
  o.swings = 6;
  o.push_n = Vec3(0, 1000, 0);
  o.push_at_s = 2.0;
  const PhysicsWalkResult r = walk_under_physics(robot, o);
  std::printf("pushed 1000 N sideways: %s at %.2f s; fall detected at %.2f s (%s)\n", r.fell ? "fell" : "on its feet",
              r.fell_at_s, r.fall_detected_at_s, r.fall_detection.c_str());
  ASSERT_TRUE(r.fell) << "the push was meant to topple it";
  ASSERT_GE(r.fall_detected_at_s, o.push_at_s) << "not detected";
  EXPECT_GT(r.fell_at_s - r.fall_detected_at_s, 0.3);
}

}  // namespace
}  // namespace vgrasp::sim

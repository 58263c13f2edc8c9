// The robot messages' walking steps (protocol 1.3): back and side steps survive the wire,
// out-of-range values are refused naming the field; the robot's IMU (1.8) likewise.
#include "vgrasp/proto/robot_convert.hpp"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace vgrasp::proto {
namespace {

using ::testing::HasSubstr;

v1::RobotCommand steps_command(double length_m, double turn_radius_m, double lateral_m) {
  v1::RobotCommand c;
  to_proto(control::StepCommand{length_m, turn_radius_m, lateral_m}, *c.mutable_steps()->add_steps());
  return c;
}

TEST(RobotConvert, BackAndSideStepsRoundTrip) {
  const v1::RobotCommand c = steps_command(-0.06, INFINITY, 0.08);
  EXPECT_EQ(validate(c), "");
  const control::StepCommand s = from_proto(c.steps().steps(0));
  EXPECT_EQ(s.length_m, -0.06);
  EXPECT_TRUE(std::isinf(s.turn_radius_m));
  EXPECT_EQ(s.lateral_m, 0.08);
}

TEST(RobotConvert, StepsOutOfRangeAreRefusedNamingTheField) {
  EXPECT_THAT(validate(steps_command(-0.3, INFINITY, 0.0)), HasSubstr("length_m: expected -0.2..0.5"));
  EXPECT_THAT(validate(steps_command(0.05, INFINITY, 0.25)), HasSubstr("lateral_m: expected -0.2..0.2"));
  EXPECT_THAT(validate(steps_command(0.05, INFINITY, NAN)), HasSubstr("lateral_m"));
}

TEST(RobotConvert, TheImuRoundTripsAndABadOneIsRefusedNamingTheField) {
  control::RobotState s;
  s.has_imu = true;
  s.down_B = Vec3(0.1, -0.2, -std::sqrt(1 - 0.05));
  s.gyro_B = Vec3(0.3, -0.4, 0.05);
  v1::RobotState m;
  to_proto(s, m);
  EXPECT_EQ(validate(m), "");
  const control::RobotState back = from_proto(m);
  EXPECT_TRUE(back.has_imu);
  EXPECT_EQ(back.down_B, s.down_B);
  EXPECT_EQ(back.gyro_B, s.gyro_B);
  control::RobotState none;  // a robot without an IMU sends none
  to_proto(none, m);
  EXPECT_FALSE(m.has_imu());
  EXPECT_FALSE(from_proto(m).has_imu);

  to_proto(s, m);
  m.mutable_imu()->mutable_down_b()->set_z(-2.0);
  EXPECT_THAT(validate(m), HasSubstr("imu.down_B: expected a unit vector"));
  to_proto(s, m);
  m.mutable_imu()->mutable_gyro_b_rad_s()->set_y(NAN);
  EXPECT_THAT(validate(m), HasSubstr("imu.gyro_B_rad_s"));
  to_proto(s, m);
  m.mutable_imu()->clear_down_b();
  EXPECT_THAT(validate(m), HasSubstr("imu.down_B"));
}

}  // namespace
}  // namespace vgrasp::proto

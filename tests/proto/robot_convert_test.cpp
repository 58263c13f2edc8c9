// The robot messages' walking steps (protocol 1.3): back and side steps survive the wire,
// out-of-range values are refused naming the field.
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

}  // namespace
}  // namespace vgrasp::proto

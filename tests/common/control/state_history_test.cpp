// Where the robot was at a past time: joint angles and the pelvis interpolated between
// the recorded states, the ends held, the window bounded.
#include "vgrasp/control/state_history.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace vgrasp::control {
namespace {

RobotState state(double t, double pan, double yaw, double x) {
  RobotState s;
  s.t_s = t;
  s.q_neck = Vec2(pan, -pan);
  s.X_WB.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  s.X_WB.translation() = Vec3(x, 0, 0.7);
  s.steps_done = static_cast<std::uint64_t>(t);
  return s;
}

TEST(RobotStateHistory, InterpolatesBetweenTheRecordedStatesAndHoldsTheEnds) {
  RobotStateHistory h(2.0);
  h.record(state(1.0, 0.0, 0.0, 0.0));
  h.record(state(1.1, 0.2, 0.4, 0.01));
  h.record(state(1.1, 9.0, 9.0, 9.0));  // not newer: ignored
  const RobotState m = h.at(1.075);
  EXPECT_NEAR(m.q_neck[0], 0.15, 1e-12);
  EXPECT_NEAR(m.q_neck[1], -0.15, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(m.X_WB.linear()).angle(), 0.3, 1e-9);
  EXPECT_NEAR(m.X_WB.translation().x(), 0.0075, 1e-12);
  EXPECT_EQ(m.t_s, 1.075);
  EXPECT_EQ(h.at(0.5).q_neck[0], 0.0) << "before the oldest: the oldest";
  EXPECT_EQ(h.at(5.0).q_neck[0], 0.2) << "after the newest: the newest";
}

TEST(RobotStateHistory, KeepsOnlyItsSpan) {
  RobotStateHistory h(1.0);
  for (int k = 0; k <= 300; ++k) h.record(state(0.01 * k, 0.01 * k, 0, 0));
  EXPECT_NEAR(h.at(0.0).t_s, 2.0, 0.011) << "the oldest kept is about 1 s before the newest";
}

}  // namespace
}  // namespace vgrasp::control

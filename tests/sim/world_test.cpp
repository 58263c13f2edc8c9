// The simulated world: geometry of the placement, the camera, and the judge's rules
// (grasp, collision, drop, the behaviour's verdicts), driven directly through the robot.
#include "vgrasp/sim/world.hpp"

#include <gtest/gtest.h>

#include "vgrasp/control/kinematics.hpp"

namespace vgrasp::sim {
namespace {

using control::deg2rad;

WorldConfig config_at(double distance, double bearing_deg = 0, double yaw_deg = 0) {
  WorldConfig c;
  c.placement = {distance, deg2rad(bearing_deg), deg2rad(yaw_deg)};
  return c;
}

/// Runs `seconds` of simulated time in steps of 10 ms.
void run(World& w, double seconds) {
  const int n = static_cast<int>(std::lround(seconds / 0.01));
  for (int i = 0; i < n; ++i) w.step(0.01);
}

/// Arm joints that put the gripper at X_BG (pelvis frame), from the analytic IK.
control::Vec6d arm_for(const World& w, const Pose& X_BG) {
  const auto ik = control::solve_arm_ik(w.description().right_arm, X_BG, control::Vec6d::Zero());
  EXPECT_TRUE(ik.status == control::IkStatus::kSolved) << "test placement must be reachable";
  return ik.q.head<6>();
}

TEST(World, PlacesTheBoxFacingTheRobotOnTheTable) {
  const WorldConfig c = config_at(1.5, 20.0);
  World w(control::suralp_description(), c);
  const Pose X_WO = w.X_WO();
  const Vec3 p_K = w.X_WK().translation();
  EXPECT_NEAR(std::hypot(p_K.x(), p_K.y()), 1.5, 1e-12);
  EXPECT_NEAR(std::atan2(p_K.y(), p_K.x()), deg2rad(20.0), 1e-12);
  EXPECT_NEAR(p_K.z(), c.table_height_m + 0.5 * c.box_height_m, 1e-12);
  // The marked face looks back at the start position, y_O up.
  EXPECT_GT(X_WO.linear().col(2).dot(-Vec3(p_K.x(), p_K.y(), 0.0).normalized()), 0.999999);
  EXPECT_NEAR(X_WO.linear().col(1).z(), 1.0, 1e-12);
  EXPECT_NEAR((X_WO.translation() - p_K).norm(), 0.5 * c.box_depth_m, 1e-12);
}

TEST(World, CameraSeesTheMarkerStraightAhead) {
  World w(control::suralp_description(), config_at(1.2));
  w.robot().command_neck(Vec2(0.0, deg2rad(-10.0)), Vec2::Zero());
  run(w, 1.0);
  ASSERT_TRUE(w.camera_due());
  const CameraImage img = w.render_camera();
  EXPECT_EQ(img.bgr.cols, 640);
  EXPECT_EQ(img.bgr.rows, 480);
  EXPECT_TRUE(img.marker_in_view);
  EXPECT_GT(img.X_CO.translation().z(), 1.0);
  EXPECT_FALSE(w.camera_due()) << "the next frame is 1/fps later";
  run(w, 1.0 / 30.0 + 0.01);
  EXPECT_TRUE(w.camera_due());
}

TEST(World, ReportedDoneWithoutTheBoxIsNotAGrasp) {
  World w(control::suralp_description(), config_at(1.0));
  run(w, 0.5);
  w.report_behaviour("DONE", "object grasped and lifted", true);
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kNeverReached) << w.outcome()->detail;
}

TEST(World, BehaviourVerdictsBecomeOutcomes) {
  for (const auto& [state, kind] : std::vector<std::pair<std::string, OutcomeKind>>{
           {"UNREACHABLE", OutcomeKind::kUnreachable}, {"LOST", OutcomeKind::kLostTarget}, {"FAILED", OutcomeKind::kFailed}}) {
    World w(control::suralp_description(), config_at(2.0));
    w.report_behaviour("APPROACH", "walking", false);
    EXPECT_FALSE(w.outcome());
    w.report_behaviour(state, "because", true);
    ASSERT_TRUE(w.outcome()) << state;
    EXPECT_EQ(w.outcome()->kind, kind) << state;
  }
}

TEST(World, TimeLimitEndsTheRun) {
  WorldConfig c = config_at(2.0);
  c.time_limit_s = 1.0;
  World w(control::suralp_description(), c);
  run(w, 1.05);
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kTimeout);
}

// The box 0.33 m ahead and 0.25 m to the right of the pelvis: the stand point of the
// control client's default configuration, where the right arm reaches it.
WorldConfig at_stand_point() {
  const Vec2 p(0.33, -0.25);
  return config_at(p.norm(), control::rad2deg(std::atan2(p.y(), p.x())),
                   -control::rad2deg(std::atan2(p.y(), p.x())));  // face towards -x of the robot
}

Pose grasp_pose_B(const World& w, double offset_along_approach_m) {
  const Pose X_BO = w.robot().read().X_WB.inverse() * w.X_WO();
  control::BoxDimensions box{w.config().box_width_m, w.config().box_height_m, w.config().box_depth_m};
  auto t = control::grasp_target_from_box(X_BO, box, control::GraspApproach::kFront);
  Pose X = t.X_BG;
  X.translation() -= offset_along_approach_m * X.linear().col(2);
  return X;
}

TEST(World, ClosingOnTheBoxAndLiftingIsAGrasp) {
  World w(control::suralp_description(), at_stand_point());
  w.robot().command_gripper(0.08);
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.08)));  // pre-grasp
  run(w, 4.0);
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.0)));
  run(w, 3.0);
  ASSERT_FALSE(w.outcome()) << w.outcome()->detail;
  w.robot().command_gripper(0.0);
  run(w, 2.0);
  EXPECT_TRUE(w.box_held());
  EXPECT_NEAR(w.robot().read().gripper_opening_m, w.config().box_width_m, 1e-3) << "the fingers stop on the box";
  Pose up = grasp_pose_B(w, 0.0);
  up.translation().z() += 0.06;
  w.robot().command_arm(arm_for(w, up));
  run(w, 3.0);
  EXPECT_GT(w.box_lift_m(), 0.05);
  w.report_behaviour("DONE", "object grasped and lifted", true);
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kGrasped) << w.outcome()->detail;
  EXPECT_LT(w.outcome()->grasp_error_m, 0.005);
}

TEST(World, GripperClosedBeforeTheBoxHitsIt) {
  World w(control::suralp_description(), at_stand_point());
  w.robot().command_gripper(0.0);  // closed fingers pushed into the box
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.08)));
  run(w, 4.0);
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.0)));
  run(w, 3.0);
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kCollision) << w.outcome()->detail;
}

TEST(World, OpeningAfterTheGraspIsADrop) {
  World w(control::suralp_description(), at_stand_point());
  w.robot().command_gripper(0.08);
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.08)));
  run(w, 4.0);
  w.robot().command_arm(arm_for(w, grasp_pose_B(w, 0.0)));
  run(w, 3.0);
  w.robot().command_gripper(0.0);
  run(w, 2.0);
  ASSERT_TRUE(w.box_held());
  w.robot().command_gripper(0.08);
  run(w, 1.0);
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kDropped);
}

TEST(World, WalkingIntoTheTableIsACollision) {
  World w(control::suralp_description(), config_at(0.6));
  std::vector<control::StepCommand> steps(8, control::StepCommand{0.1});
  w.robot().command_steps(steps);
  run(w, 40.0);  // eight steps of the walking generator, each from standing to standing
  ASSERT_TRUE(w.outcome());
  EXPECT_EQ(w.outcome()->kind, OutcomeKind::kCollision);
  EXPECT_NE(w.outcome()->detail.find("table"), std::string::npos) << w.outcome()->detail;
}

TEST(World, RejectsInvalidConfiguration) {
  WorldConfig c;
  c.marker_side_m = 0.2;  // larger than the box face
  EXPECT_THROW(World(control::suralp_description(), c), std::invalid_argument);
  c = WorldConfig{};
  c.camera_fps = 0;
  EXPECT_THROW(World(control::suralp_description(), c), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::sim

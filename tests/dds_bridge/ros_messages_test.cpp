// The protocol -> ROS 2 conversions of dds_bridge, without DDS: stamps, poses and their
// covariance, camera matrices, joint names, frames and the commands' validation.
#include "vgrasp/dds_bridge/ros_messages.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "vgrasp/proto/convert.hpp"

namespace vgrasp::dds_bridge {
namespace {

TEST(RosMessages, TimeSplitsIntoSecondsAndNanosecondsAndBack) {
  for (const std::int64_t t : {std::int64_t{0}, std::int64_t{1797729484844595135}, std::int64_t{-1}, std::int64_t{-1500000000}}) {
    const auto r = ros_time(t);
    EXPECT_LT(r.nanosec, 1000000000u);
    EXPECT_EQ(unix_ns(r), t);
  }
  EXPECT_EQ(ros_time(1500000000).sec, 1);
  EXPECT_EQ(ros_time(1500000000).nanosec, 500000000u);
  EXPECT_EQ(ros_time(-1500000000).sec, -2);  // ROS: nanosec is always the positive part
  EXPECT_EQ(ros_time(-1500000000).nanosec, 500000000u);
}

TEST(RosMessages, NamespacesAndFramesFollowRos2Names) {
  EXPECT_EQ(validate_namespace("suralp/head_camera"), "");
  EXPECT_EQ(validate_namespace("r2"), "");
  EXPECT_NE(validate_namespace(""), "");
  EXPECT_NE(validate_namespace("/suralp"), "");
  EXPECT_NE(validate_namespace("suralp/"), "");
  EXPECT_NE(validate_namespace("suralp//cam"), "");
  EXPECT_NE(validate_namespace("2robot"), "");
  EXPECT_NE(validate_namespace("sur-alp").find("'-'"), std::string::npos);
  EXPECT_EQ(dds_topic("suralp/head_camera", "marker_pose"), "rt/suralp/head_camera/marker_pose");
  EXPECT_EQ(camera_frame_id("suralp/head_camera"), "suralp/head_camera_optical_frame");
  EXPECT_EQ(robot_of("suralp/head_camera"), "suralp");
  EXPECT_EQ(Frames::of_robot("suralp").pelvis, "suralp/pelvis");
}

v1::MarkerObservation found_observation(const Pose& X_CO) {
  v1::MarkerObservation obs;
  obs.set_frame_sequence(17);
  obs.set_status(v1::FOUND);
  proto::to_proto(X_CO, *obs.mutable_x_co());
  for (int i = 0; i < 36; ++i) obs.add_pose_covariance(i % 7 == 0 ? 1e-6 * (1 + i) : 1e-9 * i);
  for (int k = 1; k <= 4; ++k) {
    auto* c = obs.add_corners();
    c->set_label(static_cast<std::uint32_t>(k));
    c->mutable_position()->set_u_px(100.0 + k);
    c->mutable_position()->set_v_px(200.0 + k);
  }
  obs.set_reprojection_rms_px(0.03);
  obs.set_marker_side_m(0.05);
  return obs;
}

TEST(RosMessages, FoundMarkerCarriesThePoseInXyzwOrderAndTheCovarianceRowMajor) {
  Pose X_CO = Pose::Identity();
  X_CO.linear() = Eigen::AngleAxisd(0.7, Vec3(0.2, -0.5, 0.8).normalized()).toRotationMatrix();
  X_CO.translation() = Vec3(0.1, -0.05, 1.2);
  const auto obs = found_observation(X_CO);
  RosMarker m;
  to_ros(obs, "suralp/head_camera_optical_frame", 1234567890123, 0.004, m);
  ASSERT_TRUE(m.has_pose);
  const Eigen::Quaterniond q(X_CO.rotation());
  const auto& o = m.pose.pose.orientation;
  // geometry_msgs/Quaternion is x, y, z, w: rebuild the rotation from it.
  const Eigen::Quaterniond back(o.w, o.x, o.y, o.z);
  EXPECT_LT((back.toRotationMatrix() - X_CO.rotation()).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(o.w, q.w());
  EXPECT_DOUBLE_EQ(m.pose.pose.position.z, 1.2);
  for (int i = 0; i < 36; ++i) EXPECT_DOUBLE_EQ(m.pose_cov.pose.covariance[i], obs.pose_covariance(i)) << i;
  EXPECT_STREQ(m.pose.header.frame_id, "suralp/head_camera_optical_frame");
  EXPECT_EQ(unix_ns(m.pose.header.stamp), 1234567890123);
  EXPECT_EQ(m.marker.status, kStatusFound);
  ASSERT_EQ(m.marker.corners._length, 4u);
  EXPECT_EQ(m.marker.corners._buffer[2].label, 3);
  EXPECT_DOUBLE_EQ(m.marker.corners._buffer[2].u_px, 103.0);
  EXPECT_DOUBLE_EQ(m.marker.bridge_latency_s, 0.004);
  EXPECT_EQ(m.marker.frame_sequence, 17u);
}

TEST(RosMessages, AmbiguousAndLostFramesNeverReachThePoseTopics) {
  auto ambiguous = found_observation(Pose(Eigen::Translation3d(0, 0, 1)));
  ambiguous.set_status(v1::AMBIGUOUS);
  RosMarker m;
  to_ros(ambiguous, "c", 0, 0, m);
  EXPECT_FALSE(m.has_pose);
  EXPECT_EQ(m.marker.status, kStatusAmbiguous);
  EXPECT_DOUBLE_EQ(m.marker.pose.pose.position.z, 1.0) << "the marker topic still shows the server's choice";
  v1::MarkerObservation lost;
  lost.set_status(v1::LOST);
  lost.set_lost_reason("no blob in range");
  to_ros(lost, "c", 0, 0, m);
  EXPECT_FALSE(m.has_pose);
  EXPECT_EQ(m.marker.status, kStatusLost);
  EXPECT_STREQ(m.marker.lost_reason, "no blob in range");
  EXPECT_EQ(m.marker.corners._length, 0u);
  EXPECT_DOUBLE_EQ(m.marker.pose.pose.orientation.w, 1.0) << "an identity, not a zero quaternion";
}

TEST(RosMessages, CameraInfoHasRosMatricesAndDistortionModel) {
  v1::CameraInfo info;
  info.set_width_px(640);
  info.set_height_px(480);
  info.set_fx_px(600);
  info.set_fy_px(610);
  info.set_cx_px(319.5);
  info.set_cy_px(239.5);
  for (double d : {-0.1, 0.05, 0.001, -0.002}) info.add_distortion(d);
  RosCameraInfo c;
  to_ros(info, "f", 5, c);
  EXPECT_EQ(c.distortion_model, "plumb_bob");
  ASSERT_EQ(c.msg.d._length, 5u) << "k3 = 0 added";
  EXPECT_DOUBLE_EQ(c.msg.d._buffer[3], -0.002);
  EXPECT_DOUBLE_EQ(c.msg.d._buffer[4], 0.0);
  const double K[9] = {600, 0, 319.5, 0, 610, 239.5, 0, 0, 1};
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(c.msg.k[i], K[i]) << i;
  const double P[12] = {600, 0, 319.5, 0, 0, 610, 239.5, 0, 0, 0, 1, 0};
  for (int i = 0; i < 12; ++i) EXPECT_DOUBLE_EQ(c.msg.p[i], P[i]) << i;
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(c.msg.r[i], i % 4 == 0 ? 1.0 : 0.0) << i;
  EXPECT_EQ(c.msg.width, 640u);
  for (double d : {0.0, 0.0, 0.0, 0.0}) info.add_distortion(d);
  to_ros(info, "f", 5, c);
  EXPECT_EQ(c.distortion_model, "rational_polynomial");
  EXPECT_EQ(c.msg.d._length, 8u);
}

v1::RobotState robot_state(double pan, double tilt) {
  v1::RobotState s;
  s.add_q_neck_rad(pan);
  s.add_q_neck_rad(tilt);
  s.add_qd_neck_rad_s(0);
  s.add_qd_neck_rad_s(0);
  for (int i = 0; i < 6; ++i) s.add_q_arm_rad(0.1 * i);
  s.set_gripper_opening_m(0.07);
  proto::to_proto(Pose(Eigen::Translation3d(1, 2, 0.67)), *s.mutable_x_wb());
  return s;
}

TEST(RosMessages, JointStateNamesTheDescriptionsJoints) {
  const auto d = control::suralp_description();
  RosJointState j;
  to_ros(robot_state(0.3, -0.1), d, 0, j);
  ASSERT_EQ(j.msg.name._length, 9u);
  EXPECT_STREQ(j.msg.name._buffer[0], "neck_pan");
  EXPECT_STREQ(j.msg.name._buffer[1], "neck_tilt");
  EXPECT_STREQ(j.msg.name._buffer[5], "r_elbow");
  EXPECT_DOUBLE_EQ(j.msg.position._buffer[0], 0.3);
  EXPECT_DOUBLE_EQ(j.msg.position._buffer[5], 0.3);
  EXPECT_DOUBLE_EQ(j.msg.position._buffer[8], 0.07);
}

TEST(RosMessages, TransformsChainOdomPelvisAndEachCameraOfTheRobot) {
  const auto d = control::suralp_description();
  RosTransforms tf;
  robot_transforms(robot_state(0.0, 0.0), d, "suralp", {"suralp/head_camera", "other/head_camera"}, 7, tf);
  ASSERT_EQ(tf.msg.transforms._length, 2u) << "odom->pelvis, pelvis->its own camera only";
  EXPECT_STREQ(tf.transforms[0].header.frame_id, "suralp/odom");
  EXPECT_STREQ(tf.transforms[0].child_frame_id, "suralp/pelvis");
  EXPECT_DOUBLE_EQ(tf.transforms[0].transform.translation.y, 2.0);
  EXPECT_STREQ(tf.transforms[1].header.frame_id, "suralp/pelvis");
  EXPECT_STREQ(tf.transforms[1].child_frame_id, "suralp/head_camera_optical_frame");
  // Panning the neck by 90 degrees turns the camera's position and its optical axis about
  // the pelvis's vertical axis by 90 degrees (the pan joint's axis passes through z_B).
  RosTransforms panned;
  robot_transforms(robot_state(M_PI / 2, 0.0), d, "suralp", {"suralp/head_camera"}, 7, panned);
  auto axis = [](const geometry_msgs_msg_dds__TransformStamped_& t) {
    const auto& r = t.transform.rotation;
    return Eigen::Quaterniond(r.w, r.x, r.y, r.z).toRotationMatrix().col(2).eval();  // optical axis z_C in B
  };
  const Vec3 z0 = axis(tf.transforms[1]), z1 = axis(panned.transforms[1]);
  EXPECT_GT(z0.x(), 0.8) << "looking forward (and down) at zero pan";
  EXPECT_LT((z1 - Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()) * z0).norm(), 1e-9) << "looking left after +90 degrees";
  const auto& p0 = tf.transforms[1].transform.translation;
  const auto& p1 = panned.transforms[1].transform.translation;
  EXPECT_NEAR(p0.z, p1.z, 1e-9);
  EXPECT_NEAR(std::hypot(p0.x, p0.y), std::hypot(p1.x, p1.y), 1e-9);
}

TEST(RosMessages, CommandsFromDdsAreValidatedWithTheFieldNamed) {
  vgrasp_msgs_msg_dds__SetTarget_ t{};
  std::string error;
  t.mode = 7;
  EXPECT_FALSE(from_ros(t, error));
  EXPECT_NE(error.find("mode"), std::string::npos) << error;
  t.mode = kSetTargetPick;
  t.u_px = std::nan("");
  EXPECT_FALSE(from_ros(t, error));
  EXPECT_NE(error.find("u_px"), std::string::npos) << error;
  t.u_px = 320;
  t.v_px = 240;
  t.request_id = 9;
  const auto pick = from_ros(t, error);
  ASSERT_TRUE(pick);
  EXPECT_EQ(pick->request_id(), 9u);
  EXPECT_DOUBLE_EQ(pick->pick().pixel().u_px(), 320);
  t.mode = kSetTargetHsv;
  t.hue_min = 170;
  t.hue_max = 10;
  t.sat_min = 100;
  t.sat_max = 300;  // above 255
  t.val_max = 255;
  EXPECT_FALSE(from_ros(t, error));
  EXPECT_NE(error.find("sat"), std::string::npos) << error;
  t.sat_max = 255;
  EXPECT_TRUE(from_ros(t, error)) << error;

  vgrasp_msgs_msg_dds__BehaviourCommand_ c{};
  c.action = 0;
  EXPECT_FALSE(from_ros(c, error));
  EXPECT_NE(error.find("action"), std::string::npos) << error;
  c.action = kActionHold;
  const auto hold = from_ros(c, error);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->action(), v1::ControlRequest::HOLD);
  EXPECT_EQ(hold->reason(), "from DDS");
}

}  // namespace
}  // namespace vgrasp::dds_bridge

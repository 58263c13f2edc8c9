#pragma once
// The project's protocol messages as ROS 2 messages (the C types idlc generates from
// dds_bridge/idl/), without any DDS entity: pure conversions, tested on their own.
// Each Ros* holder owns the strings and buffers its C struct points into, so that the
// struct stays valid for dds_write while the holder lives (do not copy a holder).
//
// Frames (the robot description's, prefixed by the robot's name so that many robots
// share one tf tree): <robot>/odom (W, the odometry frame), <robot>/pelvis (B),
// <robot>/<camera>_optical_frame (C: x right, y down, z forward).
// Times: ROS time, nanoseconds since the Unix epoch on this machine's clock; a stamp from
// another machine is moved onto it by the clock offset the session measured.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ros2_msgs.h"
#include "vgrasp_msgs.h"
#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/v1/vgrasp.pb.h"

namespace vgrasp::dds_bridge {

/// ROS 2 topic name for DDS: "rt/" + namespace + "/" + leaf (ROS 2's topic mapping).
std::string dds_topic(const std::string& ros_namespace, const std::string& leaf);
/// Empty when `ns` is a usable ROS 2 namespace without its leading slash: one or more
/// tokens of [A-Za-z0-9_] separated by '/', not starting with a digit; else why not.
std::string validate_namespace(const std::string& ns);

struct Frames {
  std::string odom, pelvis;
  static Frames of_robot(const std::string& robot) { return {robot + "/odom", robot + "/pelvis"}; }
};
/// "<robot>/<camera>_optical_frame" for the camera namespace "<robot>/<camera>".
std::string camera_frame_id(const std::string& camera_namespace);
/// The robot part of a camera namespace ("suralp" for "suralp/head_camera"); the whole
/// namespace when it has no '/'.
std::string robot_of(const std::string& camera_namespace);

builtin_interfaces_msg_dds__Time_ ros_time(std::int64_t unix_ns);
std::int64_t unix_ns(const builtin_interfaces_msg_dds__Time_& t);

/// A MarkerObservation's pose, covariance and the rest.
struct RosMarker {
  std::string frame_id, lost_reason;
  std::vector<vgrasp_msgs_msg_dds__MarkerCorner_> corners;
  vgrasp_msgs_msg_dds__MarkerObservation_ marker{};
  geometry_msgs_msg_dds__PoseStamped_ pose{};
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose_cov{};
  bool has_pose = false;  ///< FOUND: pose and pose_cov are meaningful
};
/// `obs` (validated) stamped with `stamp_ns` (its capture time on this clock).
void to_ros(const v1::MarkerObservation& obs, const std::string& frame_id, std::int64_t stamp_ns, double latency_s,
            RosMarker& out);

struct RosCameraInfo {
  std::string frame_id, distortion_model;
  std::vector<double> d;
  sensor_msgs_msg_dds__CameraInfo_ msg{};
};
/// ROS's plumb_bob (k1 k2 p1 p2 k3) for up to five coefficients, rational_polynomial for eight.
void to_ros(const v1::CameraInfo& info, const std::string& frame_id, std::int64_t stamp_ns, RosCameraInfo& out);

struct RosCompressedImage {
  std::string frame_id, format;
  std::string data;
  sensor_msgs_msg_dds__CompressedImage_ msg{};
};
/// "jpeg" as image_transport's compressed plugin names it ("jpeg" alone: no colour
/// conversion named, the encoder's BGR order as OpenCV writes JPEG).
void to_ros(const v1::CameraImage& image, const std::string& frame_id, std::int64_t stamp_ns, RosCompressedImage& out);

struct RosJointState {
  std::vector<std::string> names;
  std::vector<char*> name_ptrs;
  std::vector<double> position;
  sensor_msgs_msg_dds__JointState_ msg{};
};
/// Neck (2), right arm (6) and the gripper opening (metres, a prismatic joint), named as
/// in the robot description.
void to_ros(const v1::RobotState& state, const control::RobotDescription& description, std::int64_t stamp_ns,
            RosJointState& out);

struct RosTransforms {
  std::vector<std::string> strings;  ///< frame ids, two per transform
  std::vector<geometry_msgs_msg_dds__TransformStamped_> transforms;
  tf2_msgs_msg_dds__TFMessage_ msg{};
  void clear() { strings.clear(); transforms.clear(); }
  /// Appends X_parent_child; call finish() after the last.
  void add(const std::string& parent, const std::string& child, const Pose& X_parent_child, std::int64_t stamp_ns);
  void finish();
};
/// odom -> pelvis (X_WB) and, for each camera of the robot, pelvis -> camera optical
/// frame (the neck's forward kinematics at the state's neck angles).
void robot_transforms(const v1::RobotState& state, const control::RobotDescription& description,
                      const std::string& robot, const std::vector<std::string>& camera_namespaces, std::int64_t stamp_ns,
                      RosTransforms& out);

struct RosBehaviour {
  std::string frame_id, state, reason;
  std::vector<vgrasp_msgs_msg_dds__WalkStep_> steps;
  vgrasp_msgs_msg_dds__BehaviourState_ msg{};
};
void to_ros(const v1::ControlStatus& status, const std::string& robot, std::int64_t stamp_ns, RosBehaviour& out);

struct RosCommandResult {
  std::string frame_id, detail;
  vgrasp_msgs_msg_dds__CommandResult_ msg{};
};
void make_result(std::uint64_t request_id, bool ok, const std::string& detail, std::int64_t stamp_ns, RosCommandResult& out);

/// SetTarget_.mode values.
inline constexpr std::uint8_t kSetTargetPick = 1, kSetTargetHsv = 2;
/// BehaviourCommand_.action values (ControlRequest.Action).
inline constexpr std::uint8_t kActionHold = 1, kActionResume = 2, kActionAbort = 3;
/// MarkerObservation_.status values (MarkerStatus).
inline constexpr std::uint8_t kStatusFound = 1, kStatusLost = 2, kStatusAmbiguous = 3;

/// The protocol command for a DDS SetTarget, or the reason it is refused (mode, ranges).
std::optional<v1::SetTarget> from_ros(const vgrasp_msgs_msg_dds__SetTarget_& t, std::string& error);
std::optional<v1::ControlRequest> from_ros(const vgrasp_msgs_msg_dds__BehaviourCommand_& c, std::string& error);

}  // namespace vgrasp::dds_bridge

// Protocol messages to ROS 2 messages and back (see ros_messages.hpp).
#include "vgrasp/dds_bridge/ros_messages.hpp"

#include <cctype>
#include <cmath>

#include <Eigen/Geometry>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/proto/convert.hpp"

namespace vgrasp::dds_bridge {

namespace {

char* c_str(const std::string& s) { return const_cast<char*>(s.c_str()); }

void set_header(std_msgs_msg_dds__Header_& h, const std::string& frame_id, std::int64_t stamp_ns) {
  h.stamp = ros_time(stamp_ns);
  h.frame_id = c_str(frame_id);
}

void set_pose(const Pose& X, geometry_msgs_msg_dds__Pose_& out) {
  const Eigen::Quaterniond q(X.rotation());
  out.position = {X.translation().x(), X.translation().y(), X.translation().z()};
  out.orientation = {q.x(), q.y(), q.z(), q.w()};
}

}  // namespace

std::string dds_topic(const std::string& ros_namespace, const std::string& leaf) {
  return "rt/" + ros_namespace + "/" + leaf;
}

std::string validate_namespace(const std::string& ns) {
  if (ns.empty()) return "empty";
  if (ns.size() > 128) return "longer than 128 characters";
  std::size_t token_start = 0;
  for (std::size_t i = 0; i <= ns.size(); ++i) {
    if (i == ns.size() || ns[i] == '/') {
      if (i == token_start) return "an empty name between slashes (or a leading or trailing slash) in '" + ns + "'";
      if (std::isdigit(static_cast<unsigned char>(ns[token_start])))
        return "a name starting with a digit in '" + ns + "'";
      token_start = i + 1;
      continue;
    }
    const unsigned char c = static_cast<unsigned char>(ns[i]);
    if (!std::isalnum(c) && c != '_')
      return std::string("character '") + ns[i] + "' in '" + ns + "' (expected letters, digits, '_' and '/')";
  }
  return {};
}

std::string camera_frame_id(const std::string& camera_namespace) { return camera_namespace + "_optical_frame"; }

std::string robot_of(const std::string& camera_namespace) {
  const auto slash = camera_namespace.find('/');
  return slash == std::string::npos ? camera_namespace : camera_namespace.substr(0, slash);
}

builtin_interfaces_msg_dds__Time_ ros_time(std::int64_t unix_ns) {
  std::int64_t sec = unix_ns / 1000000000, nsec = unix_ns % 1000000000;
  if (nsec < 0) {
    nsec += 1000000000;
    --sec;
  }
  return {static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(nsec)};
}

std::int64_t unix_ns(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<std::int64_t>(t.sec) * 1000000000 + static_cast<std::int64_t>(t.nanosec);
}

void to_ros(const v1::MarkerObservation& obs, const std::string& frame_id, std::int64_t stamp_ns, double latency_s,
            RosMarker& out) {
  out.frame_id = frame_id;
  out.lost_reason = obs.lost_reason();
  out.corners.clear();
  for (const auto& c : obs.corners())
    out.corners.push_back({static_cast<std::uint8_t>(c.label()), c.position().u_px(), c.position().v_px()});
  auto& m = out.marker;
  m = {};
  set_header(m.header, out.frame_id, stamp_ns);
  m.frame_sequence = obs.frame_sequence();
  m.status = obs.status() == v1::FOUND ? kStatusFound : obs.status() == v1::AMBIGUOUS ? kStatusAmbiguous : kStatusLost;
  m.lost_reason = c_str(out.lost_reason);
  m.corners._length = m.corners._maximum = static_cast<std::uint32_t>(out.corners.size());
  m.corners._buffer = out.corners.data();
  m.corners._release = false;
  m.pose.pose.orientation.w = 1.0;
  m.pose_alternative.orientation.w = 1.0;
  const bool has_pose = obs.status() == v1::FOUND || obs.status() == v1::AMBIGUOUS;
  if (has_pose && obs.has_x_co()) {
    set_pose(proto::from_proto(obs.x_co()), m.pose.pose);
    // Both are row-major 6x6 over (x, y, z, rotation about the fixed x, y, z axes) in C.
    if (obs.pose_covariance_size() == 36)
      for (int i = 0; i < 36; ++i) m.pose.covariance[i] = obs.pose_covariance(i);
  }
  if (obs.has_x_co_alternative()) set_pose(proto::from_proto(obs.x_co_alternative()), m.pose_alternative);
  m.reprojection_rms_px = obs.reprojection_rms_px();
  m.alternative_rms_px = obs.alternative_rms_px();
  m.ambiguity_ratio = obs.ambiguity_ratio();
  m.marker_side_m = obs.marker_side_m();
  m.bridge_latency_s = latency_s;
  // The pose topics carry a pose only when it is the pose (FOUND): never the flip's twin.
  out.has_pose = obs.status() == v1::FOUND;
  set_header(out.pose.header, out.frame_id, stamp_ns);
  out.pose.pose = m.pose.pose;
  set_header(out.pose_cov.header, out.frame_id, stamp_ns);
  out.pose_cov.pose = m.pose;
}

void to_ros(const v1::CameraInfo& info, const std::string& frame_id, std::int64_t stamp_ns, RosCameraInfo& out) {
  out.frame_id = frame_id;
  out.d.assign(info.distortion().begin(), info.distortion().end());
  if (out.d.size() <= 5) {
    out.d.resize(5, 0.0);
    out.distortion_model = "plumb_bob";
  } else {
    out.d.resize(8, 0.0);
    out.distortion_model = "rational_polynomial";
  }
  auto& m = out.msg;
  m = {};
  set_header(m.header, out.frame_id, stamp_ns);
  m.height = info.height_px();
  m.width = info.width_px();
  m.distortion_model = c_str(out.distortion_model);
  m.d._length = m.d._maximum = static_cast<std::uint32_t>(out.d.size());
  m.d._buffer = out.d.data();
  m.d._release = false;
  const double K[9] = {info.fx_px(), info.skew_px(), info.cx_px(), 0, info.fy_px(), info.cy_px(), 0, 0, 1};
  for (int i = 0; i < 9; ++i) m.k[i] = K[i];
  for (int i = 0; i < 9; ++i) m.r[i] = (i % 4 == 0) ? 1.0 : 0.0;
  // A monocular camera: P = [K | 0] (ROS's convention for an unrectified single camera).
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m.p[r * 4 + c] = c < 3 ? K[r * 3 + c] : 0.0;
}

void to_ros(const v1::CameraImage& image, const std::string& frame_id, std::int64_t stamp_ns, RosCompressedImage& out) {
  out.frame_id = frame_id;
  out.format = image.format();
  out.data = image.data();
  auto& m = out.msg;
  m = {};
  set_header(m.header, out.frame_id, stamp_ns);
  m.format = c_str(out.format);
  m.data._length = m.data._maximum = static_cast<std::uint32_t>(out.data.size());
  m.data._buffer = reinterpret_cast<std::uint8_t*>(out.data.data());
  m.data._release = false;
}

void to_ros(const v1::RobotState& state, const control::RobotDescription& description, std::int64_t stamp_ns,
            RosJointState& out) {
  out.names.clear();
  out.position.clear();
  for (int i = 0; i < description.neck.size() && i < state.q_neck_rad_size(); ++i) {
    out.names.push_back(description.neck.joints[static_cast<std::size_t>(i)].name);
    out.position.push_back(state.q_neck_rad(i));
  }
  for (int i = 0; i < description.right_arm.size() && i < state.q_arm_rad_size(); ++i) {
    out.names.push_back(description.right_arm.joints[static_cast<std::size_t>(i)].name);
    out.position.push_back(state.q_arm_rad(i));
  }
  out.names.push_back(description.gripper.name.empty() ? std::string("r_gripper") : description.gripper.name);
  out.position.push_back(state.gripper_opening_m());
  out.name_ptrs.clear();
  for (const auto& n : out.names) out.name_ptrs.push_back(c_str(n));
  auto& m = out.msg;
  m = {};
  static const std::string kNoFrame;
  set_header(m.header, kNoFrame, stamp_ns);
  m.name._length = m.name._maximum = static_cast<std::uint32_t>(out.name_ptrs.size());
  m.name._buffer = out.name_ptrs.data();
  m.position._length = m.position._maximum = static_cast<std::uint32_t>(out.position.size());
  m.position._buffer = out.position.data();
}

void RosTransforms::add(const std::string& parent, const std::string& child, const Pose& X_parent_child,
                        std::int64_t stamp_ns) {
  strings.push_back(parent);  // pointed to by finish(), after the last reallocation
  strings.push_back(child);
  geometry_msgs_msg_dds__TransformStamped_ t{};
  t.header.stamp = ros_time(stamp_ns);
  const Eigen::Quaterniond q(X_parent_child.rotation());
  t.transform.translation = {X_parent_child.translation().x(), X_parent_child.translation().y(),
                             X_parent_child.translation().z()};
  t.transform.rotation = {q.x(), q.y(), q.z(), q.w()};
  transforms.push_back(t);
}

void RosTransforms::finish() {
  for (std::size_t i = 0; i < transforms.size(); ++i) {
    transforms[i].header.frame_id = c_str(strings[2 * i]);
    transforms[i].child_frame_id = c_str(strings[2 * i + 1]);
  }
  msg = {};
  msg.transforms._length = msg.transforms._maximum = static_cast<std::uint32_t>(transforms.size());
  msg.transforms._buffer = transforms.data();
}

void robot_transforms(const v1::RobotState& state, const control::RobotDescription& description,
                      const std::string& robot, const std::vector<std::string>& camera_namespaces, std::int64_t stamp_ns,
                      RosTransforms& out) {
  out.clear();
  const Frames frames = Frames::of_robot(robot);
  if (state.has_x_wb()) out.add(frames.odom, frames.pelvis, proto::from_proto(state.x_wb()), stamp_ns);
  if (state.q_neck_rad_size() == 2) {
    const Pose X_BC = control::camera_in_pelvis(description, state.q_neck_rad(0), state.q_neck_rad(1));
    for (const auto& ns : camera_namespaces)
      if (robot_of(ns) == robot) out.add(frames.pelvis, camera_frame_id(ns), X_BC, stamp_ns);
  }
  out.finish();
}

void to_ros(const v1::ControlStatus& status, const std::string& robot, std::int64_t stamp_ns, RosBehaviour& out) {
  out.frame_id = Frames::of_robot(robot).pelvis;
  out.state = status.state();
  out.reason = status.reason();
  out.steps.clear();
  for (const auto& s : status.planned_steps()) out.steps.push_back({s.length_m(), s.turn_radius_m(), s.lateral_m()});
  auto& m = out.msg;
  m = {};
  set_header(m.header, out.frame_id, stamp_ns);
  m.state = c_str(out.state);
  m.reason = c_str(out.reason);
  m.finished = status.final();
  m.robot_time_s = status.t_s();
  m.steps_done = status.robot().steps_done();
  m.steps_queued = status.robot().steps_queued();
  m.steps_commanded = status.steps_commanded();
  m.planned_steps._length = m.planned_steps._maximum = static_cast<std::uint32_t>(out.steps.size());
  m.planned_steps._buffer = out.steps.data();
  m.has_gaze_error = status.has_gaze_error();
  m.gaze_error_x = status.gaze_error_x();
  m.gaze_error_y = status.gaze_error_y();
}

void make_result(std::uint64_t request_id, bool ok, const std::string& detail, std::int64_t stamp_ns, RosCommandResult& out) {
  out.detail = detail;
  auto& m = out.msg;
  m = {};
  set_header(m.header, out.frame_id, stamp_ns);
  m.request_id = request_id;
  m.ok = ok;
  m.detail = c_str(out.detail);
}

std::optional<v1::SetTarget> from_ros(const vgrasp_msgs_msg_dds__SetTarget_& t, std::string& error) {
  v1::SetTarget out;
  out.set_request_id(t.request_id);
  if (t.mode == kSetTargetPick) {
    if (!std::isfinite(t.u_px) || !std::isfinite(t.v_px) || t.u_px < 0 || t.v_px < 0 || t.u_px > 1e5 || t.v_px > 1e5) {
      error = "SetTarget: u_px, v_px: expected a pixel in the image, got " + std::to_string(t.u_px) + ", " +
              std::to_string(t.v_px);
      return std::nullopt;
    }
    out.mutable_pick()->mutable_pixel()->set_u_px(t.u_px);
    out.mutable_pick()->mutable_pixel()->set_v_px(t.v_px);
    out.mutable_pick()->set_patch_radius_px(t.patch_radius_px);
  } else if (t.mode == kSetTargetHsv) {
    const std::uint32_t v[6] = {t.hue_min, t.hue_max, t.sat_min, t.sat_max, t.val_min, t.val_max};
    static const char* names[6] = {"hue_min", "hue_max", "sat_min", "sat_max", "val_min", "val_max"};
    for (int i = 0; i < 6; ++i)
      if (v[i] > 255) {
        error = std::string("SetTarget: ") + names[i] + ": expected 0..255 (hue 0..179), got " + std::to_string(v[i]);
        return std::nullopt;
      }
    proto::to_proto(vision::HsvRange{static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]),
                                     static_cast<int>(v[3]), static_cast<int>(v[4]), static_cast<int>(v[5])},
                    *out.mutable_hsv());
  } else {
    error = "SetTarget: mode: expected 1 (pick) or 2 (hsv), got " + std::to_string(t.mode);
    return std::nullopt;
  }
  if (const std::string p = proto::validate(out); !p.empty()) {
    error = "SetTarget: " + p;
    return std::nullopt;
  }
  return out;
}

std::optional<v1::ControlRequest> from_ros(const vgrasp_msgs_msg_dds__BehaviourCommand_& c, std::string& error) {
  if (c.action < kActionHold || c.action > kActionAbort) {
    error = "BehaviourCommand: action: expected 1 (hold), 2 (resume) or 3 (abort), got " + std::to_string(c.action);
    return std::nullopt;
  }
  v1::ControlRequest out;
  out.set_request_id(c.request_id);
  out.set_action(static_cast<v1::ControlRequest::Action>(c.action));
  const std::string reason = c.reason ? c.reason : "";
  if (reason.size() > 256) {
    error = "BehaviourCommand: reason: expected at most 256 characters, got " + std::to_string(reason.size());
    return std::nullopt;
  }
  out.set_reason(reason.empty() ? "from DDS" : reason);
  return out;
}

}  // namespace vgrasp::dds_bridge

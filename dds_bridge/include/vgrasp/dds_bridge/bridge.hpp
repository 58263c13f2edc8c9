#pragma once
// dds_bridge's core: protocol clients of vision servers, control clients and robots
// (robot_sim or a real robot's bridge) whose data it publishes as ROS 2 topics on a DDS
// domain, and the reverse path for commands.
//
// Per camera namespace NS = <robot>/<camera> (from one vision server):
//   rt/NS/marker            vgrasp_msgs/MarkerObservation  every frame (FOUND, AMBIGUOUS, LOST)
//   rt/NS/marker_pose       geometry_msgs/PoseStamped      X_CO, FOUND frames only
//   rt/NS/marker_pose_cov   geometry_msgs/PoseWithCovarianceStamped
//   rt/NS/camera_info       sensor_msgs/CameraInfo         reliable, transient local
//   rt/NS/image_raw/compressed  sensor_msgs/CompressedImage  JPEG, with --image-rate-hz only
//   rt/NS/set_target        vgrasp_msgs/SetTarget          subscribed: forwarded as SetTarget
//   rt/NS/command_result    vgrasp_msgs/CommandResult      the server's Ack or Error, or the refusal
// Per robot R (from a control client's observer port, or a robot's RobotState):
//   rt/R/behaviour          vgrasp_msgs/BehaviourState     (control client only)
//   rt/R/joint_states       sensor_msgs/JointState
//   rt/tf                   tf2_msgs/TFMessage             R/odom -> R/pelvis -> R/<camera>_optical_frame
//   rt/R/behaviour_command  vgrasp_msgs/BehaviourCommand   subscribed: forwarded as ControlRequest
//   rt/R/command_result     vgrasp_msgs/CommandResult
// QoS: the stream topics are best effort, keep last 1, with liveliness MANUAL_BY_TOPIC
// (asserted on every message from the source, so a subscriber sees the liveliness of
// exactly that source's topics lapse one lease after the source dies or is cut off) and
// an offered deadline; camera_info is latched; commands and results are reliable.
// Commands are taken only when the bridge has a token for the upstream (it connects as
// ROLE_OPERATOR then, ROLE_INSPECTOR otherwise) and, when a command token is set, the
// DDS message carries it; the upstream server decides the rest (its roles).
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/net/client.hpp"

namespace vgrasp::dds_bridge {

struct Upstream {
  std::string ros_namespace;  ///< <robot>/<camera> for a camera, <robot> for a control client or robot
  net::Endpoint endpoint;
};

/// "NS=HOST:PORT"; throws std::invalid_argument naming `flag` and what is wrong.
Upstream parse_upstream(const std::string& spec, const std::string& flag, bool camera);

struct BridgeOptions {
  std::vector<Upstream> cameras;   ///< vision servers
  std::vector<Upstream> controls;  ///< control clients' observer ports
  std::vector<Upstream> robots;    ///< robot_sim or a real robot's bridge (RobotState)
  int domain_id = 0;
  /// Cyclone DDS configuration (XML or a file URI); empty = CYCLONEDDS_URI / defaults.
  std::string dds_config;
  /// Template for every upstream connection (TLS, back-off); its server is replaced.
  net::ClientOptions client;
  std::string auth_token;     ///< for the upstreams; empty: read only (ROLE_INSPECTOR)
  std::string command_token;  ///< DDS commands must carry it (BehaviourCommand.auth_token); empty: not checked
  std::string name = "dds_bridge";
  std::chrono::milliseconds liveliness_lease{1000};
  std::chrono::milliseconds deadline{1000};
  std::chrono::milliseconds command_poll{20};
  /// > 0: ask each vision server for its images (ImageRequest) at this rate and publish
  /// them as sensor_msgs/CompressedImage; 0: no images.
  double image_rate_hz = 0;
  std::uint32_t image_max_width_px = 0;  ///< 0 = full size
  std::uint32_t image_quality = 0;       ///< 0 = the server's default
  control::RobotDescription description = control::suralp_description();
};

struct UpstreamStats {
  std::string ros_namespace, endpoint;
  bool connected = false;
  std::uint64_t connections = 0;
  std::uint64_t messages = 0;      ///< observations / statuses / states published
  std::uint64_t images = 0;        ///< camera images published
  std::uint64_t invalid = 0;       ///< failed validation: dropped
  std::uint64_t commands = 0;      ///< forwarded upstream
  std::uint64_t refused = 0;       ///< refused by the bridge (no token, wrong token, invalid)
};

class Bridge {
 public:
  /// Creates the DDS participant, topics, writers and readers; throws std::runtime_error
  /// naming the entity (or the namespace) that failed.
  Bridge(net::asio::io_context& io, BridgeOptions options);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  void start();
  void stop();
  std::vector<UpstreamStats> stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vgrasp::dds_bridge

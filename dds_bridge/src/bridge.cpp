// dds_bridge's core (see bridge.hpp).
#include "vgrasp/dds_bridge/bridge.hpp"

#include <cstdlib>
#include <deque>
#include <stdexcept>

#include "vgrasp/dds_bridge/dds.hpp"
#include "vgrasp/dds_bridge/ros_messages.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/net/auth.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/proto/robot_convert.hpp"

namespace vgrasp::dds_bridge {

Upstream parse_upstream(const std::string& spec, const std::string& flag, bool camera) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos)
    throw std::invalid_argument(flag + " " + spec + ": expected " + (camera ? "ROBOT/CAMERA" : "ROBOT") + "=HOST:PORT");
  Upstream u;
  u.ros_namespace = spec.substr(0, eq);
  if (const std::string p = validate_namespace(u.ros_namespace); !p.empty())
    throw std::invalid_argument(flag + " " + spec + ": namespace: " + p);
  const bool has_slash = u.ros_namespace.find('/') != std::string::npos;
  if (camera && !has_slash)
    throw std::invalid_argument(flag + " " + spec + ": expected the namespace ROBOT/CAMERA (e.g. suralp/head_camera), got '" +
                                u.ros_namespace + "'");
  if (!camera && has_slash)
    throw std::invalid_argument(flag + " " + spec + ": expected the robot's name without '/', got '" + u.ros_namespace + "'");
  u.endpoint = net::parse_endpoint(spec.substr(eq + 1), flag);
  return u;
}

namespace {

std::int64_t now_ns() { return net::wall_time_ns(); }

/// Bridge request ids to the DDS side's, bounded (the oldest forgotten first).
class PendingRequests {
 public:
  std::uint64_t add(std::uint64_t dds_id) {
    const std::uint64_t id = ++next_;
    order_.push_back(id);
    map_[id] = dds_id;
    while (order_.size() > 256) {
      map_.erase(order_.front());
      order_.pop_front();
    }
    return id;
  }
  std::optional<std::uint64_t> take(std::uint64_t id) {
    const auto it = map_.find(id);
    if (it == map_.end()) return std::nullopt;
    const std::uint64_t v = it->second;
    map_.erase(it);
    return v;
  }

 private:
  std::uint64_t next_ = 0;
  std::deque<std::uint64_t> order_;
  std::map<std::uint64_t, std::uint64_t> map_;
};

}  // namespace

struct Bridge::Impl {
  struct Link {
    Upstream up;
    enum class Kind { kCamera, kControl, kRobot } kind = Kind::kCamera;
    UpstreamStats stats;
    std::unique_ptr<net::ReconnectingClient> client;
    PendingRequests pending;
    // Camera.
    Entity w_marker, w_pose, w_pose_cov, w_info, w_image, r_set_target;
    RosMarker marker;
    RosCameraInfo info;
    RosCompressedImage image;
    // Robot / control.
    Entity w_behaviour, w_joints, r_command;
    RosBehaviour behaviour;
    RosJointState joints;
    RosTransforms tf;
    // Both.
    Entity w_result;
    RosCommandResult result;
  };

  net::asio::io_context& io;
  BridgeOptions options;
  Entity participant;
  std::map<std::string, Entity> topics;
  Entity w_tf;
  std::vector<std::unique_ptr<Link>> links;
  std::vector<std::string> camera_namespaces;
  net::asio::steady_timer poll_timer;
  bool stopped = false;

  Impl(net::asio::io_context& io_context, BridgeOptions o) : io(io_context), options(std::move(o)), poll_timer(io_context) {
    if (options.cameras.empty() && options.controls.empty() && options.robots.empty())
      throw std::invalid_argument("nothing to bridge: give at least one --camera, --control or --robot");
    participant = make_participant(options.domain_id, options.dds_config);
    for (const auto& c : options.cameras) camera_namespaces.push_back(c.ros_namespace);
    std::map<std::string, int> seen;
    auto unique = [&](const Upstream& u, const char* flag) {
      if (seen[u.ros_namespace]++ > 0)
        throw std::invalid_argument(std::string(flag) + ": namespace '" + u.ros_namespace + "' given twice");
    };
    for (const auto& u : options.cameras) {
      unique(u, "--camera");
      add_camera(u);
    }
    seen.clear();
    for (const auto& u : options.controls) {
      unique(u, "--control");
      add_robot(u, Link::Kind::kControl);
    }
    for (const auto& u : options.robots) {
      unique(u, "--robot/--control");
      add_robot(u, Link::Kind::kRobot);
    }
  }

  dds_entity_t topic(const dds_topic_descriptor_t* desc, const std::string& name) {
    auto it = topics.find(name);
    if (it == topics.end())
      it = topics.emplace(name, Entity(dds_create_topic(participant.get(), desc, name.c_str(), nullptr, nullptr),
                                       "topic " + name + " (" + desc->m_typename + ")"))
               .first;
    return it->second.get();
  }

  Entity writer(const dds_topic_descriptor_t* desc, const std::string& name, const QosProfile& p) {
    Qos q;
    fill_qos(p, q.get());
    return Entity(dds_create_writer(participant.get(), topic(desc, name), q.get(), nullptr), "writer of " + name);
  }
  Entity reader(const dds_topic_descriptor_t* desc, const std::string& name, const QosProfile& p) {
    Qos q;
    fill_qos(p, q.get());
    return Entity(dds_create_reader(participant.get(), topic(desc, name), q.get(), nullptr), "reader of " + name);
  }

  std::int64_t lease_ns() const { return std::chrono::nanoseconds(options.liveliness_lease).count(); }
  std::int64_t deadline_ns() const { return std::chrono::nanoseconds(options.deadline).count(); }

  v1::Hello hello(bool may_command) const {
    v1::Hello h = net::make_hello(may_command && !options.auth_token.empty() ? v1::ROLE_OPERATOR : v1::ROLE_INSPECTOR,
                                  options.name);
    if (!options.auth_token.empty()) h.set_auth_token(options.auth_token);
    return h;
  }

  void add_camera(const Upstream& u) {
    auto link = std::make_unique<Link>();
    Link& l = *link;
    l.up = u;
    l.kind = Link::Kind::kCamera;
    const std::string& ns = u.ros_namespace;
    const QosProfile stream = sensor_qos(lease_ns(), deadline_ns());
    l.w_marker = writer(&vgrasp_msgs_msg_dds__MarkerObservation__desc, dds_topic(ns, "marker"), stream);
    l.w_pose = writer(&geometry_msgs_msg_dds__PoseStamped__desc, dds_topic(ns, "marker_pose"), stream);
    l.w_pose_cov =
        writer(&geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, dds_topic(ns, "marker_pose_cov"), stream);
    l.w_info = writer(&sensor_msgs_msg_dds__CameraInfo__desc, dds_topic(ns, "camera_info"), latched_qos());
    if (options.image_rate_hz > 0)
      l.w_image = writer(&sensor_msgs_msg_dds__CompressedImage__desc, dds_topic(ns, "image_raw/compressed"),
                         sensor_qos(lease_ns(), 0));
    l.w_result = writer(&vgrasp_msgs_msg_dds__CommandResult__desc, dds_topic(ns, "command_result"), command_qos());
    l.r_set_target = reader(&vgrasp_msgs_msg_dds__SetTarget__desc, dds_topic(ns, "set_target"), command_qos());
    connect(l, hello(true));
    links.push_back(std::move(link));
  }

  void add_robot(const Upstream& u, Link::Kind kind) {
    auto link = std::make_unique<Link>();
    Link& l = *link;
    l.up = u;
    l.kind = kind;
    const std::string& ns = u.ros_namespace;
    QosProfile status = command_qos();
    status.liveliness_lease_ns = lease_ns();
    if (kind == Link::Kind::kControl) {
      l.w_behaviour = writer(&vgrasp_msgs_msg_dds__BehaviourState__desc, dds_topic(ns, "behaviour"), status);
      l.w_result = writer(&vgrasp_msgs_msg_dds__CommandResult__desc, dds_topic(ns, "command_result"), command_qos());
      l.r_command = reader(&vgrasp_msgs_msg_dds__BehaviourCommand__desc, dds_topic(ns, "behaviour_command"), command_qos());
    }
    l.w_joints = writer(&sensor_msgs_msg_dds__JointState__desc, dds_topic(ns, "joint_states"),
                        sensor_qos(lease_ns(), deadline_ns()));
    if (!w_tf) {
      QosProfile tf = command_qos();  // tf2's dynamic /tf: reliable, volatile, a deep queue
      tf.depth = 100;
      w_tf = writer(&tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", tf);
    }
    connect(l, hello(kind == Link::Kind::kControl));
    links.push_back(std::move(link));
  }

  void connect(Link& l, v1::Hello h) {
    l.stats.ros_namespace = l.up.ros_namespace;
    l.stats.endpoint = l.up.endpoint.to_string();
    net::ClientOptions co = options.client;
    co.server = l.up.endpoint;
    net::ReconnectingClient::Handlers handlers;
    handlers.on_connected = [this, &l](const net::Session::Ptr& s) {
      l.stats.connected = true;
      ++l.stats.connections;
      log::info("{}: connected to {}", l.up.ros_namespace, l.up.endpoint.to_string());
      if (l.kind == Link::Kind::kCamera && options.image_rate_hz > 0) {
        v1::Envelope e;
        auto* r = e.mutable_image_request();
        r->set_request_id(0);
        r->set_max_rate_hz(options.image_rate_hz);
        r->set_max_width_px(options.image_max_width_px);
        r->set_jpeg_quality(options.image_quality);
        s->send(e);
      }
    };
    handlers.on_disconnected = [&l](const std::string& why) {
      if (l.stats.connected) log::warn("{}: lost {}: {}", l.up.ros_namespace, l.up.endpoint.to_string(), why);
      l.stats.connected = false;
    };
    handlers.on_refused = [&l](const v1::Error& e) {
      log::error("{}: {} refused the bridge: {}", l.up.ros_namespace, l.up.endpoint.to_string(), e.message());
    };
    handlers.on_message = [this, &l](const net::Session::Ptr& s, const v1::Envelope& e, const std::string&) {
      on_message(l, s, e);
    };
    l.client = std::make_unique<net::ReconnectingClient>(io, co, std::move(h), std::move(handlers));
  }

  void assert_alive(Link& l) {
    for (const Entity* w : {&l.w_marker, &l.w_pose, &l.w_pose_cov, &l.w_image, &l.w_behaviour, &l.w_joints})
      if (*w) dds_assert_liveliness(w->get());
  }

  void on_message(Link& l, const net::Session::Ptr& s, const v1::Envelope& e) {
    // A time on the upstream's clock onto ours, by the offset the session measured; kept
    // as it is when the offset is within the estimate's own uncertainty (the same machine,
    // or clocks NTP holds closer than the round trip can tell): moving it then adds noise.
    const auto to_local = [&](std::int64_t peer_ns) {
      const auto c = s->clock();
      if (!c || std::llabs(c->peer_minus_local_ns) <= c->error_bound_ns()) return peer_ns;
      return c->to_local_ns(peer_ns);
    };
    switch (e.payload_case()) {
      case v1::Envelope::kHeartbeat:
        assert_alive(l);
        return;
      case v1::Envelope::kCameraInfo: {
        if (l.kind != Link::Kind::kCamera) return;
        if (const std::string p = proto::validate(e.camera_info()); !p.empty()) return invalid(l, "CameraInfo", p);
        to_ros(e.camera_info(), camera_frame_id(l.up.ros_namespace), now_ns(), l.info);
        dds_write(l.w_info.get(), &l.info.msg);
        return;
      }
      case v1::Envelope::kMarkerObservation: {
        if (l.kind != Link::Kind::kCamera) return;
        const auto& obs = e.marker_observation();
        if (const std::string p = proto::validate(obs); !p.empty()) return invalid(l, "MarkerObservation", p);
        const std::int64_t stamp = to_local(obs.capture_time_ns());
        to_ros(obs, camera_frame_id(l.up.ros_namespace), stamp, static_cast<double>(now_ns() - stamp) * 1e-9, l.marker);
        dds_write(l.w_marker.get(), &l.marker.marker);
        if (l.marker.has_pose) {
          dds_write(l.w_pose.get(), &l.marker.pose);
          dds_write(l.w_pose_cov.get(), &l.marker.pose_cov);
        } else {
          dds_assert_liveliness(l.w_pose.get());
          dds_assert_liveliness(l.w_pose_cov.get());
        }
        ++l.stats.messages;
        return;
      }
      case v1::Envelope::kCameraImage: {
        if (l.kind != Link::Kind::kCamera || !l.w_image) return;
        const auto& img = e.camera_image();
        if (img.format() != "jpeg" || img.data().empty() || img.capture_time_ns() <= 0)
          return invalid(l, "CameraImage", "expected a non-empty JPEG with its capture time");
        to_ros(img, camera_frame_id(l.up.ros_namespace), to_local(img.capture_time_ns()), l.image);
        dds_write(l.w_image.get(), &l.image.msg);
        ++l.stats.images;
        return;
      }
      case v1::Envelope::kControlStatus: {
        if (l.kind != Link::Kind::kControl) return;
        const auto& st = e.control_status();
        if (const std::string p = proto::validate(st); !p.empty()) return invalid(l, "ControlStatus", p);
        const std::int64_t stamp = to_local(st.time_ns() > 0 ? st.time_ns() : now_ns());
        to_ros(st, l.up.ros_namespace, stamp, l.behaviour);
        dds_write(l.w_behaviour.get(), &l.behaviour.msg);
        if (st.has_robot()) publish_robot(l, st.robot(), stamp);
        ++l.stats.messages;
        return;
      }
      case v1::Envelope::kRobotState: {
        if (l.kind != Link::Kind::kRobot) return;
        if (const std::string p = proto::validate(e.robot_state()); !p.empty()) return invalid(l, "RobotState", p);
        publish_robot(l, e.robot_state(), now_ns());
        ++l.stats.messages;
        return;
      }
      case v1::Envelope::kAck:
        if (const auto id = l.pending.take(e.ack().request_id())) result(l, *id, true, e.ack().detail());
        return;
      case v1::Envelope::kError:
        if (e.error().request_id() != 0) {
          if (const auto id = l.pending.take(e.error().request_id()))
            result(l, *id, false, v1::ErrorCode_Name(e.error().code()) + ": " + e.error().message());
        } else {
          log::warn("{}: {} reports: {}", l.up.ros_namespace, l.up.endpoint.to_string(), e.error().message());
        }
        return;
      default:
        return;  // SimOutcome, BehaviourReport and others: not bridged
    }
  }

  void publish_robot(Link& l, const v1::RobotState& rs, std::int64_t stamp) {
    to_ros(rs, options.description, stamp, l.joints);
    dds_write(l.w_joints.get(), &l.joints.msg);
    robot_transforms(rs, options.description, l.up.ros_namespace, camera_namespaces, stamp, l.tf);
    if (!l.tf.transforms.empty()) dds_write(w_tf.get(), &l.tf.msg);
  }

  void invalid(Link& l, const char* what, const std::string& problem) {
    if (l.stats.invalid++ == 0)
      log::warn("{}: {} from {} dropped (logged once, counted): {}", l.up.ros_namespace, what, l.up.endpoint.to_string(),
                problem);
  }

  void result(Link& l, std::uint64_t dds_id, bool ok, const std::string& detail) {
    make_result(dds_id, ok, detail, now_ns(), l.result);
    dds_write(l.w_result.get(), &l.result.msg);
  }

  /// Empty when a DDS command carrying `token` may be forwarded, else the refusal.
  std::string authorise(const char* token) const {
    if (options.auth_token.empty())
      return "refused: this dds_bridge has no --auth-token-file, so it is read only (it connects as inspector)";
    if (!options.command_token.empty() && !net::tokens_equal(token ? token : "", options.command_token))
      return "refused: auth_token does not match the bridge's --command-token-file";
    return {};
  }

  void refuse(Link& l, std::uint64_t dds_id, const std::string& why) {
    ++l.stats.refused;
    if (l.stats.refused == 1) log::warn("{}: a DDS command {} (logged once, counted)", l.up.ros_namespace, why);
    result(l, dds_id, false, why);
  }

  void forward(Link& l, std::uint64_t dds_id, v1::Envelope e) {
    const auto session = l.client->session();
    if (!session || !session->ready())
      return refuse(l, dds_id, "not connected to " + l.up.endpoint.to_string() + " (try again)");
    const std::uint64_t id = l.pending.add(dds_id);
    if (e.has_set_target()) e.mutable_set_target()->set_request_id(id);
    if (e.has_control_request()) e.mutable_control_request()->set_request_id(id);
    session->send(e);
    ++l.stats.commands;
  }

  template <class Sample, class Handle>
  void take_all(dds_entity_t reader, Handle handle) {
    constexpr int kMax = 16;
    void* samples[kMax] = {};
    dds_sample_info_t infos[kMax];
    for (;;) {
      const dds_return_t n = dds_take(reader, samples, infos, kMax, kMax);
      if (n <= 0) return;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[i].valid_data) handle(*static_cast<const Sample*>(samples[i]));
      dds_return_loan(reader, samples, n);
      if (n < kMax) return;
    }
  }

  void poll_commands() {
    for (auto& lp : links) {
      Link& l = *lp;
      if (l.r_set_target)
        take_all<vgrasp_msgs_msg_dds__SetTarget_>(l.r_set_target.get(), [&](const vgrasp_msgs_msg_dds__SetTarget_& t) {
          if (const std::string why = authorise(t.auth_token); !why.empty()) return refuse(l, t.request_id, why);
          std::string error;
          const auto cmd = from_ros(t, error);
          if (!cmd) return refuse(l, t.request_id, error);
          v1::Envelope e;
          *e.mutable_set_target() = *cmd;
          forward(l, t.request_id, std::move(e));
        });
      if (l.r_command)
        take_all<vgrasp_msgs_msg_dds__BehaviourCommand_>(
            l.r_command.get(), [&](const vgrasp_msgs_msg_dds__BehaviourCommand_& c) {
              if (const std::string why = authorise(c.auth_token); !why.empty()) return refuse(l, c.request_id, why);
              std::string error;
              const auto cmd = from_ros(c, error);
              if (!cmd) return refuse(l, c.request_id, error);
              v1::Envelope e;
              *e.mutable_control_request() = *cmd;
              forward(l, c.request_id, std::move(e));
            });
    }
  }

  void arm_poll() {
    poll_timer.expires_after(options.command_poll);
    poll_timer.async_wait([this](const boost::system::error_code& ec) {
      if (ec || stopped) return;
      poll_commands();
      arm_poll();
    });
  }
};

Bridge::Bridge(net::asio::io_context& io, BridgeOptions options) : impl_(std::make_unique<Impl>(io, std::move(options))) {}

Bridge::~Bridge() {
  if (impl_) stop();
}

void Bridge::start() {
  for (auto& l : impl_->links) l->client->start();
  impl_->arm_poll();
}

void Bridge::stop() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->poll_timer.cancel();
  for (auto& l : impl_->links) l->client->stop();
}

std::vector<UpstreamStats> Bridge::stats() const {
  std::vector<UpstreamStats> out;
  for (const auto& l : impl_->links) out.push_back(l->stats);
  return out;
}

}  // namespace vgrasp::dds_bridge

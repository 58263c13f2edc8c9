// dds_tool: a DDS-side peer of dds_bridge written against the ROS 2 IDL types only (what
// a ROS 2 node sees), for the demo, the tests and a user without ROS 2:
//   dds_tool echo --topic rt/suralp/head_camera/marker_pose [--topic ...] [--count N] [--duration S]
//       one JSON line per sample, and one per liveliness change of a topic's writers
//   dds_tool list [--duration S]        topics and DDS type names of the writers discovered
//   dds_tool set-target --ns ROBOT/CAMERA (--pick U,V | --hsv H,H,S,S,V,V) [--token-file F]
//   dds_tool command --robot ROBOT hold|resume|abort [--reason TEXT] [--token-file F]
//       publish the command and wait for its CommandResult (exit 0 ok, 1 refused, 3 no answer)
#include <chrono>
#include <csignal>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include <fstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "vgrasp/dds_bridge/dds.hpp"
#include "vgrasp/dds_bridge/ros_messages.hpp"
#include "vgrasp/io/token_file.hpp"
#include "vgrasp/net/session.hpp"

using namespace vgrasp;
using namespace vgrasp::dds_bridge;
using nlohmann::json;

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

std::int64_t now_ns() { return net::wall_time_ns(); }

json header(const std_msgs_msg_dds__Header_& h) {
  return {{"frame_id", h.frame_id ? h.frame_id : ""}, {"stamp_ns", unix_ns(h.stamp)},
          {"age_s", static_cast<double>(now_ns() - unix_ns(h.stamp)) * 1e-9}};
}
json pose(const geometry_msgs_msg_dds__Pose_& p) {
  return {{"position", {p.position.x, p.position.y, p.position.z}},
          {"orientation_xyzw", {p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w}}};
}

/// One subscribed topic: its reader and how a sample prints.
struct Subscription {
  std::string topic, type;
  Entity reader;
  std::function<json(const void*)> to_json;
  std::int32_t alive = -1, not_alive = -1;
};

template <class T>
Subscription subscribe(dds_entity_t participant, const dds_topic_descriptor_t* desc, const std::string& name,
                       const QosProfile& qos, std::function<json(const T&)> print, std::vector<Entity>& topics) {
  topics.emplace_back(dds_create_topic(participant, desc, name.c_str(), nullptr, nullptr), "topic " + name);
  Qos q;
  fill_qos(qos, q.get());
  Subscription s;
  s.topic = name;
  s.type = desc->m_typename;
  s.reader = Entity(dds_create_reader(participant, topics.back().get(), q.get(), nullptr), "reader of " + name);
  s.to_json = [print](const void* p) { return print(*static_cast<const T*>(p)); };
  return s;
}

Subscription subscribe_topic(dds_entity_t participant, const std::string& name, std::vector<Entity>& topics) {
  const auto slash = name.rfind('/');
  const std::string leaf = slash == std::string::npos ? name : name.substr(slash + 1);
  QosProfile stream;  // best effort: matches best-effort and reliable writers alike
  if (leaf == "marker_pose")
    return subscribe<geometry_msgs_msg_dds__PoseStamped_>(
        participant, &geometry_msgs_msg_dds__PoseStamped__desc, name, stream,
        [](const auto& m) { return json{{"header", header(m.header)}, {"pose", pose(m.pose)}}; }, topics);
  if (leaf == "marker_pose_cov")
    return subscribe<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(
        participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, name, stream,
        [](const auto& m) {
          return json{{"header", header(m.header)},
                      {"pose", pose(m.pose.pose)},
                      {"covariance", std::vector<double>(m.pose.covariance, m.pose.covariance + 36)}};
        },
        topics);
  if (leaf == "marker")
    return subscribe<vgrasp_msgs_msg_dds__MarkerObservation_>(
        participant, &vgrasp_msgs_msg_dds__MarkerObservation__desc, name, stream,
        [](const auto& m) {
          json corners = json::array();
          for (std::uint32_t i = 0; i < m.corners._length; ++i)
            corners.push_back({m.corners._buffer[i].label, m.corners._buffer[i].u_px, m.corners._buffer[i].v_px});
          return json{{"header", header(m.header)},     {"frame_sequence", m.frame_sequence},
                      {"status", m.status},             {"lost_reason", m.lost_reason ? m.lost_reason : ""},
                      {"corners", corners},             {"pose", pose(m.pose.pose)},
                      {"reprojection_rms_px", m.reprojection_rms_px}, {"bridge_latency_s", m.bridge_latency_s}};
        },
        topics);
  if (leaf == "camera_info") {
    QosProfile latched = latched_qos();
    return subscribe<sensor_msgs_msg_dds__CameraInfo_>(
        participant, &sensor_msgs_msg_dds__CameraInfo__desc, name, latched,
        [](const auto& m) {
          return json{{"header", header(m.header)},
                      {"width", m.width},
                      {"height", m.height},
                      {"distortion_model", m.distortion_model ? m.distortion_model : ""},
                      {"d", std::vector<double>(m.d._buffer, m.d._buffer + m.d._length)},
                      {"k", std::vector<double>(m.k, m.k + 9)}};
        },
        topics);
  }
  if (leaf == "behaviour")
    return subscribe<vgrasp_msgs_msg_dds__BehaviourState_>(
        participant, &vgrasp_msgs_msg_dds__BehaviourState__desc, name, stream,
        [](const auto& m) {
          return json{{"header", header(m.header)},  {"state", m.state ? m.state : ""},
                      {"reason", m.reason ? m.reason : ""}, {"finished", m.finished},
                      {"robot_time_s", m.robot_time_s}, {"steps_done", m.steps_done},
                      {"planned_steps", m.planned_steps._length}};
        },
        topics);
  if (leaf == "joint_states")
    return subscribe<sensor_msgs_msg_dds__JointState_>(
        participant, &sensor_msgs_msg_dds__JointState__desc, name, stream,
        [](const auto& m) {
          json names = json::array();
          for (std::uint32_t i = 0; i < m.name._length; ++i) names.push_back(m.name._buffer[i]);
          return json{{"header", header(m.header)},
                      {"name", names},
                      {"position", std::vector<double>(m.position._buffer, m.position._buffer + m.position._length)}};
        },
        topics);
  if (leaf == "tf")
    return subscribe<tf2_msgs_msg_dds__TFMessage_>(
        participant, &tf2_msgs_msg_dds__TFMessage__desc, name, stream,
        [](const auto& m) {
          json a = json::array();
          for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
            const auto& t = m.transforms._buffer[i];
            a.push_back({{"parent", t.header.frame_id ? t.header.frame_id : ""},
                         {"child", t.child_frame_id ? t.child_frame_id : ""},
                         {"translation", {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z}},
                         {"rotation_xyzw",
                          {t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w}}});
          }
          return json{{"transforms", a}};
        },
        topics);
  if (leaf == "compressed")
    return subscribe<sensor_msgs_msg_dds__CompressedImage_>(
        participant, &sensor_msgs_msg_dds__CompressedImage__desc, name, stream,
        [](const auto& m) {
          // The image itself is not printed: its size, and whether it starts like a JPEG.
          const bool jpeg = m.data._length > 3 && m.data._buffer[0] == 0xFF && m.data._buffer[1] == 0xD8;
          return json{{"header", header(m.header)}, {"format", m.format ? m.format : ""}, {"bytes", m.data._length},
                      {"jpeg_signature", jpeg}};
        },
        topics);
  if (leaf == "command_result")
    return subscribe<vgrasp_msgs_msg_dds__CommandResult_>(
        participant, &vgrasp_msgs_msg_dds__CommandResult__desc, name, command_qos(),
        [](const auto& m) { return json{{"request_id", m.request_id}, {"ok", m.ok}, {"detail", m.detail ? m.detail : ""}}; },
        topics);
  throw std::invalid_argument("--topic " + name +
                              ": expected a topic ending in marker, marker_pose, marker_pose_cov, camera_info, behaviour, "
                              "joint_states, tf, image_raw/compressed or command_result");
}

/// One line for a person: the topic, the frame, the position and the age of the stamp.
std::string brief(const json& j) {
  std::ostringstream out;
  out << j["topic"].get<std::string>();
  if (j.contains("header")) out << "  frame " << j["header"]["frame_id"].get<std::string>();
  if (j.contains("pose")) {
    const auto& p = j["pose"]["position"];
    out << fmt::format("  p = ({:+.3f}, {:+.3f}, {:+.3f}) m", p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  if (j.contains("state")) out << "  " << j["state"].get<std::string>();
  if (j.contains("header")) out << fmt::format("  age {:.1f} ms", j["header"]["age_s"].get<double>() * 1e3);
  return out.str();
}

int run_echo(int domain, const std::string& config, const std::vector<std::string>& names, int count, double duration_s,
             double every_s, bool brief_lines, const std::string& save) {
  std::ofstream saved;
  if (!save.empty()) {
    saved.open(save);
    if (!saved) throw std::runtime_error("--save: cannot write " + save);
  }
  Entity participant = make_participant(domain, config);
  std::vector<Entity> topics;
  std::vector<Subscription> subs;
  for (const auto& n : names) subs.push_back(subscribe_topic(participant.get(), n, topics));
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s > 0 ? duration_s : 1e9);
  int printed = 0;
  std::map<std::string, std::chrono::steady_clock::time_point> last_print;
  std::signal(SIGINT, on_signal);  // end the loop, so that --save is complete
  std::signal(SIGTERM, on_signal);
  while (!g_stop && std::chrono::steady_clock::now() < end && (count <= 0 || printed < count)) {
    bool any = false;
    for (auto& s : subs) {
      dds_liveliness_changed_status_t lc;
      if (dds_get_liveliness_changed_status(s.reader.get(), &lc) == DDS_RETCODE_OK &&
          (static_cast<std::int32_t>(lc.alive_count) != s.alive || static_cast<std::int32_t>(lc.not_alive_count) != s.not_alive)) {
        s.alive = static_cast<std::int32_t>(lc.alive_count);
        s.not_alive = static_cast<std::int32_t>(lc.not_alive_count);
        const json event{{"topic", s.topic}, {"event", "liveliness"}, {"alive", s.alive}, {"not_alive", s.not_alive},
                         {"time_ns", now_ns()}};
        if (saved) saved << event.dump() << '\n';
        if (brief_lines)
          std::cout << s.topic << "  writers alive " << s.alive << ", not alive " << s.not_alive << std::endl;
        else
          std::cout << event.dump() << std::endl;
      }
      void* samples[8] = {};
      dds_sample_info_t infos[8];
      const dds_return_t n = dds_take(s.reader.get(), samples, infos, 8, 8);
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        any = true;
        json j = s.to_json(samples[i]);
        j["topic"] = s.topic;
        j["type"] = s.type;
        j["receive_time_ns"] = now_ns();
        if (saved) saved << j.dump() << '\n';
        const auto now = std::chrono::steady_clock::now();
        auto& last = last_print[s.topic];
        if (every_s > 0 && now - last < std::chrono::duration<double>(every_s)) continue;
        last = now;
        std::cout << (brief_lines ? brief(j) : j.dump()) << std::endl;
        if (count > 0 && ++printed >= count) break;
      }
      if (n > 0) dds_return_loan(s.reader.get(), samples, n);
      if (count > 0 && printed >= count) break;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return count > 0 && printed < count ? 3 : 0;
}

int run_list(int domain, const std::string& config, double duration_s) {
  Entity participant = make_participant(domain, config);
  Entity reader(dds_create_reader(participant.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
                "reader of DCPSPublication");
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  std::set<std::pair<std::string, std::string>> seen;
  for (;;) {
    void* samples[32] = {};
    dds_sample_info_t infos[32];
    const dds_return_t n = dds_take(reader.get(), samples, infos, 32, 32);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i)
      if (infos[i].valid_data) {
        const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
        const std::string topic = e->topic_name ? e->topic_name : "";
        if (topic.rfind("DCPS", 0) != 0) seen.insert({topic, e->type_name ? e->type_name : ""});
      }
    dds_return_loan(reader.get(), samples, n);
  }
  for (const auto& [topic, type] : seen) std::cout << topic << " " << type << "\n";
  return 0;
}

/// Publishes `msg` on `request_topic` and waits for the result with its request id.
template <class T>
int run_command(int domain, const std::string& config, const dds_topic_descriptor_t* desc, const std::string& ns,
                const std::string& request_leaf, T& msg, double timeout_s) {
  Entity participant = make_participant(domain, config);
  const std::string req = dds_topic(ns, request_leaf), res = dds_topic(ns, "command_result");
  Entity t_req(dds_create_topic(participant.get(), desc, req.c_str(), nullptr, nullptr), "topic " + req);
  Entity t_res(dds_create_topic(participant.get(), &vgrasp_msgs_msg_dds__CommandResult__desc, res.c_str(), nullptr, nullptr),
               "topic " + res);
  Qos q;
  fill_qos(command_qos(), q.get());
  Entity writer(dds_create_writer(participant.get(), t_req.get(), q.get(), nullptr), "writer of " + req);
  Entity reader(dds_create_reader(participant.get(), t_res.get(), q.get(), nullptr), "reader of " + res);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  // Wait until the bridge's reader and writer have matched ours, so nothing is lost.
  for (;;) {
    dds_publication_matched_status_t pm;
    dds_subscription_matched_status_t sm;
    dds_get_publication_matched_status(writer.get(), &pm);
    dds_get_subscription_matched_status(reader.get(), &sm);
    if (pm.current_count > 0 && sm.current_count > 0) break;
    if (std::chrono::steady_clock::now() > end) {
      std::cerr << "dds_tool: no dds_bridge serves " << req << " on domain " << domain << " (waited " << timeout_s << " s)\n";
      return 3;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  check(dds_write(writer.get(), &msg), "write " + req);
  while (std::chrono::steady_clock::now() < end) {
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    const dds_return_t n = dds_take(reader.get(), samples, infos, 8, 8);
    std::optional<int> rc;
    for (dds_return_t i = 0; i < n; ++i) {
      const auto* r = static_cast<const vgrasp_msgs_msg_dds__CommandResult_*>(samples[i]);
      if (!infos[i].valid_data || r->request_id != msg.request_id) continue;
      std::cout << json{{"request_id", r->request_id}, {"ok", r->ok}, {"detail", r->detail ? r->detail : ""}}.dump()
                << std::endl;
      rc = r->ok ? 0 : 1;
    }
    if (n > 0) dds_return_loan(reader.get(), samples, n);
    if (rc) return *rc;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::cerr << "dds_tool: no CommandResult for request " << msg.request_id << " on " << res << " within " << timeout_s
            << " s\n";
  return 3;
}

std::vector<double> parse_numbers(const std::string& text, std::size_t n, const std::string& flag) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw std::invalid_argument(flag + " " + text + ": '" + item + "' is not a number");
    }
  }
  if (v.size() != n) throw std::invalid_argument(flag + " " + text + ": expected " + std::to_string(n) + " numbers");
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp dds_tool: read dds_bridge's ROS 2 topics and send it commands, without ROS 2"};
  app.require_subcommand(1);
  int domain = 0;
  std::string config;
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--dds-config", config, "Cyclone DDS configuration (XML text or file://PATH)");
  auto* echo = app.add_subcommand("echo", "print samples of topics as JSON lines");
  std::vector<std::string> topics;
  int count = 0;
  double duration_s = 0, list_s = 2.0, timeout_s = 10.0;
  echo->add_option("--topic", topics, "DDS topic, e.g. rt/suralp/head_camera/marker_pose (repeatable)")->required();
  echo->add_option("--count", count, "exit after this many samples (exit 3 if the duration ends first)");
  echo->add_option("--duration", duration_s, "exit after this many seconds");
  double every_s = 0;
  bool brief_lines = false;
  std::string save;
  echo->add_option("--every", every_s, "print at most one sample per topic per this many seconds (--save keeps all)");
  echo->add_flag("--brief", brief_lines, "one short line per sample instead of JSON");
  echo->add_option("--save", save, "write every sample (JSON lines) to this file");
  auto* list = app.add_subcommand("list", "topics and type names of the writers on the domain");
  list->add_option("--duration", list_s, "discovery time, seconds")->capture_default_str();
  auto* set_target = app.add_subcommand("set-target", "SetTarget through the bridge to a vision server");
  std::string ns, pick, hsv, token_file, robot, action, reason;
  set_target->add_option("--ns", ns, "the camera's namespace ROBOT/CAMERA")->required();
  auto* pick_opt = set_target->add_option("--pick", pick, "U,V: the operator's click");
  set_target->add_option("--hsv", hsv, "HMIN,HMAX,SMIN,SMAX,VMIN,VMAX")->excludes(pick_opt);
  set_target->add_option("--token-file", token_file, "token the bridge expects in auth_token (--command-token-file)");
  set_target->add_option("--timeout", timeout_s, "seconds to wait for the bridge and the result")->capture_default_str();
  auto* command = app.add_subcommand("command", "HOLD, RESUME or ABORT through the bridge to a control client");
  command->add_option("--robot", robot, "the robot's namespace")->required();
  command->add_option("action", action, "hold | resume | abort")->required()->check(CLI::IsMember({"hold", "resume", "abort"}));
  command->add_option("--reason", reason, "logged with the state change");
  command->add_option("--token-file", token_file, "token the bridge expects in auth_token (--command-token-file)");
  command->add_option("--timeout", timeout_s, "seconds to wait for the bridge and the result")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (echo->parsed()) return run_echo(domain, config, topics, count, duration_s, every_s, brief_lines, save);
    if (list->parsed()) return run_list(domain, config, list_s);
    const std::string token = token_file.empty() ? "" : io::load_token_file(token_file);
    const std::uint64_t request_id = static_cast<std::uint64_t>(now_ns());
    if (set_target->parsed()) {
      if (const std::string p = validate_namespace(ns); !p.empty()) throw std::invalid_argument("--ns: " + p);
      vgrasp_msgs_msg_dds__SetTarget_ t{};
      t.request_id = request_id;
      t.auth_token = const_cast<char*>(token.c_str());
      if (!pick.empty()) {
        const auto uv = parse_numbers(pick, 2, "--pick");
        t.mode = kSetTargetPick;
        t.u_px = uv[0];
        t.v_px = uv[1];
      } else if (!hsv.empty()) {
        const auto r = parse_numbers(hsv, 6, "--hsv");
        t.mode = kSetTargetHsv;
        t.hue_min = static_cast<std::uint32_t>(r[0]);
        t.hue_max = static_cast<std::uint32_t>(r[1]);
        t.sat_min = static_cast<std::uint32_t>(r[2]);
        t.sat_max = static_cast<std::uint32_t>(r[3]);
        t.val_min = static_cast<std::uint32_t>(r[4]);
        t.val_max = static_cast<std::uint32_t>(r[5]);
      } else {
        throw std::invalid_argument("set-target: give --pick U,V or --hsv HMIN,HMAX,SMIN,SMAX,VMIN,VMAX");
      }
      return run_command(domain, config, &vgrasp_msgs_msg_dds__SetTarget__desc, ns, "set_target", t, timeout_s);
    }
    if (const std::string p = validate_namespace(robot); !p.empty()) throw std::invalid_argument("--robot: " + p);
    vgrasp_msgs_msg_dds__BehaviourCommand_ c{};
    c.request_id = request_id;
    c.auth_token = const_cast<char*>(token.c_str());
    c.action = action == "hold" ? kActionHold : action == "resume" ? kActionResume : kActionAbort;
    c.reason = const_cast<char*>(reason.c_str());
    return run_command(domain, config, &vgrasp_msgs_msg_dds__BehaviourCommand__desc, robot, "behaviour_command", c,
                       timeout_s);
  } catch (const std::exception& e) {
    std::cerr << "dds_tool: error: " << e.what() << "\n";
    return 2;
  }
}

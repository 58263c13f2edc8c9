// dds_bridge: publishes vision servers', control clients' and robots' data as ROS 2
// topics on a DDS domain (Cyclone DDS), and forwards commands from DDS to them.
// See bridge.hpp for the topics and docs/dds.md for a ROS 2 user's view.
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "vgrasp/dds_bridge/bridge.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/io/token_file.hpp"
#include "vgrasp/net/security_cli.hpp"
#include "vgrasp/net/shutdown.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"vgrasp dds_bridge: the vision servers', control clients' and robots' data as ROS 2 topics (DDS)"};
  std::vector<std::string> cameras, controls, robots;
  std::string log_level = "info", log_file, description_file, command_token_file, dds_config;
  int lease_ms = 1500, deadline_ms = 1000, duration_s = 0;
  dds_bridge::BridgeOptions o;
  app.add_option("--camera", cameras, "a vision server: ROBOT/CAMERA=HOST:PORT (repeatable)");
  app.add_option("--control", controls, "a control client's observer port: ROBOT=HOST:PORT (repeatable)");
  app.add_option("--robot", robots, "a robot's state stream (robot_sim): ROBOT=HOST:PORT (repeatable)");
  app.add_option("--domain", o.domain_id, "DDS domain id (ROS_DOMAIN_ID)")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--dds-config", dds_config,
                 "Cyclone DDS configuration (XML text or file://PATH); default: CYCLONEDDS_URI, else Cyclone's defaults");
  net::ClientSecurityFlags security;
  net::add_client_security_flags(app, security, "", "every upstream");
  app.add_option("--command-token-file", command_token_file,
                 "DDS commands must carry this token in auth_token (default: commands need only the bridge's own "
                 "--auth-token-file)");
  app.add_option("--liveliness-ms", lease_ms, "liveliness lease of the stream topics (MANUAL_BY_TOPIC)")
      ->check(CLI::Range(100, 60000))
      ->capture_default_str();
  app.add_option("--deadline-ms", deadline_ms, "deadline offered on the stream topics")
      ->check(CLI::Range(10, 60000))
      ->capture_default_str();
  app.add_option("--image-rate-hz", o.image_rate_hz,
                 "also publish each camera's images (sensor_msgs/CompressedImage, JPEG) at this rate (0 = none)")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--image-max-width", o.image_max_width_px, "scale the images down to at most this width (0 = full size)");
  app.add_option("--image-quality", o.image_quality, "JPEG quality 1..100 (0 = the vision server's default)")
      ->check(CLI::Range(0, 100));
  app.add_option("--name", o.name, "name sent in Hello")->capture_default_str();
  app.add_option("--robot-description", description_file, "robot description YAML (joint names, the neck chain)");
  app.add_option("--duration", duration_s, "exit after this many seconds (0 = until SIGINT/SIGTERM)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  CLI11_PARSE(app, argc, argv);

  try {
    log::setup_logging("dds_bridge", log_level, log_file);
    for (const auto& c : cameras) o.cameras.push_back(dds_bridge::parse_upstream(c, "--camera", true));
    for (const auto& c : controls) o.controls.push_back(dds_bridge::parse_upstream(c, "--control", false));
    for (const auto& r : robots) o.robots.push_back(dds_bridge::parse_upstream(r, "--robot", false));
    v1::Hello h;
    net::apply_client_security(security, o.client, h);
    o.auth_token = h.auth_token();
    if (!command_token_file.empty()) {
      try {
        o.command_token = io::load_token_file(command_token_file);
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string("--command-token-file: ") + e.what());
      }
    }
    if (dds_config.rfind("file://", 0) != 0 && !dds_config.empty() && dds_config.find('<') == std::string::npos)
      throw std::runtime_error("--dds-config: expected XML text or file://PATH, got '" + dds_config + "'");
    o.dds_config = dds_config;
    o.liveliness_lease = std::chrono::milliseconds(lease_ms);
    o.deadline = std::chrono::milliseconds(deadline_ms);
    if (!description_file.empty()) o.description = io::load_robot_description(description_file);

    net::asio::io_context io;
    dds_bridge::Bridge bridge(io, o);
    log::info("dds_bridge on domain {}: {} camera(s), {} control client(s), {} robot(s); commands {}", o.domain_id,
              o.cameras.size(), o.controls.size(), o.robots.size(),
              o.auth_token.empty() ? "off (no --auth-token-file: read only)"
                                   : (o.command_token.empty() ? "on" : "on, with --command-token-file"));
    std::cout << "dds_bridge: ready" << std::endl;
    net::ShutdownTriggers triggers(io, duration_s, [&](const std::string& why) {
      for (const auto& s : bridge.stats())
        log::info("{} ({}): {} messages and {} images published, {} invalid dropped, {} commands forwarded, {} refused, "
                  "{} connections",
                  s.ros_namespace, s.endpoint, s.messages, s.images, s.invalid, s.commands, s.refused, s.connections);
      log::info("shutting down: {}", why);
      bridge.stop();
      io.stop();
    });
    bridge.start();
    io.run();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "dds_bridge: error: " << e.what() << "\n";
    return 2;
  }
}

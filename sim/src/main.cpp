// robot_sim: the simulated robot and head camera (sim/include/vgrasp/sim/world.hpp) served
// over TCP (sim_server.hpp). vision_server --source sim://HOST:PORT takes its frames,
// control_client --robot sim://HOST:PORT drives the robot; the judge decides the outcome.
// Exit code with --exit-on-outcome: 0 when the box was grasped, 1 for any other outcome,
// 2 on errors; otherwise 0 on SIGINT/SIGTERM.
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <nlohmann/json.hpp>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/net/security_cli.hpp"
#include "vgrasp/sim/camera_calibration.hpp"
#include "vgrasp/sim/mjcf.hpp"
#include "vgrasp/sim/sim_server.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"vgrasp robot_sim: simulated SURALP, head camera and judge, served over TCP (protocol vgrasp.v1)"};
  sim::WorldConfig world;
  sim::SimServerOptions o;
  o.server.port = 7460;
  std::string clock = "realtime", log_level = "info", log_file, event_log_file, report_dir, description_file;
  double bearing_deg = 0, yaw_deg = 0, head_osc_deg = 0;
  bool no_clutter = false, no_red_clutter = false, exit_on_outcome = false;
  double linger_s = 1.0;
  app.add_option("--bind", o.server.bind_address, "address to listen on")->capture_default_str();
  app.add_option("--port", o.server.port, "TCP port (0 = ephemeral; the chosen port is printed)")->capture_default_str();
  net::ServerSecurityFlags security;  // it commands a robot model that stands in for a real one
  net::add_server_security_flags(app, security, o.server);
  app.add_option("--clock", clock, "realtime (wall clock) | lockstep (advances only on the control client's SimAdvance)")
      ->check(CLI::IsMember({"realtime", "lockstep"}))
      ->capture_default_str();
  app.add_option("--distance", world.placement.distance_m, "box distance from the robot's start, m")->capture_default_str();
  app.add_option("--bearing-deg", bearing_deg, "box bearing from the start, degrees (positive left)")->capture_default_str();
  app.add_option("--yaw-deg", yaw_deg, "box turned about the vertical from facing the start, degrees")->capture_default_str();
  app.add_option("--seed", world.seed, "noise, clutter and lighting seed")->capture_default_str();
  app.add_option("--physics", world.physics,
                 "kinematic (the kinematic robot, a box attached when grasped) or mujoco (the robot under MuJoCo "
                 "physics: it walks, holds the box by friction and can fall; in progress, docs/simulator.md)")
      ->check(CLI::IsMember({"kinematic", "mujoco"}))
      ->capture_default_str();
  app.add_option("--camera-fps", world.camera_fps, "camera rate in simulator time")->capture_default_str();
  app.add_option("--table-height", world.table_height_m, "table top above the floor, m (the control client ignores a marker outside behaviour.target_*_height_m, 0.5-1.2 m by default)")->capture_default_str();
  app.add_option("--noise", world.noise_sigma, "image noise sigma, grey levels")->capture_default_str();
  app.add_option("--exposure", world.exposure_gain, "exposure gain")->capture_default_str();
  app.add_option("--head-oscillation-deg", head_osc_deg, "head roll amplitude while stepping (pitch half of it)")
      ->capture_default_str();
  app.add_option("--head-oscillation-hz", world.head_oscillation_hz, "head oscillation frequency")->capture_default_str();
  app.add_flag("!--arc-gait", world.lipm_gait,
               "move the pelvis along each step's arc on a smooth profile instead of the LIPM walking generator's CoM");
  app.add_flag("--no-clutter", no_clutter, "no objects on the table and wall");
  app.add_flag("--no-red-clutter", no_red_clutter, "no small red objects");
  app.add_option("--time-limit", world.time_limit_s, "simulator seconds before the outcome is TIMEOUT")->capture_default_str();
  app.add_option("--robot-description", description_file, "robot description YAML (default: built-in SURALP)");
  app.add_option("--event-log", event_log_file, "write every event (steps, contacts, connections, outcome) as JSON lines");
  app.add_option("--report", report_dir, "write outcome.json into this folder when the outcome is decided");
  app.add_flag("--exit-on-outcome", exit_on_outcome, "exit once the outcome is decided (after --linger)");
  app.add_option("--linger", linger_s, "seconds to keep serving after the outcome with --exit-on-outcome")->capture_default_str();
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  std::string calibration_views_dir;
  int calibration_views = sim::CalibrationViewsOptions{}.views;
  app.add_option("--write-calibration-views", calibration_views_dir,
                 "render chessboard views (9x6 inner corners, 25 mm) through the head camera into this folder for "
                 "`calibrate --dir`, then exit");
  app.add_option("--calibration-views", calibration_views, "how many views")->capture_default_str()->check(CLI::Range(3, 200));
  std::string mjcf_file;
  app.add_option("--write-mjcf", mjcf_file,
                 "write the physics model of the robot (from --robot-description) and this world's table and box as "
                 "MuJoCo MJCF to this file, then exit");
  CLI11_PARSE(app, argc, argv);

  if (!mjcf_file.empty()) {
    try {
      world.placement.bearing_rad = control::deg2rad(bearing_deg);
      world.placement.yaw_rad = control::deg2rad(yaw_deg);
      const control::RobotDescription description =
          description_file.empty() ? control::suralp_description() : io::load_robot_description(description_file);
      std::ofstream out(mjcf_file);
      out << sim::make_mjcf(description, sim::World::mjcf_world(world));
      if (!out) throw std::runtime_error("--write-mjcf " + mjcf_file + ": cannot be written");
      std::cout << "robot_sim: the physics model in " << mjcf_file << std::endl;
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "robot_sim: " << e.what() << "\n";
      return 1;
    }
  }

  if (!calibration_views_dir.empty()) {
    try {
      sim::CalibrationViewsOptions co;
      co.views = calibration_views;
      co.seed = world.seed;
      std::filesystem::create_directories(calibration_views_dir);
      const auto views = sim::render_calibration_views(world.camera, co);
      for (size_t k = 0; k < views.size(); ++k) {
        const auto path = std::filesystem::path(calibration_views_dir) / fmt::format("view_{:02}.png", k);
        if (!cv::imwrite(path.string(), views[k])) throw std::runtime_error(path.string() + ": cannot be written");
      }
      std::cout << "robot_sim: " << views.size() << " chessboard views through the head camera in " << calibration_views_dir
                << " (calibrate --dir " << calibration_views_dir << " --board 9x6 --square 0.025)" << std::endl;
      return 0;
    } catch (const std::exception& e) {
      std::cerr << "robot_sim: " << e.what() << "\n";
      return 1;
    }
  }

  try {
    log::setup_logging("robot_sim", log_level, log_file);
    net::apply_server_security(security, o.server);
    world.placement.bearing_rad = control::deg2rad(bearing_deg);
    world.placement.yaw_rad = control::deg2rad(yaw_deg);
    world.head_oscillation_rad = control::deg2rad(head_osc_deg);
    world.clutter = !no_clutter;
    world.red_clutter = !no_red_clutter;
    o.clock = clock == "lockstep" ? sim::ClockMode::kLockstep : sim::ClockMode::kRealTime;
    const control::RobotDescription description =
        description_file.empty() ? control::suralp_description() : io::load_robot_description(description_file);
    sim::World w(description, world);

    std::ofstream event_log;
    if (!event_log_file.empty()) {
      event_log.open(event_log_file);
      if (!event_log) throw std::runtime_error("--event-log: cannot write " + event_log_file);
    }
    if (!report_dir.empty()) std::filesystem::create_directories(report_dir);

    net::asio::io_context io;
    net::asio::steady_timer linger(io);
    net::asio::signal_set signals(io, SIGINT, SIGTERM);
    std::optional<sim::Outcome> outcome;
    std::unique_ptr<sim::SimServer> server;
    o.on_event = [&](const sim::WorldEvent& ev) {
      log::info("t={:.2f} s {}: {}", ev.t_s, ev.kind, ev.detail);
      if (event_log) {
        event_log << nlohmann::json{{"t", ev.t_s}, {"kind", ev.kind}, {"detail", ev.detail}}.dump() << "\n";
        event_log.flush();
      }
    };
    o.on_outcome = [&](const sim::Outcome& out) {
      outcome = out;
      std::cout << "robot_sim: outcome " << sim::to_string(out.kind) << " at t=" << out.t_s << " s after " << out.steps
                << " steps: " << out.detail << std::endl;
      if (!report_dir.empty()) {
        std::ofstream f(std::filesystem::path(report_dir) / "outcome.json");
        f << nlohmann::json{{"outcome", sim::to_string(out.kind)},
                            {"success", out.success()},
                            {"detail", out.detail},
                            {"t_s", out.t_s},
                            {"steps", out.steps},
                            {"grasp_error_m", out.grasp_error_m},
                            {"final_distance_m", out.final_distance_m},
                            {"odometry_error_m", out.odometry_error_m},  // -1 for the kinematic robot (exact)
                            {"odometry_yaw_error_rad", out.odometry_yaw_error_rad},
                            {"odometry_drift_per_step_m", out.odometry_drift_per_step_m},
                            {"odometry_yaw_drift_per_step_rad", out.odometry_yaw_drift_per_step_rad},
                            {"placement",
                             {{"distance_m", world.placement.distance_m},
                              {"bearing_deg", bearing_deg},
                              {"yaw_deg", yaw_deg},
                              {"seed", world.seed}}}}
                 .dump(2)
          << "\n";
      }
      if (exit_on_outcome) {
        linger.expires_after(std::chrono::milliseconds(static_cast<int>(linger_s * 1000)));
        linger.async_wait([&](const boost::system::error_code& ec) {
          if (ec) return;
          signals.cancel();
          server->stop();
          io.stop();
        });
      }
    };
    server = std::make_unique<sim::SimServer>(io, w, o);
    signals.async_wait([&](const boost::system::error_code& ec, int sig) {
      if (ec) return;
      log::info("shutting down ({}) at t={:.2f} s", sig == SIGINT ? "SIGINT" : "SIGTERM", w.time());
      linger.cancel();
      server->stop();
      io.stop();
    });
    server->start();
    std::cout << "robot_sim: listening on " << o.server.bind_address << ":" << server->port() << std::endl;
    io.run();
    const auto& st = server->stats();
    log::info("served {} frames, {} commands ({} invalid messages), {} lockstep advances; simulated {:.2f} s",
              st.frames_sent, st.commands, st.invalid_messages, st.advances, w.time());
    if (exit_on_outcome) return outcome && outcome->success() ? 0 : 1;
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "robot_sim: error: " << e.what() << "\n";
    return 2;
  }
}

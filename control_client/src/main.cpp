// control_client: consumes the vision server's marker stream and drives a RobotInterface
// with the reach-and-grasp behaviour (thesis Sec. 6.2) at a fixed tick rate.
// With no robot connected (--robot dry-run, the default and for now the only bridge) the
// commands go to a KinematicRobot through a DryRunRobot that prints each one ("dry-run: ...").
// Exit code: 0 when observations were received, 3 when none were, 2 on errors.
#include <csignal>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "vgrasp/control_client/behaviour.hpp"
#include "vgrasp/control_client/client_config.hpp"
#include "vgrasp/control_client/robot_interface.hpp"
#include "vgrasp/control_client/run_plots.hpp"
#include "vgrasp/control_client/vision_link.hpp"
#include "vgrasp/io/token_file.hpp"
#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/proto/convert.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"vgrasp control client: gaze, walking and grasping from the vision server's marker stream"};
  std::string server = "127.0.0.1:7450", log_level = "info", log_file, config_file, robot_kind = "dry-run", run_log_file,
              description_file, plots_dir;
  int watchdog_ms = 500;
  double duration_s = 0, print_every_s = 0.5;
  bool print_all = false;
  app.add_option("--server", server, "vision server HOST:PORT")->capture_default_str();
  std::string token_file;
  app.add_option("--auth-token-file", token_file, "shared token for a server that requires one (file, chmod 600)");
  app.add_option("--watchdog-ms", watchdog_ms, "no observation for this long -> target LOST")->capture_default_str();
  app.add_option("--duration", duration_s, "exit after this many seconds (0 = run until SIGINT/SIGTERM)");
  app.add_option("--print-every", print_every_s, "print one received observation per this many seconds")
      ->capture_default_str();
  app.add_flag("--print-all", print_all, "print every received observation");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  app.add_option("--config", config_file, "control client configuration (YAML; default: built-in defaults, "
                                          "the same as config/control_client.yaml)");
  app.add_option("--robot", robot_kind, "robot bridge: dry-run (kinematic model, prints the commands it would send)")
      ->check(CLI::IsMember({"dry-run"}))
      ->capture_default_str();
  app.add_option("--robot-description", description_file, "robot description YAML (default: built-in SURALP)");
  app.add_option("--run-log", run_log_file, "write every state change, decision and command as JSON lines here");
  app.add_option("--plots", plots_dir, "at the end write walking.png, gaze.png, pelvis_path.png into this folder");
  CLI11_PARSE(app, argc, argv);

  try {
    log::setup_logging("control_client", log_level, log_file);
    const control_client::ClientConfig config =
        config_file.empty() ? control_client::ClientConfig{} : control_client::load_client_config(config_file);
    config.validate(config_file.empty() ? "built-in configuration" : config_file);
    const control::RobotDescription description =
        description_file.empty() ? control::suralp_description() : io::load_robot_description(description_file);

    std::ofstream run_log_stream;
    if (!run_log_file.empty()) {
      run_log_stream.open(run_log_file);
      if (!run_log_stream) throw std::runtime_error("--run-log: cannot write " + run_log_file);
    }
    control_client::RunLog run_log(run_log_file.empty() ? nullptr : &run_log_stream);

    // --robot dry-run: the kinematic model stands in for the robot; every command is printed.
    control_client::KinematicRobotOptions kinematic_options;  // one body step = two swings of T, then tau
    kinematic_options.step_duration_s = 2.0 * config.walk.step_period_s;
    kinematic_options.step_pause_s = config.walk.double_support_s;
    control_client::KinematicRobot kinematic(description, kinematic_options);
    control_client::DryRunRobot robot(kinematic, [](const std::string& line) { std::cout << "dry-run: " << line << std::endl; });
    control_client::Behaviour behaviour(description, config, robot, &run_log);

    control_client::VisionLinkOptions o;
    o.client.server = net::parse_endpoint(server, "--server");
    if (!token_file.empty()) o.auth_token = io::load_token_file(token_file);
    o.watchdog = std::chrono::milliseconds(watchdog_ms);
    net::asio::io_context io;
    auto last_print = std::chrono::steady_clock::time_point{};
    control_client::VisionLink link(
        io, o,
        {[&](const v1::MarkerObservation& obs) {
           const auto now = std::chrono::steady_clock::now();
           if (print_all || now - last_print >= std::chrono::duration<double>(print_every_s)) {
             last_print = now;
             const double latency_ms = (net::wall_time_ns() - obs.capture_time_ns()) / 1e6;
             std::cout << proto::describe(obs) << "  latency " << std::fixed << std::setprecision(1) << latency_ms
                       << " ms" << std::endl;
           }
           if (obs.status() == v1::FOUND && obs.has_x_co())
             behaviour.on_observation({robot.read().t_s, proto::from_proto(obs.x_co()), obs.frame_sequence()});
         },
         {}, {}, {}});

    // Fixed-rate control tick (behaviour.tick_hz) on the io thread: no locking needed.
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / config.behaviour.tick_hz));
    const double dt = 1.0 / config.behaviour.tick_hz;
    net::asio::steady_timer tick_timer(io);
    auto next_tick = std::chrono::steady_clock::now() + period;
    std::function<void()> arm_tick = [&] {
      tick_timer.expires_at(next_tick);
      tick_timer.async_wait([&](const boost::system::error_code& ec) {
        if (ec) return;
        kinematic.step(dt);
        behaviour.tick(robot.read().t_s);
        next_tick += period;
        if (next_tick < std::chrono::steady_clock::now()) next_tick = std::chrono::steady_clock::now() + period;
        arm_tick();
      });
    };

    net::asio::signal_set signals(io, SIGINT, SIGTERM);
    net::asio::steady_timer stop_timer(io);
    auto shutdown = [&](const std::string& why) {
      const auto& s = link.stats();
      log::info("shutting down ({}): {} observations ({} found), {} invalid dropped, {} watchdog trips, {} connections",
                why, s.observations, s.found, s.invalid, s.watchdog_trips, s.connections);
      log::info("behaviour ended in {} ({}); {} steps commanded, {} robot commands, {} run-log lines",
                control_client::to_string(behaviour.state()), behaviour.reason(), behaviour.steps_commanded(),
                robot.commands(), run_log.lines());
      signals.cancel();
      stop_timer.cancel();
      tick_timer.cancel();
      link.stop();
      io.stop();
    };
    signals.async_wait([&](const boost::system::error_code& ec, int sig) {
      if (!ec) shutdown(sig == SIGINT ? "SIGINT" : "SIGTERM");
    });
    if (duration_s > 0) {
      stop_timer.expires_after(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(duration_s)));
      stop_timer.async_wait([&](const boost::system::error_code& ec) {
        if (!ec) shutdown("--duration reached");
      });
    }
    link.start();
    arm_tick();
    io.run();
    if (!plots_dir.empty())
      for (const auto& f : control_client::write_run_plots(plots_dir, behaviour.trace(), config, description,
                                                           behaviour.X_WO_estimate()))
        log::info("plot written: {}", f);
    return link.stats().observations > 0 ? 0 : 3;
  } catch (const std::exception& e) {
    std::cerr << "control_client: error: " << e.what() << "\n";
    return 2;
  }
}

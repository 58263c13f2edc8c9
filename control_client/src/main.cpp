// control_client: consumes the vision server's marker stream and drives a RobotInterface
// with the reach-and-grasp behaviour (thesis Sec. 6.2) at a fixed tick rate.
//   --robot dry-run          a KinematicRobot in this process; every command is printed.
//   --robot sim://HOST:PORT  robot_sim over TCP (sim_robot.hpp). With --lockstep the
//                            simulator's clock advances with this control loop: each tick
//                            waits for the RobotState and for the observation of the newest
//                            camera frame (at most --lockstep-wait-ms of wall time, so a dead
//                            vision server cannot stall the robot: the behaviour then sees
//                            the target go stale on the robot clock and stops walking).
// Exit code: dry-run: 0 when observations were received, 3 when none were; sim: 0 when the
// simulator judged the grasp successful, 4 for any other outcome (or none); 2 on errors.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <set>

#include <CLI/CLI.hpp>

#include "vgrasp/control/safety_filter.hpp"
#include "vgrasp/control_client/behaviour.hpp"
#include "vgrasp/control_client/client_config.hpp"
#include "vgrasp/control_client/observer_port.hpp"
#include "vgrasp/control_client/robot_interface.hpp"
#include "vgrasp/control_client/plot_data.hpp"
#include "vgrasp/control_client/sim_robot.hpp"
#include "vgrasp/control_client/vision_link.hpp"
#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/net/security_cli.hpp"
#include "vgrasp/proto/convert.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"vgrasp control client: gaze, walking and grasping from the vision server's marker stream"};
  std::string server = "127.0.0.1:7450", log_level = "info", log_file, config_file, robot_kind = "dry-run", run_log_file,
              description_file, plots_dir;
  int watchdog_ms = 500, lockstep_wait_ms = 1000, lockstep_reconnect_ms = 5000;
  double duration_s = 0, print_every_s = 0.5;
  bool print_all = false, lockstep = false, exit_when_done = false, status_line = false, quiet_observations = false;
  app.add_option("--server", server, "vision server HOST:PORT")->capture_default_str();
  net::ClientSecurityFlags security, robot_security;
  net::add_client_security_flags(app, security);
  net::add_client_security_flags(app, robot_security, "robot-", "--robot sim://");
  app.add_option("--watchdog-ms", watchdog_ms, "no observation for this long -> target LOST")->capture_default_str();
  int max_clock_lead_ms = 50;
  app.add_option("--max-clock-lead-ms", max_clock_lead_ms,
                 "drop observations captured more than this far in this machine's future (after the clock offset)")
      ->capture_default_str();
  app.add_option("--duration", duration_s, "exit after this many seconds (0 = run until SIGINT/SIGTERM)");
  app.add_option("--print-every", print_every_s, "print one received observation per this many seconds")
      ->capture_default_str();
  app.add_flag("--print-all", print_all, "print every received observation");
  app.add_flag("--quiet-observations", quiet_observations, "do not print observations");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  app.add_option("--config", config_file, "control client configuration (YAML; default: built-in defaults, "
                                          "the same as config/control_client.yaml)");
  app.add_option("--robot", robot_kind,
                 "robot bridge: dry-run (kinematic model, prints the commands it would send) | sim://HOST:PORT (robot_sim)")
      ->capture_default_str();
  app.add_flag("--lockstep", lockstep, "sim: the simulator runs with --clock lockstep; advance it from this loop");
  app.add_option("--lockstep-wait-ms", lockstep_wait_ms, "lockstep: longest wall-clock wait for a frame's observation")
      ->capture_default_str();
  app.add_option("--lockstep-reconnect-ms", lockstep_reconnect_ms,
                 "lockstep: while the vision server is unreachable, hold the simulated clock this long (wall) for it "
                 "to come back before the robot's time moves on without it")
      ->capture_default_str();
  app.add_flag("--exit-when-done", exit_when_done, "exit when the behaviour has ended (and, with sim, the outcome is known)");
  app.add_flag("--status-line", status_line, "print a live status line (state, time, steps, distance)");
  app.add_option("--robot-description", description_file, "robot description YAML (default: built-in SURALP)");
  app.add_option("--run-log", run_log_file, "write every state change, decision and command as JSON lines here");
  app.add_option("--plots", plots_dir,
                 "at the end write plot_data.json into this folder; scripts/plot-run FOLDER draws walking.png, gaze.png, "
                 "pelvis_path.png from it");
  // The observer port: status for the DDS bridge and the operator's tools, and their commands.
  int observe_port = -1;
  double observe_hz = 10.0;
  std::string robot_name = "robot";
  net::ServerOptions observe_options;
  net::ServerSecurityFlags observe_security;
  app.add_option("--observe-port", observe_port,
                 "serve the behaviour's status (ControlStatus) to observers on this port and take HOLD / RESUME / "
                 "ABORT from operators (0 = ephemeral, printed; default: no observer port)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--observe-bind", observe_options.bind_address, "address of the observer port (loopback by default)")
      ->capture_default_str();
  app.add_option("--observe-hz", observe_hz, "status messages per second to observers (besides one per state change)")
      ->check(CLI::Range(0.5, 100.0))
      ->capture_default_str();
  app.add_option("--robot-name", robot_name, "this robot's name in the status (observers file it under this namespace)")
      ->capture_default_str();
  net::add_server_security_flags(app, observe_security, observe_options, "observe-");
  CLI11_PARSE(app, argc, argv);

  try {
    log::setup_logging("control_client", log_level, log_file);
    const bool use_sim = robot_kind.rfind("sim://", 0) == 0;
    if (!use_sim && robot_kind != "dry-run")
      throw std::runtime_error("--robot: expected dry-run or sim://HOST:PORT, got '" + robot_kind + "'");
    if (lockstep && !use_sim) throw std::runtime_error("--lockstep needs --robot sim://HOST:PORT");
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
    net::asio::io_context io;

    // The robot: a kinematic model behind the dry-run printer, or the simulator over TCP.
    std::unique_ptr<control_client::KinematicRobot> kinematic;
    std::unique_ptr<control_client::DryRunRobot> dry_run;
    std::unique_ptr<control_client::SimRobot> sim;
    std::function<void()> try_tick;  // lockstep: set below
    bool awaiting_state = false;
    if (use_sim) {
      control_client::SimRobotOptions so;
      so.client.server = net::parse_endpoint(robot_kind.substr(6), "--robot sim://");
      {
        v1::Hello h;
        net::apply_client_security(robot_security, so.client, h);
        so.auth_token = h.auth_token();
      }
      sim = std::make_unique<control_client::SimRobot>(
          io, so,
          control_client::SimRobot::Handlers{[&](const control_client::RobotState&) {
                                               awaiting_state = false;
                                               if (try_tick) try_tick();
                                             },
                                             [&](const v1::SimOutcome& o) {
                                               std::cout << "\nsimulator outcome: " << v1::SimOutcomeKind_Name(o.kind())
                                                         << " at t=" << std::fixed << std::setprecision(2) << o.t_s()
                                                         << " s: " << o.detail() << std::endl;
                                             },
                                             [&](bool connected) {
                                               // The simulator greets its master with a RobotState:
                                               // the first tick waits for it.
                                               awaiting_state = connected;
                                             }});
    } else {
      control_client::KinematicRobotOptions kinematic_options;  // one body step = two swings of T, then tau
      kinematic_options.step_duration_s = 2.0 * config.walk.step_period_s;
      kinematic_options.step_pause_s = config.walk.double_support_s;
      kinematic = std::make_unique<control_client::KinematicRobot>(description, kinematic_options);
      dry_run = std::make_unique<control_client::DryRunRobot>(
          *kinematic, [](const std::string& line) { std::cout << "dry-run: " << line << std::endl; });
    }
    control_client::RobotInterface& robot_bridge =
        use_sim ? static_cast<control_client::RobotInterface&>(*sim) : static_cast<control_client::RobotInterface&>(*dry_run);
    // Everything the behaviour commands passes the safety layer first (issue 7).
    control::SafetyFilter safety(robot_bridge, description, config.safety);
    std::set<std::string> safety_kinds_logged;
    safety.on_event = [&](const std::string& kind, const std::string& detail) {
      if (safety_kinds_logged.insert(kind).second) log::warn("safety: {} (logged once per kind; counted)", detail);
      run_log.write(nlohmann::json{{"t", robot_bridge.read().t_s}, {"type", "safety"}, {"kind", kind}, {"detail", detail}});
    };
    control_client::RobotInterface& robot = safety;
    control_client::Behaviour behaviour(description, config, robot, &run_log);

    std::unique_ptr<control_client::ObserverPort> observers;
    if (observe_port >= 0) {
      observe_options.port = static_cast<std::uint16_t>(observe_port);
      net::apply_server_security(observe_security, observe_options);
      observers = std::make_unique<control_client::ObserverPort>(
          io, observe_options, "control_client " + robot_name,
          [&](const v1::ControlRequest& r) { return control_client::apply_control_request(behaviour, r); });
      observers->start();
      std::cout << "control_client: observer port " << observe_options.bind_address << ":" << observers->port()
                << std::endl;
    }
    control_client::WalkingTrace walking_trace;  // the robot's walking samples between two statuses
    auto publish_status = [&] {
      if (observers)
        observers->publish(control_client::make_control_status(behaviour, robot.read(), robot_name, &walking_trace));
    };

    // Progress: one line per state change, optionally a live status line.
    const bool tty = isatty(STDOUT_FILENO) != 0;
    control_client::BehaviourState reported = behaviour.state();
    bool reported_once = false;
    auto last_status = std::chrono::steady_clock::time_point{};
    auto report_progress = [&] {
      const auto rs = robot.read();
      if (!reported_once || behaviour.state() != reported) {
        reported = behaviour.state();
        reported_once = true;
        if (status_line && tty) std::cout << "\r\033[K";
        std::cout << "[t=" << std::fixed << std::setprecision(2) << std::setw(6) << rs.t_s << " s] state "
                  << control_client::to_string(reported) << (behaviour.reason().empty() ? "" : ": ") << behaviour.reason()
                  << std::endl;
        if (sim) sim->report_behaviour(control_client::to_string(reported), behaviour.reason(), behaviour.finished());
        publish_status();
      }
      if (status_line && std::chrono::steady_clock::now() - last_status > std::chrono::milliseconds(250)) {
        last_status = std::chrono::steady_clock::now();
        std::string est = "-";
        if (behaviour.X_WO_estimate()) {
          const Vec3 d = behaviour.X_WO_estimate()->translation() - rs.X_WB.translation();
          est = fmt::format("{:.2f} m", std::hypot(d.x(), d.y()));
        }
        const std::string line = fmt::format("t={:6.2f} s  {:<11}  steps {:3d}  pelvis ({:+.2f}, {:+.2f}) m  marker {}",
                                             rs.t_s, control_client::to_string(behaviour.state()), rs.steps_done,
                                             rs.X_WB.translation().x(), rs.X_WB.translation().y(), est);
        if (tty) std::cout << "\r\033[K" << line << std::flush;
        else std::cout << "status: " << line << "\n";
      }
    };

    // The vision link: observations feed the behaviour on the robot's clock. In lockstep
    // the robot's clock is the simulator's, and the frame's simulator time is its capture
    // time on it; otherwise the robot's time now minus the observation's age, judged on
    // this machine's clock (the link maps the server's capture time onto it).
    double last_obs_source_time = -1.0;
    control_client::VisionLinkOptions o;
    o.client.server = net::parse_endpoint(server, "--server");
    {
      v1::Hello h;
      net::apply_client_security(security, o.client, h);
      o.auth_token = h.auth_token();
    }
    o.watchdog = std::chrono::milliseconds(watchdog_ms);
    o.max_clock_lead = std::chrono::milliseconds(max_clock_lead_ms);
    auto last_print = std::chrono::steady_clock::time_point{};
    control_client::VisionLink link(
        io, o,
        {[&](const v1::MarkerObservation& obs, const control_client::ObservationTiming& timing) {
           const auto now = std::chrono::steady_clock::now();
           if (!quiet_observations &&
               (print_all || now - last_print >= std::chrono::duration<double>(print_every_s))) {
             last_print = now;
             if (status_line && tty) std::cout << "\r\033[K";
             std::cout << proto::describe(obs) << "  latency " << std::fixed << std::setprecision(1)
                       << timing.age_s * 1e3 << " ms" << std::endl;
           }
           last_obs_source_time = std::max(last_obs_source_time, obs.source_time_s());
           if (control_client::usable_for_control(obs)) {
             const double t = control_client::capture_robot_time(obs, timing, robot.read().t_s, lockstep);
             const auto& cam = link.camera_info();
             control_client::observe(behaviour, safety, description, control_client::to_observation(obs, t),
                                     proto::observation_sigma(obs, cam ? cam->fx_px() : 0.0, cam ? cam->fy_px() : 0.0));
           }
           if (try_tick) try_tick();
         },
         {}, {}, {}});

    net::asio::signal_set signals(io, SIGINT, SIGTERM);
    net::asio::steady_timer stop_timer(io), tick_timer(io), lockstep_timer(io), hold_timer(io), done_timer(io),
        status_timer(io);
    bool stopping = false;
    auto shutdown = [&](const std::string& why) {
      if (stopping) return;
      stopping = true;
      if (status_line && tty) std::cout << "\n";
      const auto& s = link.stats();
      log::info("shutting down ({}): {} observations ({} found, {} ambiguous), {} invalid dropped, {} future-dated, {} "
                "with times going backwards, {} watchdog trips, {} connections",
                why, s.observations, s.found, s.ambiguous, s.invalid, s.future_dated, s.time_backwards, s.watchdog_trips, s.connections);
      if (const auto c = link.clock())
        log::info("clock: the vision server's clock is {:+.3f} ms from ours (round trip {:.3f} ms, {} samples)",
                  c->peer_minus_local_ns * 1e-6, c->round_trip_ns * 1e-6, c->samples);
      const auto& sc = safety.counters();
      log::info("safety: {} non-finite commands dropped, {} clamped, {} step commands refused, {} stops, {} gripper "
                "closes refused, {} arm motions held on a stale pose, {} observations ahead of the robot's clock, {} "
                "going backwards, {} apparent object motions, {} falls detected ({} commands refused after the safe stop)",
                sc.rejected_non_finite, sc.clamped, sc.steps_refused, sc.stops, sc.gripper_close_refused, sc.arm_holds,
                sc.observations_future, sc.observations_backwards, sc.object_motion, sc.falls, sc.refused_after_fault);
      log::info("behaviour ended in {} ({}); {} steps commanded, {} run-log lines",
                control_client::to_string(behaviour.state()), behaviour.reason(), behaviour.steps_commanded(),
                run_log.lines());
      signals.cancel();
      stop_timer.cancel();
      tick_timer.cancel();
      lockstep_timer.cancel();
      hold_timer.cancel();
      done_timer.cancel();
      status_timer.cancel();
      if (observers) {
        publish_status();
        observers->stop();
      }
      link.stop();
      if (sim) sim->stop();
      io.stop();
    };
    // --exit-when-done: the behaviour ended (and the simulator's verdict arrived, or 3 s passed).
    bool done_armed = false;
    auto check_done = [&] {
      if (!exit_when_done || !behaviour.finished() || stopping) return;
      if (!sim || sim->outcome()) return shutdown("behaviour ended");
      if (!done_armed) {
        done_armed = true;
        done_timer.expires_after(std::chrono::seconds(3));
        done_timer.async_wait([&](const boost::system::error_code& ec) {
          if (!ec) shutdown("behaviour ended (no verdict from the simulator)");
        });
      }
    };

    const double dt = 1.0 / config.behaviour.tick_hz;
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(dt));
    auto next_tick = std::chrono::steady_clock::now();
    std::function<void()> arm_tick;
    double last_tick_t = -1.0;
    bool wait_armed = false, wait_expired = false;  // lockstep: waiting for a frame's observation
    bool hold_armed = false;                          // lockstep: holding the clock for the vision server
    std::optional<std::chrono::steady_clock::time_point> link_down_since;
    if (lockstep) {
      // Tick when the state has arrived and the newest frame's observation too (or waited long enough).
      try_tick = [&] {
        if (stopping || awaiting_state || !sim->connected()) return;
        // The vision server is part of the simulated loop: while it is unreachable, hold the
        // simulated clock (up to --lockstep-reconnect-ms of wall time) so that a restart costs
        // the robot only the time a real outage of that length would.
        if (!link.connected()) {
          const auto now = std::chrono::steady_clock::now();
          if (!link_down_since) link_down_since = now;
          if (now - *link_down_since < std::chrono::milliseconds(lockstep_reconnect_ms)) {
            if (!hold_armed) {
              hold_armed = true;
              hold_timer.expires_after(std::chrono::milliseconds(20));
              hold_timer.async_wait([&](const boost::system::error_code& ec) {
                hold_armed = false;
                if (!ec) try_tick();
              });
            }
            return;
          }
        } else {
          link_down_since.reset();
        }
        if (sim->has_state() && link.connected() && sim->last_frame_time_s() > 0 &&
            sim->last_frame_time_s() > last_obs_source_time + 1e-9 &&
            !wait_expired) {
          if (!wait_armed) {
            wait_armed = true;
            lockstep_timer.expires_after(std::chrono::milliseconds(lockstep_wait_ms));
            lockstep_timer.async_wait([&](const boost::system::error_code& ec) {
              if (ec) return;
              log::debug("lockstep: no observation of the frame at t={:.3f} s within {} ms; ticking without it",
                         sim->last_frame_time_s(), lockstep_wait_ms);
              wait_expired = true;
              try_tick();
            });
          }
          return;
        }
        wait_armed = false;
        wait_expired = false;
        lockstep_timer.cancel();
        if (sim->has_state()) {
          safety.check(sim->read().t_s);
          if (observers) walking_trace.add(sim->read());
          behaviour.tick(sim->read().t_s);
          report_progress();
          check_done();
          if (stopping) return;
        }
        awaiting_state = sim->advance(dt);
      };
    } else {
      // Fixed-rate control tick (behaviour.tick_hz) on the io thread: no locking needed.
      next_tick = std::chrono::steady_clock::now() + period;
      arm_tick = [&] {
        tick_timer.expires_at(next_tick);
        tick_timer.async_wait([&](const boost::system::error_code& ec) {
          if (ec) return;
          if (kinematic) kinematic->step(dt);
          const double t = robot.read().t_s;
          if ((!sim || sim->has_state()) && t > last_tick_t) {  // the simulator's state moves on at its own rate
            last_tick_t = t;
            if (observers) walking_trace.add(robot.read());
            safety.check(t);
            behaviour.tick(t);
            report_progress();
            check_done();
          }
          next_tick += period;
          if (next_tick < std::chrono::steady_clock::now()) next_tick = std::chrono::steady_clock::now() + period;
          arm_tick();
        });
      };
      arm_tick();
    }

    signals.async_wait([&](const boost::system::error_code& ec, int sig) {
      if (!ec) shutdown(sig == SIGINT ? "SIGINT" : "SIGTERM");
    });
    if (duration_s > 0) {
      stop_timer.expires_after(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(duration_s)));
      stop_timer.async_wait([&](const boost::system::error_code& ec) {
        if (!ec) shutdown("--duration reached");
      });
    }
    std::function<void()> arm_status;
    const auto status_period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / observe_hz));
    arm_status = [&] {
      status_timer.expires_after(status_period);
      status_timer.async_wait([&](const boost::system::error_code& ec) {
        if (ec || stopping) return;
        publish_status();
        arm_status();
      });
    };
    if (observers) {
      publish_status();
      arm_status();
    }
    link.start();
    if (sim) sim->start();
    io.run();
    if (!plots_dir.empty())
      log::info("plot data written: {} (draw it with scripts/plot-run {})",
                control_client::write_plot_data(plots_dir, behaviour.trace(), config, description, behaviour.X_WO_estimate()),
                plots_dir);
    if (sim) return sim->outcome() && sim->outcome()->kind() == v1::OUTCOME_GRASPED ? 0 : 4;
    return link.stats().observations > 0 ? 0 : 3;
  } catch (const std::exception& e) {
    std::cerr << "control_client: error: " << e.what() << "\n";
    return 2;
  }
}

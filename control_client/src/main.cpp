// control_client: consumes the vision server's stream and (with the control
// issue's behaviour) drives a robot. For now it validates, watches and prints.
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "vgrasp/control_client/vision_link.hpp"
#include "vgrasp/proto/convert.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"vgrasp control client: gaze, walking and grasping from the vision server's marker stream"};
  std::string server = "127.0.0.1:7450", log_level = "info", log_file;
  int watchdog_ms = 500;
  double duration_s = 0, print_every_s = 0.5;
  bool print_all = false;
  app.add_option("--server", server, "vision server HOST:PORT")->capture_default_str();
  app.add_option("--watchdog-ms", watchdog_ms, "no observation for this long -> target LOST")->capture_default_str();
  app.add_option("--duration", duration_s, "exit after this many seconds (0 = run until SIGINT/SIGTERM)");
  app.add_option("--print-every", print_every_s, "print one received observation per this many seconds")
      ->capture_default_str();
  app.add_flag("--print-all", print_all, "print every received observation");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  CLI11_PARSE(app, argc, argv);

  try {
    log::setup_logging("control_client", log_level, log_file);
    control_client::VisionLinkOptions o;
    o.client.server = net::parse_endpoint(server, "--server");
    o.watchdog = std::chrono::milliseconds(watchdog_ms);
    net::asio::io_context io;
    auto last_print = std::chrono::steady_clock::time_point{};
    control_client::VisionLink link(io, o,
                                    {[&](const v1::MarkerObservation& obs) {
                                       const auto now = std::chrono::steady_clock::now();
                                       if (print_all || now - last_print >= std::chrono::duration<double>(print_every_s)) {
                                         last_print = now;
                                         const double latency_ms = (net::wall_time_ns() - obs.capture_time_ns()) / 1e6;
                                         std::cout << proto::describe(obs) << "  latency " << std::fixed
                                                   << std::setprecision(1) << latency_ms << " ms" << std::endl;
                                       }
                                     },
                                     {}, {}, {}});
    net::asio::signal_set signals(io, SIGINT, SIGTERM);
    net::asio::steady_timer stop_timer(io);
    auto shutdown = [&](const std::string& why) {
      const auto& s = link.stats();
      log::info("shutting down ({}): {} observations ({} found), {} invalid dropped, {} watchdog trips, {} connections",
                why, s.observations, s.found, s.invalid, s.watchdog_trips, s.connections);
      signals.cancel();
      stop_timer.cancel();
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
    io.run();
    return link.stats().observations > 0 ? 0 : 3;
  } catch (const std::exception& e) {
    std::cerr << "control_client: error: " << e.what() << "\n";
    return 2;
  }
}

// inspect: command-line inspection client for the vgrasp protocol.
//   echo         print each message as one line of JSON
//   hz           rates per message type and end-to-end latencies
//   record FILE  write the delimited stream to a file
//   play FILE    serve a recording as if it were a vision server
//   send-target  send SetTarget (--pick U,V or --hsv ...) and print the reply
//   model SCRIPT send a ModelRequest (operator script + its files), print the ModelResult
#include <algorithm>
#include <csignal>
#include <iomanip>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>

#include "vgrasp/inspect/player.hpp"
#include "vgrasp/inspect/recording.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/net/client.hpp"
#include "vgrasp/net/security_cli.hpp"
#include "vgrasp/proto/convert.hpp"

using namespace vgrasp;
namespace asio = net::asio;

namespace {

struct Common {
  std::string server = "127.0.0.1:7450";
  net::ClientSecurityFlags security;
  std::string log_level = "warn";
  double duration_s = 0;
  std::uint64_t count = 0;
  int connect_attempts = 20;
};

// Runs a client until the duration/count is reached, the server goes away, or a signal.
// `on_message` returns false to stop. A server that refuses us (wrong token, role not
// allowed, server full) ends the run with exit code 4 and its reason on stderr.
int run_client(const Common& c, v1::Role role, const std::string& name,
               std::function<bool(const net::Session::Ptr&, const v1::Envelope&, const std::string&)> on_message,
               std::function<void(const net::Session::Ptr&)> on_connected = {},
               std::function<void()> on_tick = {}) {
  asio::io_context io;
  net::ClientOptions o;
  o.server = net::parse_endpoint(c.server, "--server");
  o.max_connect_attempts = c.connect_attempts;
  o.give_up_when_refused = true;
  v1::Hello hello = net::make_hello(role, name);
  net::apply_client_security(c.security, o, hello);
  int rc = 0;
  bool finished = false, server_failed = false;
  bool handshake_done = false;
  std::unique_ptr<net::ReconnectingClient> client;
  asio::signal_set signals(io, SIGINT, SIGTERM, SIGPIPE);
  asio::steady_timer deadline(io), tick(io);
  auto finish = [&](int code) {
    if (finished) return;
    finished = true;
    rc = code;
    signals.cancel();
    deadline.cancel();
    tick.cancel();
    client->stop();
    io.stop();
  };
  client = std::make_unique<net::ReconnectingClient>(
      io, o, hello,
      net::ReconnectingClient::Handlers{
          [&](const net::Session::Ptr& s) {
            handshake_done = true;
            if (on_connected) on_connected(s);
          },
          [&](const net::Session::Ptr& s, const v1::Envelope& e, const std::string& body) {
            if (e.has_error() && e.error().fatal()) {  // the server is dropping us: not data
              server_failed = true;
              return;
            }
            if (!on_message(s, e, body)) finish(rc);
          },
          [&](const std::string& why) {
            std::cerr << "inspect: disconnected: " << why << "\n";
            // Never got as far as the server's Hello, or dropped with an error: exit 4.
            finish(handshake_done && !server_failed ? rc : 4);
          },
          [&](const std::string& why) {
            std::cerr << "inspect: " << why << "\n";
            finish(4);
          },
          [&](const v1::Error& e) {
            std::cerr << "inspect: refused by the server: " << v1::ErrorCode_Name(e.code()) << ": " << e.message()
                      << "\n";
            finish(4);
          }});
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) finish(rc);
  });
  if (c.duration_s > 0) {
    deadline.expires_after(std::chrono::milliseconds(static_cast<long long>(c.duration_s * 1000)));
    deadline.async_wait([&](const boost::system::error_code& ec) {
      if (!ec) finish(rc);
    });
  }
  std::function<void()> arm_tick;
  arm_tick = [&] {
    tick.expires_after(std::chrono::seconds(1));
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      on_tick();
      arm_tick();
    });
  };
  if (on_tick) arm_tick();
  client->start();
  io.run();
  return rc;
}

struct LatencyStats {
  std::vector<double> ms;
  void add(double v) { ms.push_back(v); }
  std::string summary() {
    if (ms.empty()) return "n/a";
    std::sort(ms.begin(), ms.end());
    auto q = [&](double p) { return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * (ms.size() - 1) + 0.5))]; };
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << "min " << ms.front() << "  median " << q(0.5) << "  p99 " << q(0.99)
      << " ms (n=" << ms.size() << ")";
    return s.str();
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp inspect: look at, record and replay the vision server's stream"};
  app.require_subcommand(1);
  Common c;
  app.add_option("--server", c.server, "server HOST:PORT")->capture_default_str();
  app.add_option("--log-level", c.log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  net::add_client_security_flags(app, c.security);

  auto* echo = app.add_subcommand("echo", "print each message as one line of JSON");
  std::vector<std::string> types;
  echo->add_option("--type", types, "only these message types (e.g. marker_observation, camera_info, heartbeat)");
  echo->add_option("--count", c.count, "exit after N printed messages");
  echo->add_option("--duration", c.duration_s, "exit after S seconds");

  auto* hz = app.add_subcommand("hz", "message rates per type and end-to-end latencies");
  hz->add_option("--duration", c.duration_s, "measure for S seconds, then print the summary (0 = until Ctrl-C)");
  bool quiet = false;
  hz->add_flag("--quiet", quiet, "only the final summary");

  auto* record = app.add_subcommand("record", "write the delimited stream to a file");
  std::string file;
  record->add_option("FILE", file, "output file")->required();
  record->add_option("--count", c.count, "stop after N messages");
  record->add_option("--duration", c.duration_s, "stop after S seconds");
  bool record_camera = false;
  record->add_flag("--camera", record_camera,
                   "connect as a camera consumer (robot_sim's camera: CameraInfo and SimCameraFrame), for `detect`");

  auto* play = app.add_subcommand("play", "serve a recording as if it were a vision server");
  inspect::PlayerOptions po;
  po.server.port = 7450;
  play->add_option("FILE", file, "recording")->required()->check(CLI::ExistingFile);
  play->add_option("--bind", po.server.bind_address, "address to listen on")->capture_default_str();
  play->add_option("--port", po.server.port, "TCP port (0 = ephemeral, printed)")->capture_default_str();
  play->add_option("--rate", po.rate, "speed factor (1 = recorded speed, 0 = flat out)")->capture_default_str();
  play->add_flag("--loop", po.loop, "replay forever");
  net::ServerSecurityFlags play_security;
  net::add_server_security_flags(*play, play_security, po.server);
  play->add_option("--wait-clients", po.wait_for_clients, "start once this many clients are connected")
      ->capture_default_str();

  auto* send = app.add_subcommand("send-target", "send SetTarget and print the reply");
  std::string pick, hsv;
  std::uint32_t patch = 0;
  auto* pick_opt = send->add_option("--pick", pick, "pick the colour at pixel U,V of the current frame");
  send->add_option("--hsv", hsv, "explicit range HMIN,HMAX,SMIN,SMAX,VMIN,VMAX")->excludes(pick_opt);
  send->add_option("--patch-radius", patch, "pick patch radius, px (0 = server default)");

  auto* model = app.add_subcommand("model", "send a ModelRequest (operator script + its files) and print the ModelResult");
  std::string model_script, model_save;
  bool model_server_calib = false;
  model->add_option("script", model_script, "operator script (YAML); its images are sent with it")->required();
  model->add_option("--save", model_save, "write the returned scene JSON here");
  model->add_flag("--server-calibration", model_server_calib, "do not send the calibration file: use the server's");

  CLI11_PARSE(app, argc, argv);
  try {
    log::setup_logging("inspect", c.log_level);
    if (play->parsed()) net::apply_server_security(play_security, po.server);
    if (echo->parsed()) {
      google::protobuf::util::JsonPrintOptions jo;
      jo.preserve_proto_field_names = true;
      std::uint64_t printed = 0;
      return run_client(c, v1::ROLE_INSPECTOR, "inspect echo",
                        [&](const net::Session::Ptr&, const v1::Envelope& e, const std::string&) {
                          const std::string type = proto::payload_name(e);
                          if (!types.empty() && std::find(types.begin(), types.end(), type) == types.end()) return true;
                          std::string json;
                          (void)google::protobuf::util::MessageToJsonString(e, &json, jo);
                          std::cout << json << std::endl;
                          return !(c.count > 0 && ++printed >= c.count);
                        });
    }
    if (hz->parsed()) {
      std::map<std::string, std::uint64_t> counts, window;
      LatencyStats pub, cap;
      std::optional<net::ClockEstimate> clock;
      const auto t0 = std::chrono::steady_clock::now();
      auto print_rates = [&](const std::map<std::string, std::uint64_t>& m, double seconds) {
        for (const auto& [type, n] : m)
          std::cout << "  " << std::left << std::setw(20) << type << std::right << std::fixed << std::setprecision(1)
                    << std::setw(8) << n / seconds << " Hz  (" << n << ")\n";
      };
      const int rc = run_client(
          c, v1::ROLE_INSPECTOR, "inspect hz",
          [&](const net::Session::Ptr& s, const v1::Envelope& e, const std::string&) {
            const std::string type = proto::payload_name(e);
            ++counts[type];
            ++window[type];
            if (s->clock()) clock = s->clock();
            if (e.has_marker_observation()) {
              // The server's time stamps on this machine's clock (offset from the echoes).
              const auto now = net::wall_time_ns();
              const auto local = [&](std::int64_t t) { return clock ? clock->to_local_ns(t) : t; };
              pub.add((now - local(e.marker_observation().publish_time_ns())) / 1e6);
              cap.add((now - local(e.marker_observation().capture_time_ns())) / 1e6);
            }
            return true;
          },
          {},
          [&] {
            if (quiet) return;
            std::cout << "last second:\n";
            print_rates(window, 1.0);
            if (clock)
              std::cout << "  clock offset " << std::showpos << std::fixed << std::setprecision(3)
                        << clock->peer_minus_local_ns / 1e6 << std::noshowpos << " ms, round trip "
                        << clock->round_trip_ns / 1e6 << " ms\n";
            window.clear();
          });
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "summary over " << std::fixed << std::setprecision(1) << seconds << " s:\n";
      print_rates(counts, seconds);
      std::cout << "latency publish->receive: " << pub.summary() << "\n";
      std::cout << "latency capture->receive: " << cap.summary() << "\n";
      if (clock)
        std::cout << "clock: server " << std::showpos << std::fixed << std::setprecision(3)
                  << clock->peer_minus_local_ns / 1e6 << std::noshowpos << " ms from this machine, round trip "
                  << clock->round_trip_ns / 1e6 << " ms (latencies corrected by the offset; error <= "
                  << clock->error_bound_ns() / 1e6 << " ms)\n";
      else
        std::cout << "clock: no samples from the server (protocol older than 1.4); latencies assume synchronised "
                     "clocks\n";
      return counts.empty() ? 3 : rc;
    }
    if (record->parsed()) {
      inspect::RecordingWriter writer(file);
      const int rc = run_client(c, record_camera ? v1::ROLE_VISION_SERVER : v1::ROLE_INSPECTOR, "inspect record",
                                [&](const net::Session::Ptr&, const v1::Envelope&, const std::string& body) {
                                  writer.write_frame(body);
                                  return !(c.count > 0 && writer.frames() >= c.count);
                                });
      std::cerr << "inspect: recorded " << writer.frames() << " messages (" << writer.bytes() << " bytes) to " << file
                << "\n";
      return rc;
    }
    if (play->parsed()) {
      auto rec = inspect::read_recording(file);
      if (rec.damaged) std::cerr << "inspect: warning: " << rec.damage << "\n";
      std::cerr << "inspect: " << rec.frames.size() << " messages in " << file << "\n";
      asio::io_context io;
      inspect::Player player(io, std::move(rec), po);
      asio::signal_set signals(io, SIGINT, SIGTERM);
      auto finish = [&] {
        signals.cancel();
        player.stop();
        io.stop();
      };
      signals.async_wait([&](const boost::system::error_code& ec, int) {
        if (!ec) finish();
      });
      player.on_finished = finish;
      player.start();
      std::cout << "playing on port " << player.port() << std::endl;
      io.run();
      std::cerr << "inspect: played " << player.frames_played() << " messages\n";
      return 0;
    }
    if (send->parsed()) {
      if (pick.empty() && hsv.empty()) throw std::runtime_error("send-target: give --pick U,V or --hsv ...");
      v1::Envelope cmd;
      auto* st = cmd.mutable_set_target();
      st->set_request_id(static_cast<std::uint64_t>(net::wall_time_ns()));
      if (!pick.empty()) {
        double u, v;
        char extra;
        if (std::sscanf(pick.c_str(), "%lf,%lf%c", &u, &v, &extra) != 2)
          throw std::runtime_error("--pick: expected U,V, got '" + pick + "'");
        st->mutable_pick()->mutable_pixel()->set_u_px(u);
        st->mutable_pick()->mutable_pixel()->set_v_px(v);
        st->mutable_pick()->set_patch_radius_px(patch);
      } else {
        unsigned r[6];
        char extra;
        if (std::sscanf(hsv.c_str(), "%u,%u,%u,%u,%u,%u%c", &r[0], &r[1], &r[2], &r[3], &r[4], &r[5], &extra) != 6)
          throw std::runtime_error("--hsv: expected HMIN,HMAX,SMIN,SMAX,VMIN,VMAX, got '" + hsv + "'");
        auto* h = st->mutable_hsv();
        h->set_hue_min(r[0]);
        h->set_hue_max(r[1]);
        h->set_sat_min(r[2]);
        h->set_sat_max(r[3]);
        h->set_val_min(r[4]);
        h->set_val_max(r[5]);
      }
      if (c.duration_s == 0) c.duration_s = 5;  // reply timeout
      int outcome = 5;
      const int rc = run_client(
          c, v1::ROLE_OPERATOR, "inspect send-target",
          [&](const net::Session::Ptr&, const v1::Envelope& e, const std::string&) {
            if (e.has_ack() && e.ack().request_id() == st->request_id()) {
              std::cout << "ack: " << e.ack().detail() << "\n";
              outcome = 0;
              return false;
            }
            if (e.has_error() && e.error().request_id() == st->request_id()) {
              std::cout << "error: " << v1::ErrorCode_Name(e.error().code()) << ": " << e.error().message() << "\n";
              outcome = 1;
              return false;
            }
            return true;
          },
          [&](const net::Session::Ptr& s) { s->send(cmd); });
      if (outcome == 5 && rc != 0) return rc;  // refused or never connected: said on stderr
      if (outcome == 5) std::cerr << "inspect: no reply within " << c.duration_s << " s\n";
      return outcome;
    }
    if (model->parsed()) {
      const stereo::OperatorScript script = io::load_operator_script(model_script);
      const std::filesystem::path base = std::filesystem::path(model_script).parent_path();
      v1::Envelope cmd;
      auto* req = cmd.mutable_model_request();
      req->set_request_id(static_cast<std::uint64_t>(net::wall_time_ns()));
      {
        std::ifstream f(model_script, std::ios::binary);
        req->set_operator_script_yaml(std::string(std::istreambuf_iterator<char>(f), {}));
      }
      std::set<std::string> names;
      for (const auto& v : script.views) names.insert({v.image[0], v.image[1]});
      if (!model_server_calib) names.insert(script.calibration);
      for (const std::string& n : names) {
        std::ifstream f(base / n, std::ios::binary);
        if (!f) throw std::runtime_error((base / n).string() + ": cannot be read (named by " + model_script + ")");
        auto* file = req->add_files();
        file->set_name(n);
        file->set_content(std::string(std::istreambuf_iterator<char>(f), {}));
      }
      if (c.duration_s == 0) c.duration_s = 30;  // reply timeout
      int outcome = 5;
      const int rc = run_client(
          c, v1::ROLE_OPERATOR, "inspect model",
          [&](const net::Session::Ptr&, const v1::Envelope& e, const std::string&) {
            if (e.has_model_result() && e.model_result().request_id() == req->request_id()) {
              const auto& r = e.model_result();
              if (const std::string bad = proto::validate(r); !bad.empty()) {
                std::cout << "invalid ModelResult: " << bad << "\n";
                outcome = 1;
                return false;
              }
              int ok = 0;
              for (const auto& o : r.objects()) ok += o.ok() ? 1 : 0;
              std::cout << "ModelResult: " << ok << "/" << r.objects_size() << " objects modelled in " << std::fixed
                        << std::setprecision(3) << r.compute_time_s() << " s\n";
              for (const auto& o : r.objects()) {
                std::cout << "  " << o.name() << " (" << o.type() << "): ";
                if (!o.ok()) std::cout << "FAILED: " << o.error();
                for (const auto& p : o.primitives())
                  for (const auto& d : p.dimensions_m()) std::cout << d.name() << " " << std::setprecision(2) << 1e3 * d.value() << " mm  ";
                std::cout << "\n";
              }
              for (const auto& err : r.errors()) std::cout << "  error: " << err << "\n";
              if (!model_save.empty()) {
                std::ofstream out(model_save);
                out << r.scene_json() << "\n";
                if (!out) throw std::runtime_error(model_save + ": cannot be written");
              }
              outcome = r.errors_size() == 0 ? 0 : 4;
              return false;
            }
            if (e.has_error() && e.error().request_id() == req->request_id()) {
              std::cout << "error: " << v1::ErrorCode_Name(e.error().code()) << ": " << e.error().message() << "\n";
              outcome = 1;
              return false;
            }
            return true;
          },
          [&](const net::Session::Ptr& s) { s->send(cmd); });
      if (outcome == 5 && rc != 0) return rc;  // refused or never connected: said on stderr
      if (outcome == 5) std::cerr << "inspect: no reply within " << c.duration_s << " s\n";
      return outcome;
    }
  } catch (const std::exception& e) {
    std::cerr << "inspect: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

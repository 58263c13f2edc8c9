// vision_server: grabs frames, finds the marker, streams observations over TCP.
#include <csignal>
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>

#include "vgrasp/io/log.hpp"
#include "vgrasp/net/security_cli.hpp"
#include "vgrasp/vision_server/vision_server.hpp"

using namespace vgrasp;

namespace {

vision::HsvRange parse_hsv(const std::string& text) {
  try {
    return vision::parse_hsv_range(text);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("--hsv: ") + e.what());
  }
}

std::pair<double, double> parse_uv(const std::string& text) {
  double u, v;
  char extra;
  if (std::sscanf(text.c_str(), "%lf,%lf%c", &u, &v, &extra) != 2)
    throw std::runtime_error("--pick: expected U,V in pixels, got '" + text + "'");
  return {u, v};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp vision server: marker detection and pose, streamed over TCP (protocol vgrasp.v1)"};
  vision_server::VisionServerOptions o;
  std::string hsv, pick, log_level = "info", log_file;
  int heartbeat_ms = 1000;
  std::size_t max_message_bytes = o.server.session.max_message_bytes;
  o.server.port = 7450;
  app.add_option("--source", o.source, "synthetic | video:PATH | images:GLOB | camera:INDEX | sim://HOST:PORT")
      ->capture_default_str();
  app.add_option("--calib", o.calibration_path, "camera calibration, OpenCV FileStorage YAML");
  app.add_flag("--scale-calibration", o.scale_calibration,
               "accept frames of another resolution with the same aspect ratio by scaling the intrinsics");
  app.add_option("--bind", o.server.bind_address, "address to listen on (0.0.0.0 exposes the server)")
      ->capture_default_str();
  app.add_option("--port", o.server.port, "TCP port (0 = ephemeral)")->capture_default_str();
  app.add_option("--fps", o.source_options.fps, "frame pacing for synthetic and file sources (0 = flat out)")
      ->capture_default_str();
  app.add_flag("--loop", o.source_options.loop, "restart video / image sources at their end");
  app.add_option("--image-max-rate-hz", o.images.max_rate_hz,
                 "camera images (JPEG) for clients that ask (ImageRequest): at most this many per second each")
      ->capture_default_str();
  app.add_option("--max-surround-change", o.marker.detector.max_surround_change,
                 "reject a square whose surround differs along one edge by this fraction of its contrast (an occluder's "
                 "edge); 0.3 for photos of markers with a margin, 0 = off (default: a marker as wide as its face)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_flag("--track-images", o.source_options.images_are_sequence,
               "images:: the files are frames of one sequence (track across them); by default each is independent");
  app.add_option("--seed", o.source_options.seed, "synthetic source noise seed")->capture_default_str();
  app.add_option("--hsv", hsv, "initial target range HMIN,HMAX,SMIN,SMAX,VMIN,VMAX (OpenCV scale; HMIN>HMAX wraps)");
  app.add_option("--pick", pick, "pick the target colour at pixel U,V of the first frame");
  app.add_option("--marker-side", o.marker.marker_side_m, "marker side length, metres")->capture_default_str();
  app.add_option("--max-frames", o.max_frames, "stop after N frames (0 = never)");
  app.add_option("--wait-clients", o.wait_for_clients,
                 "start the source once this many clients are connected (file sources: no frame before anyone "
                 "listens)");
  std::string pipeline = "fast";
  app.add_option("--pipeline", pipeline, "fast (default: sub-pixel detector with tracking) | thesis (plain OpenCV, §6.1)")
      ->check(CLI::IsMember({"fast", "thesis"}))
      ->capture_default_str();
  app.add_flag("--show", o.show, "show the frames with the detection drawn on them; left click picks the target");
  app.add_option("--annotate", o.annotate_dir, "write annotated frames (detection drawn) as JPEGs into this folder");
  app.add_option("--annotate-every", o.annotate_every, "annotate every N-th frame")->capture_default_str();
  app.add_option("--stereo-calibration", o.stereo_calibration_path,
                 "stereo calibration YAML for ModelRequests that do not carry their own");
  app.add_option("--model-max-views", o.model_limits.max_views, "ModelRequest: views at most")->capture_default_str();
  app.add_option("--model-max-images", o.model_limits.max_images, "ModelRequest: distinct images at most")
      ->capture_default_str();
  app.add_option("--model-max-image-pixels", o.model_limits.max_image_pixels,
                 "ModelRequest: pixels per image at most (read from the PNG/JPEG header before decoding)")
      ->capture_default_str();
  app.add_option("--model-max-total-pixels", o.model_limits.max_total_pixels,
                 "ModelRequest: pixels of all its images together at most")
      ->capture_default_str();
  app.add_option("--model-queue", o.model_queue, "ModelRequests waiting at most, over all clients (one each)")
      ->capture_default_str();
  bool no_adapt = false;
  app.add_flag("--no-adapt", no_adapt, "after a pick, do not follow slow illumination changes");
  app.add_option("--name", o.name, "name sent in Hello")->capture_default_str();
  app.add_option("--heartbeat-ms", heartbeat_ms, "heartbeat period, ms")->capture_default_str();
  app.add_option("--max-message-bytes", max_message_bytes, "largest accepted message")->capture_default_str();
  net::ServerSecurityFlags security;
  net::add_server_security_flags(app, security, o.server);
  net::ClientSecurityFlags source_security;
  net::add_client_security_flags(app, source_security, "source-", "--source sim://");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("--log-file", log_file, "also log to this file");
  CLI11_PARSE(app, argc, argv);

  try {
    log::setup_logging("vision_server", log_level, log_file);
    if (!hsv.empty()) o.marker.initial_range = parse_hsv(hsv);
    if (!pick.empty()) o.pick_first_frame = parse_uv(pick);
    o.marker.thesis_pipeline = pipeline == "thesis";
    if (!o.annotate_dir.empty()) std::filesystem::create_directories(o.annotate_dir);
    if (o.show && !std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY") && !std::getenv("QT_QPA_PLATFORM"))
      throw std::runtime_error("--show needs a display: DISPLAY is not set");
    net::apply_server_security(security, o.server);
    {
      net::ClientOptions sim_client;
      v1::Hello sim_hello;
      net::apply_client_security(source_security, sim_client, sim_hello);
      o.source_options.sim_auth_token = sim_hello.auth_token();
      o.source_options.sim_tls = sim_client.tls;
      o.source_options.sim_tls_server_name = sim_client.tls_server_name;
    }
    o.marker.adapt_to_lighting = !no_adapt;
    o.server.session.heartbeat_period = std::chrono::milliseconds(heartbeat_ms);
    o.server.session.max_message_bytes = max_message_bytes;
    net::asio::io_context io;
    vision_server::VisionServer server(io, o);
    net::asio::signal_set signals(io, SIGINT, SIGTERM);
    bool shut = false;
    auto shutdown = [&](const std::string& why) {
      if (shut) return;
      shut = true;
      log::info("shutting down: {} ({} frames, {} with the marker found)", why, server.stats().frames.load(),
                server.stats().found.load());
      signals.cancel();
      server.stop();
      io.stop();
    };
    signals.async_wait([&](const boost::system::error_code& ec, int sig) {
      if (!ec) shutdown(sig == SIGINT ? "SIGINT" : "SIGTERM");
    });
    // The last observations are written before the clients are closed.
    server.on_source_end = [&] { server.after_drain([&] { shutdown("source ended"); }); };
    server.start();
    io.run();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "vision_server: error: " << e.what() << "\n";
    return 2;
  }
}

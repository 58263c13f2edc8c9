#pragma once
// A protocol server that publishes the MarkerObservations a test makes, stamped on a
// clock of the test's choosing (its own clock offset, deliberately old or future
// capture times), on the caller's io_context: the control client's side of the wire
// meets exactly what a vision server would send.
#include <chrono>
#include <cstdint>

#include "vgrasp/net/server.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::testing {

class FakeVisionServer {
 public:
  /// `clock_offset_ns`: this server's clock reads the wall clock plus this.
  FakeVisionServer(net::asio::io_context& io, std::int64_t clock_offset_ns = 0)
      : offset_(clock_offset_ns), server_(io, options(clock_offset_ns), net::make_hello(v1::ROLE_VISION_SERVER, "fake"),
                                          net::Server::Handlers{[this](const net::Session::Ptr& s) { send_info(s); }}) {
    server_.start();
  }
  std::uint16_t port() const { return server_.port(); }
  std::int64_t now_ns() const { return net::wall_time_ns() + offset_; }
  const vision::CameraIntrinsics& camera() const { return camera_; }

  /// A FOUND observation of a 5 cm marker at X_CO, captured `capture_ns` on this
  /// server's clock (published now), with a covariance of a few millimetres.
  /// `ambiguous`: published AMBIGUOUS, with a second pose 40° away that fits 0.9 × as well.
  void publish(const Pose& X_CO, std::int64_t capture_ns, double source_time_s = 0.0, bool ambiguous = false) {
    vision::MarkerDetection d;
    d.found = true;
    if (ambiguous) {
      d.pose_ambiguous = true;
      d.ambiguity_ratio = 0.9;
      d.X_CO_alternative = X_CO;
      d.X_CO_alternative.linear() = X_CO.linear() * Eigen::AngleAxisd(0.7, Vec3::UnitX()).toRotationMatrix();
      d.alternative_angle_deg = 40;
      d.alternative_rms_px = 0.3;
    }
    const auto pts = vision::marker_corners_O(0.05);
    for (int i = 0; i < 4; ++i)
      d.corners_px[static_cast<std::size_t>(i)] = vision::project_point_px(camera_, X_CO * pts[static_cast<std::size_t>(i)]);
    d.centre_px = vision::project_point_px(camera_, X_CO.translation());
    d.X_CO = X_CO;
    d.covariance = Mat6::Identity() * 1e-6;
    v1::Envelope e;
    auto* o = e.mutable_marker_observation();
    proto::to_proto(d, 0.05, *o);
    o->set_frame_sequence(++sequence_);
    o->set_capture_time_ns(capture_ns);
    o->set_publish_time_ns(std::max(capture_ns, now_ns()));
    o->set_source_time_s(source_time_s);
    server_.broadcast(e, net::Conflation::kNone);
  }

 private:
  static net::ServerOptions options(std::int64_t offset) {
    net::ServerOptions o;
    o.port = 0;
    o.session.heartbeat_period = std::chrono::milliseconds(200);
    o.session.wall_clock = [offset] { return net::wall_time_ns() + offset; };
    return o;
  }
  void send_info(const net::Session::Ptr& s) {
    v1::Envelope e;
    proto::to_proto(camera_, 1, *e.mutable_camera_info());
    s->send(e);
  }
  std::int64_t offset_;
  vision::CameraIntrinsics camera_ = vision::default_synthetic_camera();
  net::Server server_;
  std::uint64_t sequence_ = 0;
};

}  // namespace vgrasp::testing

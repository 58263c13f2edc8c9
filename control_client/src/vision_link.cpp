#include "vgrasp/control_client/vision_link.hpp"

#include "vgrasp/proto/convert.hpp"

namespace vgrasp::control_client {

namespace {
v1::Hello client_hello(const VisionLinkOptions& o) {
  v1::Hello h = net::make_hello(v1::ROLE_CONTROL_CLIENT, o.name);
  h.set_auth_token(o.auth_token);
  return h;
}
}  // namespace

const char* to_string(TargetState s) {
  switch (s) {
    case TargetState::kWaiting: return "WAITING";
    case TargetState::kFound: return "FOUND";
    case TargetState::kAmbiguous: return "AMBIGUOUS";
    case TargetState::kLost: return "LOST";
  }
  return "?";
}

VisionLink::VisionLink(asio::io_context& io, VisionLinkOptions options, Handlers handlers)
    : io_(io),
      options_(std::move(options)),
      handlers_(std::move(handlers)),
      client_(io, options_.client, client_hello(options_),
              net::ReconnectingClient::Handlers{
                  [this](const net::Session::Ptr&) {
                    ++stats_.connections;
                    last_sequence_ = 0;  // a restarted server counts from 1 again
                    last_capture_ns_ = 0;
                    last_source_time_s_ = 0.0;
                    clock_logged_ = false;
                    arm_watchdog();
                  },
                  [this](const net::Session::Ptr& s, const v1::Envelope& e, const std::string&) { handle(*s, e); },
                  [this](const std::string& why) {
                    if (state_ == TargetState::kFound || state_ == TargetState::kAmbiguous)
                      set_state(TargetState::kLost, "vision server disconnected: " + why);
                  },
                  {}}),
      watchdog_(io) {}

void VisionLink::start() {
  client_.start();
  arm_watchdog();
}

void VisionLink::stop() {
  watchdog_.cancel();
  client_.stop();
}

bool VisionLink::connected() const { return client_.session() && client_.session()->ready(); }

std::optional<net::ClockEstimate> VisionLink::clock() const {
  auto s = client_.session();
  return s ? s->clock() : std::nullopt;
}

std::string VisionLink::check_times(const net::Session& session, const v1::MarkerObservation& obs,
                                    ObservationTiming& timing) {
  const std::int64_t now = net::wall_time_ns();
  const auto clock = session.clock();
  timing.clock_estimated = clock.has_value();
  timing.capture_local_ns = clock ? clock->to_local_ns(obs.capture_time_ns()) : obs.capture_time_ns();
  timing.age_s = static_cast<double>(now - timing.capture_local_ns) * 1e-9;
  if (clock && !clock_logged_) {
    clock_logged_ = true;
    log::info("clock: the vision server's clock is {:+.3f} ms from ours (round trip {:.3f} ms, {} samples)",
              clock->peer_minus_local_ns * 1e-6, clock->round_trip_ns * 1e-6, clock->samples);
  } else if (!clock) {
    warnings_.warn("no clock offset", "the vision server sends no clock samples (protocol older than 1.4?): its "
                                      "capture times are taken as this machine's clock");
  }
  const std::int64_t lead_limit_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(options_.max_clock_lead).count() +
      (clock ? clock->error_bound_ns() : 0);
  if (timing.capture_local_ns - now > lead_limit_ns) {
    ++stats_.future_dated;
    return fmt::format("capture time {:.3f} s ahead of this machine's clock (limit {:.3f} s after the clock offset)",
                       (timing.capture_local_ns - now) * 1e-9, lead_limit_ns * 1e-9);
  }
  if (obs.capture_time_ns() < last_capture_ns_ || obs.source_time_s() < last_source_time_s_) {
    ++stats_.time_backwards;
    return obs.capture_time_ns() < last_capture_ns_
               ? fmt::format("capture time {:.3f} s before the previous observation's", (last_capture_ns_ - obs.capture_time_ns()) * 1e-9)
               : fmt::format("source time {:.3f} s before the previous observation's ({:.3f} s)", obs.source_time_s(),
                             last_source_time_s_);
  }
  return {};
}

bool VisionLink::send(const v1::Envelope& e) {
  auto s = client_.session();
  return s && s->ready() && s->send(e);
}

void VisionLink::arm_watchdog() {
  watchdog_.expires_after(options_.watchdog);
  watchdog_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    if (state_ == TargetState::kFound || state_ == TargetState::kAmbiguous) {
      ++stats_.watchdog_trips;
      set_state(TargetState::kLost,
                "watchdog: no observation for " + std::to_string(options_.watchdog.count()) + " ms");
    }
    arm_watchdog();
  });
}

void VisionLink::set_state(TargetState s, const std::string& why) {
  if (s == state_) return;
  const TargetState from = state_;
  state_ = s;
  if (s == TargetState::kLost)
    log::warn("target {} -> {}: {}", to_string(from), to_string(s), why);
  else
    log::info("target {} -> {}: {}", to_string(from), to_string(s), why);
  if (handlers_.on_target_state) handlers_.on_target_state(from, s, why);
}

void VisionLink::handle(const net::Session& session, const v1::Envelope& e) {
  switch (e.payload_case()) {
    case v1::Envelope::kMarkerObservation: {
      const auto& obs = e.marker_observation();
      const std::string problem = proto::validate(obs);
      if (!problem.empty()) {
        ++stats_.invalid;
        warnings_.warn("invalid MarkerObservation dropped", problem);
        return;
      }
      if (obs.frame_sequence() <= last_sequence_) {
        ++stats_.out_of_order;
        warnings_.warn("out-of-order MarkerObservation dropped",
                       fmt::format("sequence {} after {}", obs.frame_sequence(), last_sequence_));
        return;
      }
      ObservationTiming timing;
      if (const std::string why = check_times(session, obs, timing); !why.empty()) {
        warnings_.warn("MarkerObservation with a bad time dropped", why);
        return;
      }
      last_sequence_ = obs.frame_sequence();
      last_capture_ns_ = obs.capture_time_ns();
      last_source_time_s_ = obs.source_time_s();
      ++stats_.observations;
      arm_watchdog();
      if (usable_for_control(obs) && obs.status() == v1::FOUND) {
        ++stats_.found;
        set_state(TargetState::kFound, "marker found in frame " + std::to_string(obs.frame_sequence()));
      } else if (usable_for_control(obs)) {
        ++stats_.ambiguous;
        set_state(TargetState::kAmbiguous, fmt::format("marker seen in frame {}, two poses fit (RMS ratio {:.2f}); "
                                                       "acting on the server's choice",
                                                       obs.frame_sequence(), obs.ambiguity_ratio()));
      } else {
        set_state(state_ == TargetState::kWaiting ? TargetState::kWaiting : TargetState::kLost,
                  "vision server: " + obs.lost_reason());
      }
      if (handlers_.on_observation) handlers_.on_observation(obs, timing);
      return;
    }
    case v1::Envelope::kCameraInfo: {
      const std::string problem = proto::validate(e.camera_info());
      if (!problem.empty()) {
        ++stats_.invalid;
        warnings_.warn("invalid CameraInfo dropped", problem);
        return;
      }
      camera_info_ = e.camera_info();
      log::info("camera info: {}x{} fx {:.1f} fy {:.1f} c ({:.1f}, {:.1f}), {} distortion terms, frame '{}'",
                camera_info_->width_px(), camera_info_->height_px(), camera_info_->fx_px(), camera_info_->fy_px(),
                camera_info_->cx_px(), camera_info_->cy_px(), camera_info_->distortion_size(),
                camera_info_->frame_id());
      if (handlers_.on_camera_info) handlers_.on_camera_info(*camera_info_);
      return;
    }
    case v1::Envelope::kHeartbeat:
      return;
    default:
      if (handlers_.on_other) handlers_.on_other(e);
  }
}

}  // namespace vgrasp::control_client

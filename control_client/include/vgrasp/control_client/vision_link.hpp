#pragma once
// The control client's link to the vision server: a reconnecting protocol client
// that validates every MarkerObservation before anyone sees it (invalid ones are
// counted, logged once per kind and dropped) and runs a watchdog: no valid
// observation for `watchdog` → the target is LOST ("watchdog"), logged once.

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vgrasp/net/client.hpp"
#include "vgrasp/io/log.hpp"

namespace vgrasp::control_client {

namespace asio = net::asio;

enum class TargetState { kWaiting, kFound, kLost };
const char* to_string(TargetState s);

struct VisionLinkOptions {
  net::ClientOptions client;
  std::chrono::milliseconds watchdog{500};
  std::string name = "control_client";
  std::string auth_token;  ///< sent in Hello when the server requires one
};

struct VisionLinkStats {
  std::uint64_t observations = 0;        ///< valid observations received
  std::uint64_t found = 0;
  std::uint64_t invalid = 0;             ///< dropped by validation
  std::uint64_t out_of_order = 0;        ///< dropped: sequence not increasing
  std::uint64_t watchdog_trips = 0;
  std::uint64_t connections = 0;
};

class VisionLink {
 public:
  struct Handlers {
    std::function<void(const v1::MarkerObservation&)> on_observation;  ///< valid ones only
    std::function<void(const v1::CameraInfo&)> on_camera_info;
    std::function<void(TargetState from, TargetState to, const std::string& why)> on_target_state;
    std::function<void(const v1::Envelope&)> on_other;  ///< Ack, Error, ...
  };

  VisionLink(asio::io_context& io, VisionLinkOptions options, Handlers handlers);
  void start();
  void stop();
  /// Sends to the vision server when connected; false otherwise.
  bool send(const v1::Envelope& e);

  TargetState target_state() const { return state_; }
  const VisionLinkStats& stats() const { return stats_; }
  const std::optional<v1::CameraInfo>& camera_info() const { return camera_info_; }
  bool connected() const;

 private:
  void handle(const v1::Envelope& e);
  void set_state(TargetState s, const std::string& why);
  void arm_watchdog();

  asio::io_context& io_;
  VisionLinkOptions options_;
  Handlers handlers_;
  net::ReconnectingClient client_;
  asio::steady_timer watchdog_;
  TargetState state_ = TargetState::kWaiting;
  std::uint64_t last_sequence_ = 0;
  std::optional<v1::CameraInfo> camera_info_;
  VisionLinkStats stats_;
  log::CountedWarnings warnings_;
};

}  // namespace vgrasp::control_client

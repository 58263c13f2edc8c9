#pragma once
// The control client's link to the vision server: a reconnecting protocol client
// that validates every MarkerObservation before anyone sees it (invalid ones are
// counted, logged once per kind and dropped) and runs a watchdog: no valid
// observation for `watchdog` → the target is LOST ("watchdog"), logged once. The
// target is seen (FOUND or AMBIGUOUS) exactly when an observation is one the behaviour
// is given (usable_for_control).
// Times: the server's capture time is mapped onto this machine's clock with the
// session's clock-offset estimate (clock_sync.hpp, from the Hello/Heartbeat echoes);
// an observation captured more than `max_clock_lead` (plus the estimate's error
// bound, half the round trip) in this machine's future, or whose capture or source
// time goes backwards within a session, is dropped like any invalid one. Every
// observation handed on carries its age on arrival, judged on this machine's clock.

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vgrasp/control_client/behaviour.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/net/client.hpp"
#include "vgrasp/proto/convert.hpp"

namespace vgrasp::control_client {

namespace asio = net::asio;

/// The target as the link sees it. kFound and kAmbiguous are both "seen": the
/// observation carries a pose the behaviour acts on (for kAmbiguous, the server's
/// choice of two that fit about as well); the watchdog trips from either.
enum class TargetState { kWaiting, kFound, kAmbiguous, kLost };
const char* to_string(TargetState s);

/// The one rule for what the robot may act on: a FOUND observation, or an AMBIGUOUS
/// one with its pose. The link's target state and the control client's dispatch to
/// the behaviour both use it.
inline bool usable_for_control(const v1::MarkerObservation& obs) {
  return (obs.status() == v1::FOUND || obs.status() == v1::AMBIGUOUS) && obs.has_x_co();
}

struct VisionLinkOptions {
  net::ClientOptions client;
  std::chrono::milliseconds watchdog{500};
  std::chrono::milliseconds max_clock_lead{50};
  std::string name = "control_client";
  std::string auth_token;  ///< sent in Hello when the server requires one
};

struct VisionLinkStats {
  std::uint64_t observations = 0;        ///< valid observations received
  std::uint64_t found = 0;
  std::uint64_t ambiguous = 0;           ///< AMBIGUOUS with a pose (acted on, like FOUND)
  std::uint64_t invalid = 0;             ///< dropped by validation
  std::uint64_t out_of_order = 0;        ///< dropped: sequence not increasing
  std::uint64_t future_dated = 0;        ///< dropped: captured in this machine's future
  std::uint64_t time_backwards = 0;      ///< dropped: capture or source time went backwards
  std::uint64_t watchdog_trips = 0;
  std::uint64_t connections = 0;
};

/// When an observation was captured, on this machine's clock.
struct ObservationTiming {
  std::int64_t capture_local_ns = 0;  ///< the server's capture time mapped onto this clock
  double age_s = 0.0;                 ///< now − capture, on arrival
  bool clock_estimated = false;       ///< false: the server sent no clock samples (assumed in step)
};

/// An observation's capture time on the robot's clock (RobotState::t_s). In lockstep the
/// simulator's clock is the robot's, and the frame's source time is when it was
/// captured on it; otherwise the robot's time now minus the observation's age, which
/// the link judged on this machine's clock.
inline double capture_robot_time(const v1::MarkerObservation& obs, const ObservationTiming& timing, double robot_now_s,
                                 bool lockstep) {
  return lockstep ? obs.source_time_s() : robot_now_s - timing.age_s;
}

/// The behaviour's view of a FOUND or AMBIGUOUS observation captured at robot time
/// `t_s`. For AMBIGUOUS, the server's choice of the two solutions (its track keeps it
/// consistent; choosing per frame by the face being vertical made the pose hop between
/// them in the trials).
inline Observation to_observation(const v1::MarkerObservation& obs, double t_s) {
  return Observation{t_s, proto::from_proto(obs.x_co()), obs.frame_sequence()};
}

class VisionLink {
 public:
  struct Handlers {
    std::function<void(const v1::MarkerObservation&, const ObservationTiming&)> on_observation;  ///< valid ones only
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
  /// The vision server's clock against ours on the current session (nullopt before the
  /// first echo, or from a server older than protocol 1.4).
  std::optional<net::ClockEstimate> clock() const;

 private:
  void handle(const net::Session& session, const v1::Envelope& e);
  /// Empty when the observation's times are acceptable, else why not (and counted).
  std::string check_times(const net::Session& session, const v1::MarkerObservation& obs, ObservationTiming& timing);
  void set_state(TargetState s, const std::string& why);
  void arm_watchdog();

  asio::io_context& io_;
  VisionLinkOptions options_;
  Handlers handlers_;
  net::ReconnectingClient client_;
  asio::steady_timer watchdog_;
  TargetState state_ = TargetState::kWaiting;
  std::uint64_t last_sequence_ = 0;
  std::int64_t last_capture_ns_ = 0;
  double last_source_time_s_ = 0.0;
  bool clock_logged_ = false;
  std::optional<v1::CameraInfo> camera_info_;
  VisionLinkStats stats_;
  log::CountedWarnings warnings_;
};

}  // namespace vgrasp::control_client

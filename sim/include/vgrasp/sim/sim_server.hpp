#pragma once
// robot_sim's network side: serves a World over the vgrasp protocol (vgrasp.proto,
// "robot and simulator"). Peers by the role in their Hello:
//   ROLE_VISION_SERVER  camera consumer: CameraInfo on connect, then every SimCameraFrame.
//   ROLE_CONTROL_CLIENT the robot's master (one at a time): RobotCommand, SimAdvance and
//                       BehaviourReport in; RobotState out. A second one gets Error
//                       NOT_AVAILABLE and is dropped.
//   others              observers: RobotState (real-time mode) and SimOutcome.
// Clock: kRealTime steps the world at physics_dt on a wall-clock timer (frames to slow
// consumers are conflated: a newer frame replaces an unsent older one); kLockstep steps
// only on the master's SimAdvance, renders the frames that fall due, sends them (none
// dropped) and answers with the RobotState — the fast, deterministic mode.
// Commands are validated (proto/robot_convert.hpp) before they reach the robot; an invalid
// one is answered with Error INVALID_ARGUMENT naming the field, counted, and dropped.
// Safety: when the master disconnects the robot stops walking (the current step finishes).
// Runs on the caller's io_context (one thread).

#include <cstdint>
#include <functional>
#include <memory>
#include <set>

#include "vgrasp/net/server.hpp"
#include "vgrasp/sim/world.hpp"

namespace vgrasp::sim {

namespace asio = net::asio;

enum class ClockMode { kRealTime, kLockstep };

struct SimServerOptions {
  net::ServerOptions server;
  ClockMode clock = ClockMode::kRealTime;
  double physics_dt_s = 0.01;
  std::string name = "robot_sim";
  /// Everything that happens (world events and connections), on the io thread.
  std::function<void(const WorldEvent&)> on_event;
  /// Once, when the judge decides.
  std::function<void(const Outcome&)> on_outcome;
};

struct SimServerStats {
  std::uint64_t frames_sent = 0;
  std::uint64_t commands = 0;
  std::uint64_t invalid_messages = 0;
  std::uint64_t advances = 0;
};

class SimServer {
 public:
  /// Binds the port (throws std::runtime_error naming the address).
  SimServer(asio::io_context& io, World& world, SimServerOptions options);
  ~SimServer();
  void start();
  void stop();
  std::uint16_t port() const { return server_.port(); }
  const SimServerStats& stats() const { return stats_; }

 private:
  void on_ready(const net::Session::Ptr& s);
  void on_message(const net::Session::Ptr& s, const v1::Envelope& e);
  void on_closed(const net::Session::Ptr& s);
  void reject(const net::Session::Ptr& s, v1::ErrorCode code, const std::string& what);
  void apply(const v1::RobotCommand& c);
  void advance(double dt);
  void flush_events();
  void send_state(bool to_observers);
  void real_time_tick();
  void arm_timer();

  asio::io_context& io_;
  World& world_;
  SimServerOptions options_;
  net::Server server_;
  std::set<net::Session::Ptr> cameras_, observers_;
  net::Session::Ptr master_;
  asio::steady_timer timer_;
  asio::steady_timer::time_point next_tick_{};
  double last_frame_time_s_ = 0.0;
  std::uint64_t last_frame_sequence_ = 0;
  bool outcome_sent_ = false;
  SimServerStats stats_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace vgrasp::sim

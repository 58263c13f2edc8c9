#pragma once
// The RobotInterface over TCP to robot_sim (--robot sim://HOST:PORT): commands go out as
// RobotCommand, the robot's state comes back as RobotState (validated before use; invalid
// ones are counted, logged once per kind and dropped). A real robot's bridge would be the
// same class with another transport. Lockstep (robot_sim --clock lockstep): advance(dt)
// asks the simulator to step; its RobotState answer arrives through on_state.
// All calls on the io_context's thread.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vgrasp/control_client/robot_interface.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/net/client.hpp"

namespace vgrasp::control_client {

struct SimRobotOptions {
  net::ClientOptions client;
  std::string name = "control_client";
  std::string auth_token;  ///< sent in Hello when the simulator requires one
};

struct SimRobotStats {
  std::uint64_t states = 0;
  std::uint64_t invalid = 0;
  std::uint64_t commands_sent = 0;
  std::uint64_t commands_dropped = 0;  ///< not connected when issued
  std::uint64_t connections = 0;
};

class SimRobot final : public RobotInterface {
 public:
  struct Handlers {
    std::function<void(const RobotState&)> on_state;       ///< every valid RobotState
    std::function<void(const v1::SimOutcome&)> on_outcome;
    std::function<void(bool connected)> on_connection;
  };
  SimRobot(net::asio::io_context& io, SimRobotOptions options, Handlers handlers);
  void start();
  void stop();

  RobotState read() const override { return state_; }
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<StepCommand>& steps) override;
  void stop_walking() override;

  /// Lockstep: step the simulator by dt; false when not connected.
  bool advance(double dt_s);
  /// Tells the simulator's judge the behaviour's state.
  void report_behaviour(const std::string& state, const std::string& reason, bool final);

  bool connected() const;
  bool has_state() const { return stats_.states > 0; }
  /// Simulator time of the newest camera frame it sent (0: none yet).
  double last_frame_time_s() const { return last_frame_time_s_; }
  const std::optional<v1::SimOutcome>& outcome() const { return outcome_; }
  const SimRobotStats& stats() const { return stats_; }

 private:
  bool send(const v1::Envelope& e);
  void handle(const v1::Envelope& e);

  SimRobotOptions options_;
  Handlers handlers_;
  net::ReconnectingClient client_;
  RobotState state_;
  double last_frame_time_s_ = 0.0;
  std::optional<v1::SimOutcome> outcome_;
  SimRobotStats stats_;
  log::CountedWarnings warnings_;
};

}  // namespace vgrasp::control_client

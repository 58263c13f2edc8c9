#pragma once
// The control client's robot side: the RobotInterface (common/control/robot_model.hpp,
// shared with the simulator), the in-process KinematicRobot, and the DryRunRobot decorator.
// The TCP bridge to robot_sim is sim_robot.hpp.

#include <cstdint>
#include <functional>
#include <string>

#include "vgrasp/control/robot_model.hpp"

namespace vgrasp::control_client {

using control::KinematicRobot;
using control::KinematicRobotOptions;
using control::RobotInterface;
using control::RobotState;
using control::StepCommand;
using control::SupportPhase;
using control::Vec6d;

/// Decorator: logs every command (log::info and the optional line sink, one line each,
/// "dry-run: arm q=[...]") and forwards it to the wrapped robot (the KinematicRobot for
/// --robot dry-run, so the behaviour sees the motion it would cause).
class DryRunRobot final : public RobotInterface {
 public:
  explicit DryRunRobot(RobotInterface& inner, std::function<void(const std::string&)> sink = {},
                       bool log_neck = false);
  RobotState read() const override { return inner_.read(); }
  void command_neck(const Vec2& q, const Vec2& qd) override;
  void command_arm(const Vec6d& q) override;
  void command_gripper(double opening_m) override;
  void command_steps(const std::vector<StepCommand>& steps) override;
  void stop_walking() override;
  std::uint64_t commands() const { return commands_; }

 private:
  void emit(const std::string& line);
  RobotInterface& inner_;
  std::function<void(const std::string&)> sink_;
  bool log_neck_;
  std::uint64_t commands_ = 0;
};

}  // namespace vgrasp::control_client

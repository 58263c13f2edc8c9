// DryRunRobot (see robot_interface.hpp).
#include "vgrasp/control_client/robot_interface.hpp"

#include <fmt/format.h>

#include "vgrasp/io/log.hpp"

namespace vgrasp::control_client {

DryRunRobot::DryRunRobot(RobotInterface& inner, std::function<void(const std::string&)> sink, bool log_neck)
    : inner_(inner), sink_(std::move(sink)), log_neck_(log_neck) {}

void DryRunRobot::emit(const std::string& line) {
  ++commands_;
  log::info("dry-run: {}", line);
  if (sink_) sink_(line);
}

void DryRunRobot::command_neck(const Vec2& q, const Vec2& qd) {
  if (log_neck_) {
    ++commands_;
    log::debug("dry-run: neck q=[{:.4f}, {:.4f}] rad qd=[{:.4f}, {:.4f}] rad/s", q[0], q[1], qd[0], qd[1]);
  }
  inner_.command_neck(q, qd);
}

void DryRunRobot::command_arm(const Vec6d& q) {
  emit(fmt::format("arm q=[{:.4f}, {:.4f}, {:.4f}, {:.4f}, {:.4f}, {:.4f}] rad", q[0], q[1], q[2], q[3], q[4], q[5]));
  inner_.command_arm(q);
}

void DryRunRobot::command_gripper(double opening_m) {
  emit(fmt::format("gripper opening={:.4f} m", opening_m));
  inner_.command_gripper(opening_m);
}

void DryRunRobot::command_steps(const std::vector<StepCommand>& steps) {
  std::string s = fmt::format("steps n={}", steps.size());
  for (const auto& st : steps) s += fmt::format(" [length={:.3f} m, r_c={:.3f} m]", st.length_m, st.turn_radius_m);
  emit(s);
  inner_.command_steps(steps);
}

void DryRunRobot::stop_walking() {
  emit("stop walking");
  inner_.stop_walking();
}

}  // namespace vgrasp::control_client

#include "vgrasp/control_client/sim_robot.hpp"

#include <fmt/format.h>

#include "vgrasp/proto/robot_convert.hpp"

namespace vgrasp::control_client {

SimRobot::SimRobot(net::asio::io_context& io, SimRobotOptions options, Handlers handlers)
    : options_(std::move(options)),
      handlers_(std::move(handlers)),
      client_(io, options_.client, net::make_hello(v1::ROLE_CONTROL_CLIENT, options_.name, options_.auth_token),
              net::ReconnectingClient::Handlers{
                  [this](const net::Session::Ptr&) {
                    ++stats_.connections;
                    log::info("robot: connected to the simulator at {}", options_.client.server.to_string());
                    if (handlers_.on_connection) handlers_.on_connection(true);
                  },
                  [this](const net::Session::Ptr&, const v1::Envelope& e, const std::string&) { handle(e); },
                  [this](const std::string& why) {
                    log::warn("robot: disconnected from the simulator: {}", why);
                    if (handlers_.on_connection) handlers_.on_connection(false);
                  },
                  {}}) {}

void SimRobot::start() { client_.start(); }
void SimRobot::stop() { client_.stop(); }

bool SimRobot::connected() const { return client_.session() && client_.session()->ready(); }

bool SimRobot::send(const v1::Envelope& e) {
  auto s = client_.session();
  if (!s || !s->ready() || !s->send(e)) {
    ++stats_.commands_dropped;
    warnings_.warn("not connected", "robot: not connected to the simulator, command dropped");
    return false;
  }
  ++stats_.commands_sent;
  return true;
}

void SimRobot::command_neck(const Vec2& q, const Vec2& qd) {
  v1::Envelope e;
  auto* n = e.mutable_robot_command()->mutable_neck();
  n->add_q_rad(q[0]);
  n->add_q_rad(q[1]);
  n->add_qd_rad_s(qd[0]);
  n->add_qd_rad_s(qd[1]);
  send(e);
}

void SimRobot::command_arm(const Vec6d& q) {
  v1::Envelope e;
  auto* a = e.mutable_robot_command()->mutable_arm();
  for (int i = 0; i < 6; ++i) a->add_q_rad(q[i]);
  send(e);
}

void SimRobot::command_gripper(double opening_m) {
  v1::Envelope e;
  e.mutable_robot_command()->mutable_gripper()->set_opening_m(opening_m);
  send(e);
}

void SimRobot::command_steps(const std::vector<StepCommand>& steps) {
  // A robot of protocol 1.2 or older would ignore lateral_m and refuse a negative length:
  // stop instead of sending a step it would walk differently.
  if (auto session = client_.session(); session && session->ready() && session->peer_hello().protocol_minor() < 3)
    for (const auto& st : steps)
      if (st.length_m < 0 || st.lateral_m != 0) {
        ++stats_.commands_dropped;
        warnings_.warn("old protocol", fmt::format("robot: the robot speaks protocol 1.{}: back and side steps need 1.3; "
                                                   "step dropped, stop walking", session->peer_hello().protocol_minor()));
        return stop_walking();
      }
  v1::Envelope e;
  auto* s = e.mutable_robot_command()->mutable_steps();
  for (const auto& st : steps) proto::to_proto(st, *s->add_steps());
  send(e);
}

void SimRobot::stop_walking() {
  v1::Envelope e;
  e.mutable_robot_command()->mutable_stop_walking();
  send(e);
}

bool SimRobot::advance(double dt_s) {
  v1::Envelope e;
  e.mutable_sim_advance()->set_dt_s(dt_s);
  return send(e);
}

void SimRobot::report_behaviour(const std::string& state, const std::string& reason, bool final) {
  v1::Envelope e;
  auto* r = e.mutable_behaviour_report();
  r->set_state(state);
  r->set_reason(reason.substr(0, 4096));
  r->set_final(final);
  send(e);
}

void SimRobot::handle(const v1::Envelope& e) {
  switch (e.payload_case()) {
    case v1::Envelope::kRobotState: {
      const std::string problem = proto::validate(e.robot_state());
      if (!problem.empty()) {
        ++stats_.invalid;
        warnings_.warn("invalid RobotState", "robot: RobotState dropped: " + problem);
        return;
      }
      state_ = proto::from_proto(e.robot_state());
      last_frame_time_s_ = e.robot_state().last_frame_time_s();
      ++stats_.states;
      if (handlers_.on_state) handlers_.on_state(state_);
      return;
    }
    case v1::Envelope::kSimOutcome:
      outcome_ = e.sim_outcome();
      if (handlers_.on_outcome) handlers_.on_outcome(e.sim_outcome());
      return;
    case v1::Envelope::kError:
      warnings_.warn("simulator error", "robot: the simulator reports: " + e.error().message());
      return;
    default:
      return;
  }
}

}  // namespace vgrasp::control_client

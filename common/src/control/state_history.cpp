#include "vgrasp/control/state_history.hpp"

#include <algorithm>

#include <Eigen/Geometry>

namespace vgrasp::control {

void RobotStateHistory::record(const RobotState& rs) {
  if (!states_.empty() && rs.t_s <= states_.back().t_s) return;
  states_.push_back(rs);
  while (states_.size() > 2 && states_.back().t_s - states_.front().t_s > span_s_) states_.pop_front();
}

RobotState RobotStateHistory::at(double t_s) const {
  if (t_s <= states_.front().t_s) return states_.front();
  if (t_s >= states_.back().t_s) return states_.back();
  const auto after = std::lower_bound(states_.begin(), states_.end(), t_s,
                                      [](const RobotState& s, double t) { return s.t_s < t; });
  const RobotState& b = *after;
  const RobotState& a = *(after - 1);
  const double w = (t_s - a.t_s) / (b.t_s - a.t_s);
  RobotState r = w < 0.5 ? a : b;  // discrete fields from the nearer one
  r.t_s = t_s;
  r.q_neck = a.q_neck + w * (b.q_neck - a.q_neck);
  r.qd_neck = a.qd_neck + w * (b.qd_neck - a.qd_neck);
  r.q_arm = a.q_arm + w * (b.q_arm - a.q_arm);
  r.gripper_opening_m = a.gripper_opening_m + w * (b.gripper_opening_m - a.gripper_opening_m);
  const Eigen::Quaterniond qa(a.X_WB.linear()), qb(b.X_WB.linear());
  r.X_WB.linear() = qa.slerp(w, qb).toRotationMatrix();
  r.X_WB.translation() = a.X_WB.translation() + w * (b.X_WB.translation() - a.X_WB.translation());
  return r;
}

}  // namespace vgrasp::control

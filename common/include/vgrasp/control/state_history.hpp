#pragma once
// The robot's recent states, to ask where it was when a camera frame was captured: an
// observation arrives after its capture (exposure, transfer, processing), and while
// the neck turns or the pelvis sways the camera it came from is not where the camera
// is now. Joint angles are interpolated linearly between the recorded states around
// the time asked, the pelvis pose by position and rotation (slerp); before the oldest
// record the oldest is returned, after the newest the newest. Pure, no clock.
#include <deque>

#include "vgrasp/control/robot_model.hpp"

namespace vgrasp::control {

class RobotStateHistory {
 public:
  explicit RobotStateHistory(double span_s = 2.0) : span_s_(span_s) {}

  /// Adds a state; states at or before the newest recorded time are ignored.
  void record(const RobotState& rs);
  bool empty() const { return states_.empty(); }
  /// The state at `t_s` (see above); precondition: !empty().
  RobotState at(double t_s) const;

 private:
  double span_s_;
  std::deque<RobotState> states_;
};

}  // namespace vgrasp::control

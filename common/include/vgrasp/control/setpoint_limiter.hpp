#pragma once
// Joint position setpoints limited in speed and acceleration: whatever target it is
// given, the setpoint it streams moves each joint at most at its speed limit, changes
// that speed at most at its acceleration limit, and brakes in time to stop on the
// target (a trapezoidal profile per joint, replanned whenever the target changes).
// The safety layer streams these to the robot instead of the behaviour's raw targets,
// so a jump in a command (a bug, a far IK branch, a forged pose) becomes a motion the
// joints can follow. A limit of 0 means unlimited. Pure, no clock of its own.
#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace vgrasp::control {

template <int N>
class SetpointLimiter {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;

  SetpointLimiter(const Vec& max_velocity, const Vec& max_acceleration)
      : v_max_(max_velocity), a_max_(max_acceleration) {}

  bool started() const { return started_; }
  /// Starts (or restarts) from rest at `q`, time `t_s`.
  void reset(const Vec& q, double t_s) {
    setpoint_ = target_ = q;
    velocity_.setZero();
    t_ = t_s;
    started_ = true;
  }
  void set_target(const Vec& q) { target_ = q; }
  /// Aims at where each joint comes to rest braking at its acceleration limit now.
  void brake() {
    for (int i = 0; i < N; ++i) {
      const double v = velocity_[i];
      target_[i] = setpoint_[i] + (a_max_[i] > 0 ? v * std::abs(v) / (2.0 * a_max_[i]) : 0.0);
    }
  }
  /// Moves the setpoint on to time `t_s` (earlier times are ignored) and returns it.
  const Vec& advance(double t_s) {
    const double dt = std::min(t_s - t_, 0.1);  // a long gap is not a licence to jump
    if (!(dt > 0)) return setpoint_;
    t_ = t_s;
    for (int i = 0; i < N; ++i) {
      const double e = target_[i] - setpoint_[i];
      const double v_lim = v_max_[i] > 0 ? v_max_[i] : std::abs(e) / dt;
      const double a = a_max_[i];
      // The fastest speed from which the joint can still stop on the target braking at
      // `a` tick by tick: v·dt + (v − a·dt)·dt + ... = v²/(2a) + v·dt/2 <= |e|.
      const double v_stop =
          a > 0 ? a * (std::sqrt(0.25 * dt * dt + 2.0 * std::abs(e) / a) - 0.5 * dt) : v_lim;
      const double v_want = std::copysign(std::min({v_lim, v_stop, std::abs(e) / dt}), e);
      double v = v_want;
      if (a > 0) v = std::clamp(v_want, velocity_[i] - a * dt, velocity_[i] + a * dt);
      double step = v * dt;
      if ((e >= 0 && step > e) || (e <= 0 && step < e)) step = e;  // never past the target
      setpoint_[i] += step;
      velocity_[i] = step / dt;
    }
    return setpoint_;
  }
  const Vec& setpoint() const { return setpoint_; }
  const Vec& velocity() const { return velocity_; }
  const Vec& target() const { return target_; }
  bool at_target() const { return setpoint_ == target_; }

 private:
  Vec v_max_, a_max_;
  Vec setpoint_ = Vec::Zero(), target_ = Vec::Zero(), velocity_ = Vec::Zero();
  double t_ = 0.0;
  bool started_ = false;
};

}  // namespace vgrasp::control

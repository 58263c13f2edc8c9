#pragma once
// The pelvis's attitude from its IMU, and a fall detector on it.
//
// AttitudeFilter: the explicit complementary filter of Mahony, Hamel and Pflimlin
// ("Nonlinear complementary filters on the special orthogonal group", IEEE TAC 53(5),
// 2008) with one reference direction, gravity. The gyro is integrated on SO(3); the
// accelerometer's specific force f_B (at rest: the world's up in the body frame, times g)
// corrects the drift of the tilt:
//     omega_corr = k_P (v x v_hat),  v = f_B / |f_B|,  v_hat = R_WB^T e_z,
//     R_WB <- R_WB exp((omega_gyro - b + omega_corr) dt),   b <- b - k_I omega_corr dt,
// so the tilt follows the gyro on short time scales and the accelerometer's mean on long
// ones (time constant 1 / k_P). Gravity says nothing of the heading: the filter's yaw is the
// gyro's alone (the leg odometry owns the heading). The accelerometer is left out while |f_B|
// is more than accel_tolerance away from g (a foot impact, a fall), the gyro carries on.
// A walking pelvis accelerates (the LIPM's sway, c_ddot = g / z_c (c - p), about 1 m/s^2 at
// the thesis's gait): taken for gravity, that tilts the estimate by about
// atan(a / g) k_P / omega_sway (2 degrees at k_P = 1/s). Where the robot knows its own
// acceleration (the walking reference's CoM acceleration) it passes it in and the filter
// subtracts it: v = (f_B - R_WB^T a_W) / |...|.
//
// FallDetector: whether the pelvis is falling, from the filter's tilt (the angle between the
// pelvis's z axis and the world's up) and the tilt's rate, taken from the gyro:
//     falling when tilt > max_tilt, or tilt > onset_tilt while tilting away faster than
//     onset_rate.
// The thresholds are set from the physics (docs/simulator.md#physics): walking and the
// 100 N pushes stay under 1 degree; a fall passes 5 degrees tilting at tens of degrees per
// second, well before the pelvis is down. Latched: a fallen robot stays fallen until reset.
// Pure math, no I/O.
#include <optional>
#include <string>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

struct AttitudeOptions {
  double gravity_gain_per_s = 0.3;   ///< k_P
  double bias_gain_per_s2 = 0.01;    ///< k_I: 0 = no gyro bias estimate
  double accel_tolerance = 0.15;     ///< the accelerometer is used while | |f| / g - 1 | is below this
  double gravity_m_s2 = 9.81;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class AttitudeFilter {
 public:
  explicit AttitudeFilter(AttitudeOptions options = {});
  /// Starts from a known attitude (gyro bias zero).
  void reset(const Mat3& R_WB);
  /// One IMU sample: gyro (rad/s) and accelerometer specific force (m/s^2), both in the
  /// body frame, over dt seconds, and the body's own linear acceleration in W where the robot
  /// knows it (m/s^2; zero: unknown). Non-finite samples are skipped.
  void update(const Vec3& gyro_B, const Vec3& accel_B, double dt, const Vec3& a_W_known = Vec3::Zero());

  Mat3 R_WB() const { return q_.toRotationMatrix(); }
  /// Gravity's direction (unit) in the body frame: (0, 0, -1) when upright.
  Vec3 down_B() const { return -(q_.conjugate() * Vec3::UnitZ()); }
  /// Angle between the body's z axis and the world's up (rad).
  double tilt_rad() const;
  const Vec3& gyro_bias() const { return bias_; }
  /// Whether the last update used the accelerometer.
  bool accelerometer_used() const { return accel_used_; }

 private:
  AttitudeOptions o_;
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  Vec3 bias_ = Vec3::Zero();
  bool accel_used_ = false;
};

/// Angle (rad) between the body's z axis and the world's up, from gravity's direction in the
/// body frame, and its rate (rad/s, > 0 tilting away) under the body rate omega_B.
double tilt_from_down(const Vec3& down_B);
double tilt_rate(const Vec3& down_B, const Vec3& omega_B);

struct FallDetectorOptions {
  double max_tilt_rad = 0.21;        ///< 12 degrees: falling, whatever the rate
  double onset_tilt_rad = 0.087;     ///< 5 degrees ...
  double onset_rate_rad_s = 0.35;    ///< ... and tilting away faster than 20 degrees/s
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class FallDetector {
 public:
  explicit FallDetector(FallDetectorOptions options = {});
  /// One sample at robot time t_s: gravity's direction in the pelvis frame (the attitude
  /// filter's) and the gyro. Returns true once a fall is detected (and from then on).
  bool update(double t_s, const Vec3& down_B, const Vec3& gyro_B);
  bool fallen() const { return detected_at_s_.has_value(); }
  /// When and why (tilt and rate at detection); empty until detected.
  std::optional<double> detected_at_s() const { return detected_at_s_; }
  const std::string& reason() const { return reason_; }
  double max_tilt_seen_rad() const { return max_tilt_; }
  void reset();

 private:
  FallDetectorOptions o_;
  std::optional<double> detected_at_s_;
  std::string reason_;
  double max_tilt_ = 0.0;
};

}  // namespace vgrasp::control

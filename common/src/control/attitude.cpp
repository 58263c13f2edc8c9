// Attitude filter and fall detector (see attitude.hpp).
#include "vgrasp/control/attitude.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace vgrasp::control {

namespace {

void need(bool ok, const char* type, const char* field, double v, const char* what) {
  if (!ok) throw std::invalid_argument(std::string(type) + "." + field + " = " + std::to_string(v) + ": expected " + what);
}

std::string format(const char* f, double a, double b, double c = 0, double d = 0) {
  char buf[200];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

constexpr double kRadToDeg = 57.29577951308232;

}  // namespace

void AttitudeOptions::validate() const {
  need(gravity_gain_per_s >= 0 && std::isfinite(gravity_gain_per_s), "AttitudeOptions", "gravity_gain_per_s",
       gravity_gain_per_s, ">= 0");
  need(bias_gain_per_s2 >= 0 && std::isfinite(bias_gain_per_s2), "AttitudeOptions", "bias_gain_per_s2", bias_gain_per_s2,
       ">= 0");
  need(accel_tolerance > 0 && accel_tolerance < 1, "AttitudeOptions", "accel_tolerance", accel_tolerance, "in (0, 1)");
  need(gravity_m_s2 > 0 && std::isfinite(gravity_m_s2), "AttitudeOptions", "gravity_m_s2", gravity_m_s2, "> 0");
}

AttitudeFilter::AttitudeFilter(AttitudeOptions options) : o_(options) { o_.validate(); }

void AttitudeFilter::reset(const Mat3& R_WB) {
  q_ = Eigen::Quaterniond(R_WB).normalized();
  bias_.setZero();
  accel_used_ = false;
}

void AttitudeFilter::update(const Vec3& gyro_B, const Vec3& accel_B, double dt, const Vec3& a_W_known) {
  if (!(dt > 0) || !gyro_B.allFinite() || !accel_B.allFinite() || !a_W_known.allFinite()) return;
  Vec3 omega = gyro_B - bias_;
  const Vec3 gravity_B = accel_B - q_.conjugate() * a_W_known;  // the specific force of gravity alone
  const double f = gravity_B.norm();
  accel_used_ = f > 0 && std::abs(f / o_.gravity_m_s2 - 1.0) < o_.accel_tolerance;
  if (accel_used_) {
    const Vec3 v = gravity_B / f;                       // measured up, body frame
    const Vec3 v_hat = q_.conjugate() * Vec3::UnitZ();  // estimated up, body frame
    const Vec3 correction = v.cross(v_hat);
    omega += o_.gravity_gain_per_s * correction;
    bias_ -= o_.bias_gain_per_s2 * correction * dt;
  }
  const Vec3 phi = omega * dt;
  const double angle = phi.norm();
  if (angle > 0) q_ = (q_ * Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle))).normalized();
}

double AttitudeFilter::tilt_rad() const { return tilt_from_down(down_B()); }

double tilt_from_down(const Vec3& down_B) {
  const double n = down_B.norm();
  if (!(n > 0)) return 0.0;
  return std::acos(std::clamp(-down_B.z() / n, -1.0, 1.0));
}

double tilt_rate(const Vec3& down_B, const Vec3& omega_B) {
  // The world's up in the body frame, u, moves as u_dot = u x omega; tilt = acos(u_z).
  const double n = down_B.norm();
  if (!(n > 0)) return 0.0;
  const Vec3 up = -down_B / n;
  const double s = std::sqrt(std::max(0.0, 1.0 - up.z() * up.z()));
  if (s < 1e-9) return 0.0;
  return -up.cross(omega_B).z() / s;
}

void FallDetectorOptions::validate() const {
  need(max_tilt_rad > 0 && max_tilt_rad < M_PI / 2, "FallDetectorOptions", "max_tilt_rad", max_tilt_rad, "in (0, pi/2)");
  need(onset_tilt_rad > 0 && onset_tilt_rad <= max_tilt_rad, "FallDetectorOptions", "onset_tilt_rad", onset_tilt_rad,
       "in (0, max_tilt_rad]");
  need(onset_rate_rad_s > 0 && std::isfinite(onset_rate_rad_s), "FallDetectorOptions", "onset_rate_rad_s",
       onset_rate_rad_s, "> 0");
}

FallDetector::FallDetector(FallDetectorOptions options) : o_(options) { o_.validate(); }

bool FallDetector::update(double t_s, const Vec3& down_B, const Vec3& gyro_B) {
  if (detected_at_s_) return true;
  if (!down_B.allFinite() || !gyro_B.allFinite()) return false;
  const double tilt = tilt_from_down(down_B), rate = tilt_rate(down_B, gyro_B);
  max_tilt_ = std::max(max_tilt_, tilt);
  if (tilt > o_.max_tilt_rad)
    reason_ = format("pelvis tilted %.1f deg (limit %.1f)", tilt * kRadToDeg, o_.max_tilt_rad * kRadToDeg);
  else if (tilt > o_.onset_tilt_rad && rate > o_.onset_rate_rad_s)
    reason_ = format("pelvis tilted %.1f deg and tilting away at %.0f deg/s (limits %.1f deg, %.0f deg/s)",
                          tilt * kRadToDeg, rate * kRadToDeg, o_.onset_tilt_rad * kRadToDeg,
                          o_.onset_rate_rad_s * kRadToDeg);
  else
    return false;
  detected_at_s_ = t_s;
  return true;
}

void FallDetector::reset() {
  detected_at_s_.reset();
  reason_.clear();
  max_tilt_ = 0.0;
}

}  // namespace vgrasp::control

// The attitude filter on synthetic IMU samples from a known motion (the gyro the body
// rate, the accelerometer R_WB^T (a_W + g e_z)), and the fall detector on tilts whose
// rate is known. The expected values come from the motion, never from the filter.
#include "vgrasp/control/attitude.hpp"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

namespace vgrasp::control {
namespace {

constexpr double kG = 9.81;
constexpr double kDeg = M_PI / 180.0;

Mat3 rot(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

Vec3 specific_force_B(const Mat3& R_WB, const Vec3& a_W) { return R_WB.transpose() * (a_W + Vec3(0, 0, kG)); }

double angle_between(const Mat3& a, const Mat3& b) { return Eigen::AngleAxisd(a.transpose() * b).angle(); }

double tilt_of(const Mat3& R_WB) { return std::acos(std::clamp(R_WB(2, 2), -1.0, 1.0)); }

TEST(AttitudeFilter, AStartingTiltErrorDecaysAtTheGravityGain) {
  // At rest, tilted 10 degrees about an oblique axis; the filter starts upright.
  const Mat3 R = rot(Vec3(1, 2, 0), 10 * kDeg);
  AttitudeOptions o;
  o.gravity_gain_per_s = 1.0;
  o.bias_gain_per_s2 = 0.0;  // the proportional part alone
  AttitudeFilter f(o);
  f.reset(Mat3::Identity());
  const double dt = 0.005;
  for (int i = 0; i < 200; ++i) f.update(Vec3::Zero(), specific_force_B(R, Vec3::Zero()), dt);
  // After 1 s of 1/s gain the error is about e^-1 of its start (small-angle: exactly).
  EXPECT_NEAR(std::abs(f.tilt_rad() - tilt_of(R)) / (10 * kDeg), std::exp(-1.0), 0.03);
  for (int i = 0; i < 2000; ++i) f.update(Vec3::Zero(), specific_force_B(R, Vec3::Zero()), dt);
  EXPECT_NEAR(f.tilt_rad(), 10 * kDeg, 1e-4);
  EXPECT_LT((f.down_B() - R.transpose() * Vec3(0, 0, -1)).norm(), 1e-4);
  EXPECT_TRUE(f.accelerometer_used());
}

TEST(AttitudeFilter, FollowsAFastRotationOnTheGyroAndTheHeadingDoesNotTilt) {
  // Roll and pitch swinging +-8 degrees at 2 Hz while turning at 30 deg/s about the world's z:
  // the body rate is differentiated from the known attitude (the gyro), the accelerometer is
  // consistent. The filter must track it to within integration error.
  auto R_at = [](double t) {
    return Mat3(rot(Vec3::UnitZ(), 30 * kDeg * t) * rot(Vec3::UnitX(), 8 * kDeg * std::sin(4 * M_PI * t)) *
                rot(Vec3::UnitY(), 8 * kDeg * std::cos(4 * M_PI * t)));
  };
  AttitudeFilter f;
  f.reset(R_at(0));
  const double dt = 0.002;
  double worst = 0, worst_tilt = 0;
  for (int i = 0; i < 2500; ++i) {
    const double t = i * dt;
    const Mat3 R0 = R_at(t), R1 = R_at(t + dt);
    const Vec3 omega_B = Eigen::AngleAxisd(R0.transpose() * R1).angle() * Eigen::AngleAxisd(R0.transpose() * R1).axis() / dt;
    f.update(omega_B, specific_force_B(R0, Vec3::Zero()), dt);  // the sample at the interval's start
    worst = std::max(worst, angle_between(f.R_WB(), R1));
    worst_tilt = std::max(worst_tilt, std::abs(f.tilt_rad() - tilt_of(R1)));
  }
  EXPECT_LT(worst, 0.01 * kDeg);
  EXPECT_LT(worst_tilt, 0.01 * kDeg);
}

TEST(AttitudeFilter, AGyroBiasIsBoundedByTheGainAndLearnedWithTheIntegralGain) {
  // Upright at rest, the gyro reads 0.01 rad/s about x. Gyro alone: the tilt grows 0.01 rad/s;
  // with k_P the error settles at bias / k_P; with k_I the bias is estimated and the error vanishes.
  const Vec3 bias(0.01, 0, 0);
  const double dt = 0.005;
  auto run = [&](double kp, double ki, double seconds) {
    AttitudeOptions o;
    o.gravity_gain_per_s = kp;
    o.bias_gain_per_s2 = ki;
    AttitudeFilter f(o);
    f.reset(Mat3::Identity());
    for (int i = 0; i < static_cast<int>(seconds / dt); ++i) f.update(bias, Vec3(0, 0, kG), dt);
    return f;
  };
  EXPECT_NEAR(run(0.0, 0.0, 10.0).tilt_rad(), 0.1, 1e-3);
  EXPECT_NEAR(run(1.0, 0.0, 20.0).tilt_rad(), 0.01, 2e-4);
  const AttitudeFilter learned = run(1.0, 0.3, 60.0);
  EXPECT_LT(learned.tilt_rad(), 1e-4);
  EXPECT_NEAR(learned.gyro_bias().x(), 0.01, 1e-4);
}

/// Upright, the pelvis swaying sideways +-1 m/s^2 at 1 Hz (a walking gait's sway) for 10 s:
/// the largest tilt the filter shows after 3 s, with gain k_P and the robot's own acceleration
/// passed in scaled by `known` (0: unknown).
double worst_sway_tilt(double kp, double known) {
  AttitudeOptions o;
  o.gravity_gain_per_s = kp;
  AttitudeFilter f(o);
  f.reset(Mat3::Identity());
  double worst = 0;
  const double dt = 0.005;
  for (int i = 0; i < 2000; ++i) {
    const double t = i * dt;
    const Vec3 a(0, std::sin(2 * M_PI * t), 0);
    f.update(Vec3::Zero(), specific_force_B(Mat3::Identity(), a), dt, known * a);
    if (t > 3) worst = std::max(worst, f.tilt_rad());
  }
  return worst;
}

TEST(AttitudeFilter, SwayAccelerationBiasesTheTiltOnlyAsTheGainLetsIt) {
  // The accelerometer's direction swings +-5.8 degrees; the filter at k_P = 1/s only by about
  // atan(a / g) k_P / omega = 0.9 degrees; a gain ten times higher follows the sway.
  const double slow = worst_sway_tilt(1.0, 0.0), fast = worst_sway_tilt(10.0, 0.0);
  EXPECT_GT(slow, 0.6 * kDeg);
  EXPECT_LT(slow, 1.0 * kDeg);
  EXPECT_GT(fast, 4.0 * kDeg);
}

TEST(AttitudeFilter, AKnownAccelerationIsNotTakenForTilt) {
  // The same sway with the robot's own acceleration passed in (off by 20 %: a reference,
  // not the truth): the bias shrinks to the unknown part's.
  const double worst = worst_sway_tilt(1.0, 0.8);
  EXPECT_LT(worst, 0.2 * kDeg);
  EXPECT_GT(worst, 0.1 * kDeg);  // a fifth of the 0.91 degrees
}

TEST(AttitudeFilter, AnImpactIsNotTakenForGravity) {
  // A 1.5 g spike sideways for 50 ms while upright and still: left out, the tilt stays zero;
  // with a tolerance wide enough to take it, it would pull the tilt.
  for (const double tol : {0.15, 0.99}) {
    AttitudeOptions o;
    o.accel_tolerance = tol;
    o.gravity_gain_per_s = 5.0;
    AttitudeFilter f(o);
    f.reset(Mat3::Identity());
    for (int i = 0; i < 10; ++i) f.update(Vec3::Zero(), Vec3(1.5 * kG, 0, kG), 0.005);
    if (tol < 0.5) {
      EXPECT_FALSE(f.accelerometer_used());
      EXPECT_LT(f.tilt_rad(), 1e-12);
    } else {
      EXPECT_GT(f.tilt_rad(), 5 * kDeg);
    }
  }
}

TEST(TiltRate, MatchesTheDifferencesOfTheTilt) {
  // A body tipping about an oblique axis while yawing: tilt_rate from the gyro against the
  // numerical derivative of the tilt of the known attitude.
  auto R_at = [](double t) { return Mat3(rot(Vec3::UnitZ(), 0.5 * t) * rot(Vec3(1, -0.5, 0), 0.1 + 0.8 * t * t)); };
  const double dt = 1e-5;
  for (const double t : {0.1, 0.4, 0.7}) {
    const Mat3 R0 = R_at(t), R1 = R_at(t + dt);
    const Eigen::AngleAxisd d(R0.transpose() * R1);
    const Vec3 omega_B = d.angle() * d.axis() / dt;
    const double numeric = (tilt_of(R1) - tilt_of(R0)) / dt;
    EXPECT_NEAR(tilt_rate(R0.transpose() * Vec3(0, 0, -1), omega_B), numeric, 1e-3 * std::abs(numeric) + 1e-4) << t;
  }
  EXPECT_EQ(tilt_rate(Vec3(0, 0, -1), Vec3(1, 1, 1)), 0.0);  // upright: no direction to tilt in
}

TEST(FallDetector, ASlowLeanBelowTheLimitIsNotAFallAFastOneIs) {
  FallDetectorOptions o;  // 12 degrees; 5 degrees at 20 deg/s
  auto lean = [&](double rate_deg_s, double until_deg) {
    FallDetector d(o);
    const double dt = 0.01;
    for (double t = 0, a = 0; a < until_deg * kDeg; t += dt, a += rate_deg_s * kDeg * dt) {
      const Mat3 R = rot(Vec3::UnitY(), a);
      if (d.update(t, R.transpose() * Vec3(0, 0, -1), Vec3(0, rate_deg_s * kDeg, 0))) return a / kDeg;
    }
    return -1.0;
  };
  EXPECT_LT(lean(10.0, 11.5), 0.0);             // a slow lean to 11.5 degrees: not falling
  EXPECT_NEAR(lean(10.0, 20.0), 12.0, 0.2);     // past 12 degrees: falling
  EXPECT_NEAR(lean(60.0, 20.0), 5.0, 0.7);      // fast: falling from 5 degrees
  EXPECT_NEAR(lean(15.0, 20.0), 12.0, 0.2);  // 15 deg/s: under the onset rate
}

TEST(FallDetector, RecoveringFromATiltIsNotFallingAndAFallIsLatched) {
  FallDetector d;
  // 8 degrees, swinging back upright at 40 deg/s: rate negative, not a fall.
  const Mat3 R = rot(Vec3::UnitX(), 8 * kDeg);
  EXPECT_FALSE(d.update(0.0, R.transpose() * Vec3(0, 0, -1), Vec3(-40 * kDeg, 0, 0)));
  EXPECT_NEAR(d.max_tilt_seen_rad(), 8 * kDeg, 1e-9);
  EXPECT_TRUE(d.update(0.1, R.transpose() * Vec3(0, 0, -1), Vec3(40 * kDeg, 0, 0)));
  EXPECT_EQ(*d.detected_at_s(), 0.1);
  EXPECT_NE(d.reason().find("8.0 deg"), std::string::npos) << d.reason();
  EXPECT_TRUE(d.update(0.2, Vec3(0, 0, -1), Vec3::Zero()));  // upright again: still fallen
  d.reset();
  EXPECT_FALSE(d.fallen());
  FallDetectorOptions bad;
  bad.onset_tilt_rad = 0.5;  // above max_tilt_rad
  EXPECT_THROW(FallDetector{bad}, std::invalid_argument);
  AttitudeOptions bad_a;
  bad_a.accel_tolerance = 0;
  EXPECT_THROW(AttitudeFilter{bad_a}, std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::control

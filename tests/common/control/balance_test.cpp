// The balance stabiliser's laws on constructed measurements (its effect on a walking robot
// is measured under physics in tests/sim_physics/physics_walk_test.cpp):
//  * DCM feedback: a pelvis held off its command by e gives p_d = p_ref + (1 + k/omega) e,
//    limited to max_zmp_offset_m; no error, no offset.
//  * Foot damping: a loaded sole whose centre of pressure is ahead of (left of) the desired
//    one raises its toes (its +y edge) at fz * error / D and settles at fz * error * T / D;
//    an unloaded sole's offsets decay with T_recover; offsets stay within max_foot_tilt_rad.
//  * Distribution: in single support the desired centre of pressure is p_d clamped into the
//    sole (minus the margin); in double support it is split along the line between the soles.
//  * Force difference: the left sole carrying less than its share is lowered and the right
//    raised.
#include "vgrasp/control/balance.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace vgrasp::control {
namespace {

constexpr double kZc = 0.78, kG = 9.81, kLength = 0.24, kWidth = 0.15, kDt = 0.005;

Pose sole_at(double x, double y) { return Pose(Eigen::Translation3d(x, y, 0.0)); }

BalanceInput standing_on_both(double fz_right, double fz_left) {
  BalanceInput in;
  in.phase = SupportPhase::kDouble;
  in.soles[0].X_WF = sole_at(0.0, -0.1);
  in.soles[1].X_WF = sole_at(0.0, 0.1);
  in.soles[0].fz_n = fz_right;
  in.soles[1].fz_n = fz_left;
  return in;
}

TEST(Balance, DcmFeedbackMovesTheDesiredZmpByTheErrorTimesOnePlusKOverOmega) {
  BalanceOptions o;
  o.dcm_gain_per_s = 3.0;
  o.max_zmp_offset_m = 1.0;
  BalanceStabiliser s(kZc, kG, kLength, kWidth, o);
  BalanceInput in = standing_on_both(560, 560);
  in.zmp_ref = Vec2(0.02, 0.0);
  in.pelvis_error_m = Vec2(0.01, -0.004);
  for (int i = 0; i < 50; ++i) s.update(in, kDt);  // constant error: its rate filtered to zero
  const double gain = 1.0 + 3.0 / std::sqrt(kG / kZc);
  EXPECT_NEAR(s.output().zmp_desired.x(), 0.02 + gain * 0.01, 1e-6);
  EXPECT_NEAR(s.output().zmp_desired.y(), -gain * 0.004, 1e-6);

  // A moving error adds its rate over omega; the offset is limited.
  BalanceOptions lim = o;
  lim.max_zmp_offset_m = 0.02;
  BalanceStabiliser t(kZc, kG, kLength, kWidth, lim);
  in.pelvis_error_m = Vec2(0.05, 0.0);
  t.update(in, kDt);
  EXPECT_NEAR((t.output().zmp_desired - in.zmp_ref).norm(), 0.02, 1e-9);

  BalanceStabiliser u(kZc, kG, kLength, kWidth, o);
  in.pelvis_error_m = Vec2::Zero();
  u.update(in, kDt);
  EXPECT_NEAR((u.output().zmp_desired - in.zmp_ref).norm(), 0.0, 1e-12);
}

TEST(Balance, ALoadedSoleYieldsToItsMomentErrorAndAnUnloadedOneReturns) {
  BalanceOptions o;
  o.dcm_gain_per_s = 0.0;
  o.damping_n_m_s = 700.0;
  o.force_gain_m_per_n_s = 0.0;
  BalanceStabiliser s(kZc, kG, kLength, kWidth, o);
  // Single support on the right sole; the ZMP reference at its centre; the measured centre
  // of pressure 20 mm ahead and 10 mm to the left of it.
  BalanceInput in;
  in.phase = SupportPhase::kRightSupport;
  in.zmp_ref = Vec2(0.0, -0.1);
  in.soles[0].X_WF = sole_at(0.0, -0.1);
  in.soles[0].fz_n = 1100.0;
  in.soles[0].cop_F = Vec2(0.02, 0.01);
  in.soles[1].X_WF = sole_at(0.1, 0.1);
  in.soles[1].fz_n = 0.0;
  s.update(in, kDt);
  const Vec2 tilt = s.output().foot_tilt_rad[0];
  EXPECT_NEAR(tilt.y(), -1100.0 * 0.02 / 700.0 * kDt, 1e-9) << "toes up";
  EXPECT_NEAR(tilt.x(), 1100.0 * 0.01 / 700.0 * kDt, 1e-9) << "the +y edge up";
  EXPECT_EQ(s.output().foot_tilt_rad[1], Vec2::Zero());
  // Held, the damper and its return settle where they balance: fz * error * T / D.
  for (int i = 0; i < 2000; ++i) s.update(in, kDt);
  const double settled = -1100.0 * 0.02 * o.recovery_time_s / 700.0;
  EXPECT_NEAR(s.output().foot_tilt_rad[0].y(), settled, 1e-6);
  // Unloaded, it decays with T_recover: after T, to about 1/e.
  in.soles[0].fz_n = 0.0;
  in.phase = SupportPhase::kLeftSupport;
  in.soles[1].fz_n = 1100.0;
  const int n = static_cast<int>(std::lround(o.recovery_time_s / kDt));
  for (int i = 0; i < n; ++i) s.update(in, kDt);
  EXPECT_NEAR(s.output().foot_tilt_rad[0].y(), settled * std::exp(-1.0), 0.02 * std::abs(settled));
  // A softer damper and a centre of pressure at the sole's toe edge, held: the offset would
  // settle at 0.22 rad and stops at its limit.
  BalanceOptions soft = o;
  soft.damping_n_m_s = 300.0;
  BalanceStabiliser big(kZc, kG, kLength, kWidth, soft);
  in.phase = SupportPhase::kRightSupport;
  in.soles[0].fz_n = 1100.0;
  in.soles[1].fz_n = 0.0;
  in.soles[0].cop_F = Vec2(0.12, 0.0);
  for (int i = 0; i < 2000; ++i) big.update(in, kDt);
  EXPECT_NEAR(big.output().foot_tilt_rad[0].y(), -o.max_foot_tilt_rad, 1e-12);
  // No error, no yield.
  BalanceStabiliser quiet(kZc, kG, kLength, kWidth, o);
  in.soles[1].cop_F = Vec2::Zero();
  in.zmp_ref = Vec2(0.1, 0.1);
  quiet.update(in, kDt);
  EXPECT_EQ(quiet.output().foot_tilt_rad[1], Vec2::Zero());
}

TEST(Balance, TheDesiredCentresOfPressureStayInsideTheSoles) {
  BalanceOptions o;
  o.dcm_gain_per_s = 0.0;
  BalanceStabiliser s(kZc, kG, kLength, kWidth, o);
  BalanceInput in;
  in.phase = SupportPhase::kLeftSupport;
  in.soles[1].X_WF = Pose(Eigen::Translation3d(0.3, 0.1, 0.0)) * Pose(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  in.soles[1].fz_n = 1100.0;
  in.zmp_ref = Vec2(0.3 + 0.5, 0.1);  // far ahead in W: to the sole's right in F
  s.update(in, kDt);
  EXPECT_NEAR(s.output().cop_desired_F[1].y(), -(0.5 * kWidth - o.sole_margin_m), 1e-12);
  EXPECT_NEAR(s.output().cop_desired_F[1].x(), 0.0, 1e-12);

  // Double support: a desired ZMP 30 mm ahead of the line between the soles puts both
  // soles' desired centres of pressure 30 mm ahead.
  BalanceStabiliser d(kZc, kG, kLength, kWidth, o);
  BalanceInput both = standing_on_both(560, 560);
  both.zmp_ref = Vec2(0.03, 0.05);
  d.update(both, kDt);
  EXPECT_NEAR(d.output().cop_desired_F[0].x(), 0.03, 1e-12);
  EXPECT_NEAR(d.output().cop_desired_F[1].x(), 0.03, 1e-12);
  EXPECT_NEAR(d.output().cop_desired_F[0].y(), 0.0, 1e-12);
}

TEST(Balance, TheSoleCarryingLessThanItsShareIsLowered) {
  BalanceOptions o;
  o.dcm_gain_per_s = 0.0;
  o.damping_n_m_s = 0.0;
  BalanceStabiliser s(kZc, kG, kLength, kWidth, o);
  // The desired ZMP three quarters of the way to the left sole: it should carry 75 %, carries 50 %.
  BalanceInput in = standing_on_both(560, 560);
  in.zmp_ref = Vec2(0.0, 0.05);
  s.update(in, kDt);
  const double wanted_minus_is = (2 * 0.75 - 1) * 1120.0 - 0.0;
  EXPECT_NEAR(s.output().foot_dz_m[1], -0.5 * o.force_gain_m_per_n_s * wanted_minus_is * kDt * (1 - kDt / o.recovery_time_s), 1e-9)
      << "left lowered";
  EXPECT_GT(s.output().foot_dz_m[0], 0.0) << "right raised";
  for (int i = 0; i < 4000; ++i) s.update(in, kDt);
  EXPECT_LE(std::abs(s.output().foot_dz_m[1]), 0.5 * o.max_foot_height_m + 1e-12);
  // Carrying its share, nothing moves.
  BalanceStabiliser t(kZc, kG, kLength, kWidth, o);
  t.update(standing_on_both(560, 560), kDt);
  EXPECT_NEAR(t.output().foot_dz_m[0], 0.0, 1e-15);
}

TEST(Balance, RejectsBadOptions) {
  BalanceOptions o;
  o.recovery_time_s = 0.0;
  EXPECT_THROW(BalanceStabiliser(kZc, kG, kLength, kWidth, o), std::invalid_argument);
  EXPECT_THROW(BalanceStabiliser(0.0, kG, kLength, kWidth), std::invalid_argument);
  BalanceStabiliser s(kZc, kG, kLength, kWidth);
  EXPECT_THROW(s.update(BalanceInput{}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::control

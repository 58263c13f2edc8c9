#include "vgrasp/control/walking.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "vgrasp/control/leg_ik.hpp"
#include "vgrasp/control/robot_description.hpp"

namespace vgrasp::control {
namespace {

WalkingParams fig_3_10_params() {
  WalkingParams p;  // A = 0.1 m, B = 0.1 m, b = 0.04 m, T = 1 s, tau = 0.2 s (Fig. 3.10); z_c ours
  p.foot_lateral_m = 0.1;
  p.step_length_m = 0.1;
  p.zmp_forward_m = 0.04;
  p.step_period_s = 1.0;
  p.double_support_s = 0.2;
  return p;
}

PathMap turning_path() {
  const double inf = std::numeric_limits<double>::infinity();
  return PathMap({PathSegment{0.3, inf}, PathSegment{0.4, 1.0}, PathSegment{inf, inf}});
}

struct Tracking {
  double rms = 0, max = 0;
  int ticks = 0;
};

Tracking run(WalkingPatternGenerator& g, const FootstepPlan& plan, std::vector<WalkingReference>* log = nullptr) {
  g.reset(plan);
  WalkingReference r;
  Tracking t;
  double sum = 0;
  while (g.next(r)) {
    const double e = (r.p_W_zmp_lipm - r.p_W_zmp_ref).norm();
    sum += e * e;
    t.max = std::max(t.max, e);
    ++t.ticks;
    if (log) log->push_back(r);
  }
  t.rms = std::sqrt(sum / t.ticks);
  return t;
}

TEST(FourierWalking, RecomputedZmpMatchesTheReferenceWithFig310ParametersAndConvergesWithHarmonics) {
  const WalkingParams p = fig_3_10_params();
  const FootstepPlan plan = make_footstep_plan(p, 12);
  const double w2 = p.gravity_m_s2 / p.com_height_m;
  std::printf("Fig. 3.10 parameters (z_c = %.2f m): ZMP p = c - (z_c/g) c_dd of the Fourier CoM vs the reference\n",
              p.com_height_m);
  std::printf("  harmonics   max_x_mm  rms_x_mm   max_y_mm  rms_y_mm\n");
  double prev_rms = 1e9;
  for (int K : {1, 2, 3, 5, 10, 20, 40, 80, 160}) {
    FourierWalkingGenerator g(K);
    g.reset(plan);
    double mx = 0, my = 0, sx = 0, sy = 0;
    int n = 0;
    for (double t = plan.t_first_steady_s; t < plan.t_first_steady_s + 2 * p.step_period_s; t += 0.001, ++n) {
      Vec2 c, cd, cdd;
      g.steady_com(t, c, cd, cdd);
      const Vec2 e = (c - cdd / w2) - g.periodic_zmp(t);
      mx = std::max(mx, std::abs(e.x()));
      my = std::max(my, std::abs(e.y()));
      sx += e.x() * e.x();
      sy += e.y() * e.y();
    }
    const double rms = std::sqrt((sx + sy) / n);
    std::printf("  %9d   %8.3f  %8.3f   %8.3f  %8.3f\n", K, 1e3 * mx, 1e3 * std::sqrt(sx / n), 1e3 * my,
                1e3 * std::sqrt(sy / n));
    EXPECT_LT(rms, prev_rms * 1.0001) << K;
    prev_rms = rms;
    if (K >= 40) {
      EXPECT_LT(std::sqrt(sx / n), 1e-3);
      EXPECT_LT(std::sqrt(sy / n), 1e-3);
    }
  }
}

TEST(FourierWalking, ThesisEq36MatchesTheExactSeriesOfTheLateralZmp) {
  // Eq. (3.6) corresponds to a lateral ZMP that ramps from -A to +A over [-tau, tau].
  const double A = 0.1, T = 1.0, tau = 0.2, w = std::sqrt(9.81 / 0.7);
  const std::vector<double> t = {0, tau, T - tau, T + tau, 2 * T - tau, 2 * T};
  const std::vector<double> v = {0, A, A, -A, -A, 0};
  const FourierSeries f = fourier_of_piecewise_linear(t, v, 15);
  for (int k = 1; k <= 15; ++k) {
    const double W = M_PI * k / T;
    const double exact = f.b[static_cast<std::size_t>(k - 1)] * w * w / (w * w + W * W);
    EXPECT_NEAR(thesis_lateral_coefficient(k, A, T, tau, w), exact, 1e-12) << k;
    EXPECT_NEAR(f.a[static_cast<std::size_t>(k - 1)], 0.0, 1e-12) << k;
  }
}

/// The ZMP recomputed from the generated CoM alone: central differences of p_W_com over the
/// tick, c - (z_c / g) c_dd, against the ZMP reference (interior ticks); `spikes` counts the
/// ticks beyond 5 mm, which are left out of rms.
struct NumericZmp {
  double rms = 0, max = 0;
  int spikes = 0;
};
NumericZmp numeric_zmp(const std::vector<WalkingReference>& log, const WalkingParams& p) {
  NumericZmp t;
  double sum = 0;
  int n = 0;
  for (std::size_t k = 1; k + 1 < log.size(); ++k) {
    const Vec2 c = log[k].p_W_com.head<2>();
    const Vec2 cdd = (log[k + 1].p_W_com.head<2>() - 2.0 * c + log[k - 1].p_W_com.head<2>()) / (p.dt_s * p.dt_s);
    const double e = ((c - (p.com_height_m / p.gravity_m_s2) * cdd) - log[k].p_W_zmp_ref).norm();
    t.max = std::max(t.max, e);
    if (e > 5e-3) {
      ++t.spikes;
      continue;
    }
    sum += e * e;
    ++n;
  }
  t.rms = std::sqrt(sum / n);
  return t;
}

TEST(Walking, TheZmpOfTheGeneratedCoMDifferentiatedNumericallyFollowsTheReference) {
  // Independent of the generators' own accelerations: only their CoM positions, tick by tick,
  // on a straight plan and on one with a 1 m arc between two straight stretches.
  const WalkingParams p = fig_3_10_params();
  for (const bool turning : {false, true}) {
    const FootstepPlan plan = turning ? make_footstep_plan(p, 10, turning_path()) : make_footstep_plan(p, 10);
    PreviewWalkingGenerator preview;
    FourierWalkingGenerator fourier(100, true);
    for (WalkingPatternGenerator* g : {static_cast<WalkingPatternGenerator*>(&preview), static_cast<WalkingPatternGenerator*>(&fourier)}) {
      std::vector<WalkingReference> log;
      const Tracking own = run(*g, plan, &log);
      const NumericZmp numeric = numeric_zmp(log, p);
      std::printf("%s, %s: the ZMP of the CoM differentiated numerically vs the reference: rms %.3f mm, max %.2f mm, "
                  "%d ticks beyond 5 mm (the generator's own ZMP: rms %.3f mm)\n",
                  g->name(), turning ? "with an arc" : "straight", 1e3 * numeric.rms, 1e3 * numeric.max, numeric.spikes,
                  1e3 * own.rms);
      EXPECT_LT(numeric.rms, 1e-3) << g->name();
      // The Fourier CoM is mapped onto the path with its sway: where the path's curvature
      // jumps (the arc's two ends) the swaying CoM's velocity jumps too, for one tick an
      // acceleration its own (analytic) ZMP does not show: about 80 mm of ZMP there. The
      // preview generator plans in the plane and has none.
      const bool fourier_on_arc = turning && g == &fourier;
      EXPECT_EQ(numeric.spikes, fourier_on_arc ? 2 : 0) << g->name();
      if (!fourier_on_arc) {
        EXPECT_LT(numeric.max, 5e-3) << g->name();
      }
    }
  }
}

TEST(ArcMapping, PutsTheStepsOnTheCircleWithTheBodyTangent) {
  for (double rc : {1.5, -2.0}) {
    WalkingParams p = fig_3_10_params();
    const int N = 8;
    const FootstepPlan plan = make_footstep_plan(p, N, PathMap::arc(rc));
    const Vec2 centre(0.0, -rc);  // the path starts at the origin heading +x
    for (const Swing& s : plan.steps) {
      std::size_t hint = 0;
      Pose Xr, Xl;
      SupportPhase ph;
      foot_poses(plan, s.t_touchdown_s + 1e-9, hint, Xr, Xl, ph);
      const Pose& X = s.foot == Foot::kRight ? Xr : Xl;
      const Vec2 q = X.translation().head<2>() - centre;
      EXPECT_NEAR(q.norm(), std::abs(rc) + (rc > 0 ? s.l_m : -s.l_m), 1e-9);
      const Vec2 forward = X.linear().col(0).head<2>();
      EXPECT_NEAR(forward.dot(q.normalized()), 0.0, 1e-9);  // tangent to the circle
      EXPECT_NEAR(X.translation().z(), 0.0, 1e-12);
      EXPECT_NEAR(X.linear().col(2).z(), 1.0, 1e-12);  // sole parallel to the ground
      EXPECT_NEAR(plan.path.heading(s.s_to_m), -s.s_to_m / rc, 1e-12);
    }
    // Eq. (3.8): total turn and Eq. (3.7): path length.
    EXPECT_NEAR(arc_path_length(N, p.step_length_m), (N - 1) * 0.1, 1e-12);
    EXPECT_NEAR(plan.path.heading(arc_path_length(N, p.step_length_m)), -arc_total_turn(N, p.step_length_m, rc),
                1e-12);
    if (rc > 0) {
      EXPECT_LT(plan.path.heading(0.7), 0.0);  // positive r_c: right turn
    } else {
      EXPECT_GT(plan.path.heading(0.7), 0.0);
    }
  }
}

TEST(Walking, FootTrajectoriesLiftByTheStepHeightOnlyInSingleSupportWithSolesFlat) {
  const WalkingParams p = fig_3_10_params();
  const FootstepPlan plan = make_footstep_plan(p, 6);
  std::size_t hint = 0;
  double zmax = 0;
  for (double t = 0; t <= plan.duration_s; t += 0.005) {
    Pose Xr, Xl;
    SupportPhase ph;
    foot_poses(plan, t, hint, Xr, Xl, ph);
    EXPECT_NEAR(Xr.translation().y(), -p.foot_lateral_m, 1e-12);
    EXPECT_NEAR(Xl.translation().y(), p.foot_lateral_m, 1e-12);
    EXPECT_TRUE(Xr.linear().isApprox(Mat3::Identity(), 1e-12));
    EXPECT_TRUE(Xl.linear().isApprox(Mat3::Identity(), 1e-12));
    if (ph == SupportPhase::kDouble) {
      EXPECT_NEAR(Xr.translation().z(), 0.0, 1e-12);
      EXPECT_NEAR(Xl.translation().z(), 0.0, 1e-12);
    }
    if (ph == SupportPhase::kLeftSupport) {
      EXPECT_NEAR(Xl.translation().z(), 0.0, 1e-12);
    }
    if (ph == SupportPhase::kRightSupport) {
      EXPECT_NEAR(Xr.translation().z(), 0.0, 1e-12);
    }
    zmax = std::max({zmax, Xr.translation().z(), Xl.translation().z()});
  }
  EXPECT_NEAR(zmax, p.step_height_m, 1e-4);
  Pose Xr, Xl;
  SupportPhase ph;
  foot_poses(plan, plan.duration_s, hint, Xr, Xl, ph);
  EXPECT_NEAR(Xr.translation().x(), 5 * p.step_length_m, 1e-12);  // (N - 1) B, feet together
  EXPECT_NEAR(Xl.translation().x(), 5 * p.step_length_m, 1e-12);
}

TEST(Walking, BothGeneratorsTrackTheZmpThroughStartTenStepsWithATurnAndStop) {
  const WalkingParams p = fig_3_10_params();
  const FootstepPlan plan = make_footstep_plan(p, 10, turning_path());
  PreviewWalkingGenerator preview;
  std::vector<WalkingReference> log;
  const Tracking tp = run(preview, plan, &log);
  std::printf("ZMP tracking over %d ticks (start, 10 swings with a 1 m right arc, stop):\n", tp.ticks);
  std::printf("  preview (1.6 s)  rms %.3f mm  max %.3f mm\n", 1e3 * tp.rms, 1e3 * tp.max);
  EXPECT_LT(tp.rms, 1e-3);
  std::vector<WalkingReference> logf;
  for (bool correct : {false, true}) {
    for (int K : {10, 30, 100, 200}) {
      FourierWalkingGenerator fourier(K, correct);
      logf.clear();
      const Tracking tf = run(fourier, plan, &logf);
      std::printf("  fourier K = %3d, %-26s rms %.3f mm  max %.3f mm\n", K,
                  correct ? "turn-corrected mapping:" : "plain mapping (thesis):", 1e3 * tf.rms, 1e3 * tf.max);
      if (correct && K >= 100) {
        EXPECT_LT(tf.rms, 1e-3);
      }
    }
  }
  const FootstepPlan straight = make_footstep_plan(p, 10);
  for (int K : {10, 30, 100}) {
    FourierWalkingGenerator fourier(K, false);
    const Tracking tf = run(fourier, straight);
    std::printf("  straight plan: fourier K = %3d rms %.3f mm  max %.3f mm\n", K, 1e3 * tf.rms, 1e3 * tf.max);
  }
  for (const auto* l : {&log, &logf}) {
    // Starts at rest between the feet and ends at rest between the final feet.
    EXPECT_LT(l->front().p_W_com.head<2>().norm(), 2e-3);
    EXPECT_LT(l->front().v_W_com.norm(), 5e-3);
    const Vec2 mid = 0.5 * (l->back().X_WF_right.translation() + l->back().X_WF_left.translation()).head<2>();
    EXPECT_LT((l->back().p_W_com.head<2>() - mid).norm(), 5e-3);
    EXPECT_LT(l->back().v_W_com.norm(), 5e-3);
  }
}

TEST(Walking, LegIkFollowsTheWalkingReferencesInsideTheLimits) {
  const RobotDescription robot = suralp_description();
  WalkingParams p = fig_3_10_params();
  p.com_height_m = robot.com_height_m;
  const FootstepPlan plan = make_footstep_plan(p, 10, turning_path());
  PreviewWalkingGenerator g;
  g.reset(plan);
  WalkingReference r;
  Eigen::Matrix<double, 6, 1> qr = Eigen::Matrix<double, 6, 1>::Zero(), ql = qr;
  int ticks = 0;
  while (g.next(r)) {
    Pose X_WB = Pose::Identity();
    X_WB.linear() = Eigen::AngleAxisd(r.pelvis_yaw_rad, Vec3::UnitZ()).toRotationMatrix();
    X_WB.translation() = r.p_W_com - robot.p_BCoM;
    for (int side = 0; side < 2; ++side) {
      const DhChain& leg = side == 0 ? robot.right_leg : robot.left_leg;
      const Pose X_BF = X_WB.inverse() * (side == 0 ? r.X_WF_right : r.X_WF_left);
      auto& q = side == 0 ? qr : ql;
      const IkResult ik = solve_leg_ik(leg, X_BF, q);
      ASSERT_EQ(ik.status, IkStatus::kSolved) << leg.name << " at t = " << r.t_s;
      EXPECT_LT((forward_kinematics(leg, ik.q).translation() - X_BF.translation()).norm(), 1e-9);
      if (ticks > 0) {
        EXPECT_LT((ik.q - q).cwiseAbs().maxCoeff(), 0.05) << "joint jump at t = " << r.t_s;
      }
      q = ik.q;
    }
    ++ticks;
  }
  EXPECT_GT(ticks, 1000);
}

TEST(Walking, LegAnglesForReferenceSolveBothLegs) {
  const RobotDescription robot = suralp_description();
  WalkingParams p = fig_3_10_params();
  const FootstepPlan plan = make_footstep_plan(p, 4, PathMap::arc(-1.5));
  FourierWalkingGenerator g;
  g.reset(plan);
  WalkingReference r;
  Eigen::VectorXd qr = Eigen::VectorXd::Zero(6), ql = Eigen::VectorXd::Zero(6);
  while (g.next(r)) {
    ASSERT_TRUE(leg_angles_for(robot, r, qr, ql)) << r.t_s;
    const Pose X_WB = pelvis_pose_for(robot, r);
    EXPECT_LT(((X_WB * forward_kinematics(robot.left_leg, ql)).translation() - r.X_WF_left.translation()).norm(), 1e-9);
    EXPECT_LT(((X_WB * forward_kinematics(robot.right_leg, qr)).translation() - r.X_WF_right.translation()).norm(), 1e-9);
  }
}

TEST(ArcToTarget, RadiusThroughTheGoalIsTangentToTheHeading) {
  for (const Vec2& goal : {Vec2(1.0, -0.4), Vec2(0.8, 0.3), Vec2(1.2, 0.0)}) {
    const double rc = turn_radius_through(goal);
    if (std::isinf(rc)) {
      EXPECT_NEAR(arc_length_to(goal), 1.2, 1e-12);
      continue;
    }
    EXPECT_NEAR((goal - Vec2(0.0, -rc)).norm(), std::abs(rc), 1e-12);  // on the circle centred at (0, -r_c)
    EXPECT_EQ(rc > 0, goal.y() < 0);                                   // right turn for a goal on the right
    const PathMap path = PathMap::arc(rc);
    EXPECT_LT((path.position(arc_length_to(goal), 0.0) - goal).norm(), 1e-9);
  }
}

TEST(Walking, FixedZmpReferenceStaysAtTheSupportFootCentre) {
  // Fig. 3.8: b = 0 (fixed ZMP); with tau = 0 the ZMP jumps from foot to foot.
  for (double tau : {0.2, 0.0}) {
    WalkingParams p = fig_3_10_params();
    p.zmp_forward_m = 0.0;
    p.double_support_s = tau;
    const FootstepPlan plan = make_footstep_plan(p, 6);
    for (std::size_t i = 1; i < plan.steps.size(); ++i) {
      const Swing& w = plan.steps[i];
      std::size_t hint = 0;
      const Vec2 z = plan.zmp_path.eval(0.5 * (w.t_liftoff_s + w.t_touchdown_s), hint);
      EXPECT_NEAR(z.x(), plan.steps[i - 1].s_to_m, 1e-12);  // under the support foot
      EXPECT_NEAR(z.y(), plan.steps[i - 1].l_m, 1e-12);
    }
    PreviewWalkingGenerator preview;
    FourierWalkingGenerator fourier(100);
    for (WalkingPatternGenerator* g : {static_cast<WalkingPatternGenerator*>(&preview),
                                       static_cast<WalkingPatternGenerator*>(&fourier)}) {
      const Tracking t = run(*g, plan);
      std::printf("fixed ZMP, tau = %.1f s, %s: rms %.3f mm, max %.3f mm\n", tau, g->name(), 1e3 * t.rms, 1e3 * t.max);
      EXPECT_TRUE(std::isfinite(t.rms));
      if (tau > 0) {
        EXPECT_LT(t.rms, 1e-3);
      }
    }
  }
}

TEST(Walking, ASideStepLeadsWithTheFootOnItsSideAndEndsStandingThatFarOver) {
  for (const double d : {0.08, -0.06}) {
    SCOPED_TRACE(d);
    const WalkingParams p = fig_3_10_params();
    const FootstepPlan plan = make_side_step_plan(p, d);
    ASSERT_EQ(plan.steps.size(), 2u);
    EXPECT_EQ(plan.steps[0].foot, d > 0 ? Foot::kLeft : Foot::kRight);
    // The ZMP reference in single support is on the support sole's centre line.
    for (std::size_t i = 0; i < 2; ++i) {
      const Swing& w = plan.steps[i];
      std::size_t hint = 0;
      const Vec2 z = plan.zmp_path.eval(0.5 * (w.t_liftoff_s + w.t_touchdown_s), hint);
      const double l_support = i == 0 ? plan.steps[0].l_from_m * -1.0 : plan.steps[0].l_m;
      EXPECT_NEAR(z.y(), l_support, 1e-12) << i;
      EXPECT_NEAR(z.x(), 0.0, 1e-12);
    }
    // The feet: never nearer than 2 A apart sideways, on the ground but in single support,
    // and at +-A + d at the end; the generator's CoM ends d over and tracks the ZMP.
    PreviewWalkingGenerator g;
    std::vector<WalkingReference> log;
    const Tracking t = run(g, plan, &log);
    double nearest = 1e9;
    for (const auto& r : log) {
      nearest = std::min(nearest, r.X_WF_left.translation().y() - r.X_WF_right.translation().y());
      if (r.phase == SupportPhase::kDouble) {
        EXPECT_LT(std::max(r.X_WF_left.translation().z(), r.X_WF_right.translation().z()), 1e-12);
      }
    }
    EXPECT_NEAR(nearest, 2 * p.foot_lateral_m, 1e-9);
    EXPECT_NEAR(log.back().X_WF_right.translation().y(), -p.foot_lateral_m + d, 1e-9);
    EXPECT_NEAR(log.back().X_WF_left.translation().y(), p.foot_lateral_m + d, 1e-9);
    EXPECT_NEAR(log.back().X_WF_left.translation().x(), 0.0, 1e-12);
    EXPECT_NEAR(log.back().p_W_com.y(), d, 1e-3);
    EXPECT_NEAR(log.back().p_W_com.x(), 0.0, 1e-9);
    EXPECT_LT(t.rms, 0.005);
  }
  EXPECT_THROW(make_side_step_plan(fig_3_10_params(), 0.2), std::invalid_argument);  // 2 A: the feet would meet
}

TEST(Walking, BadParametersThrowNamingTheKey) {
  WalkingParams p;
  p.double_support_s = 2.0;
  try {
    p.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("walking.double_support_s"), std::string::npos);
  }
  EXPECT_THROW(make_footstep_plan(WalkingParams{}, 1), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::control

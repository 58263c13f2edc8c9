#include "vgrasp/control/gaze.hpp"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/control/walking.hpp"

namespace vgrasp::control {
namespace {

// Kinematic neck model: the commanded neck angles are reached at once; the camera sees the
// marker centre p_WO through X_WC = X_WB * X_BC(q).
GazeMeasurement observe(const RobotDescription& robot, const Pose& X_WB, const Vec2& q, const Vec3& p_WO) {
  const Pose X_WC = X_WB * camera_in_pelvis(robot, q.x(), q.y());
  const Vec3 p_C = X_WC.inverse() * p_WO;
  GazeMeasurement m;
  m.s = Vec2(p_C.x() / p_C.z(), p_C.y() / p_C.z());
  m.depth_m = p_C.z();
  return m;
}

TEST(Gaze, InteractionMatrixIsEq512AndPredictsThePointMotion) {
  const Mat26 L = point_interaction_matrix(0.1, -0.2, 2.0);
  EXPECT_DOUBLE_EQ(L(0, 0), -0.5);
  EXPECT_DOUBLE_EQ(L(0, 2), 0.05);
  EXPECT_DOUBLE_EQ(L(0, 3), -0.02);
  EXPECT_DOUBLE_EQ(L(0, 4), -1.01);
  EXPECT_DOUBLE_EQ(L(1, 3), 1.04);
  EXPECT_DOUBLE_EQ(L(1, 5), -0.1);
  // A camera twist V moves a static point P_C by -v - w x P; compare the projections.
  const Vec3 P(0.2, -0.4, 2.0);
  Eigen::Matrix<double, 6, 1> V;
  V << 0.1, -0.2, 0.3, 0.05, -0.04, 0.02;
  const double h = 1e-7;
  const Vec3 P2 = P + h * (-V.head<3>() - V.tail<3>().cross(P));
  const Vec2 sdot = (Vec2(P2.x() / P2.z(), P2.y() / P2.z()) - Vec2(P.x() / P.z(), P.y() / P.z())) / h;
  EXPECT_LT((point_interaction_matrix(0.1, -0.2, 2.0) * V - sdot).norm(), 1e-6);
  EXPECT_THROW(point_interaction_matrix(0, 0, 0), std::invalid_argument);
}

TEST(Gaze, ImageErrorConvergesExponentiallyAtRateLambda) {
  const RobotDescription robot = suralp_description();
  const Vec3 p_WO(1.2, 0.2, 0.2);
  for (GazeMode mode : {GazeMode::kFullInteraction, GazeMode::kThesis}) {
    GazeParams p;
    p.mode = mode;
    p.lambda_per_s = 3.0;
    Vec2 q = Vec2::Zero();
    const double dt = 0.001;
    const double e0 = observe(robot, Pose::Identity(), q, p_WO).s.norm();
    double e_half = 0, e_one = 0;
    for (int k = 1; k <= 3000; ++k) {
      const GazeMeasurement m = observe(robot, Pose::Identity(), q, p_WO);
      q = gaze_control(robot, p, q, m, nullptr, dt).q_next;
      const double e = observe(robot, Pose::Identity(), q, p_WO).s.norm();
      if (k == 500) e_half = e;
      if (k == 1000) e_one = e;
    }
    const double e_end = observe(robot, Pose::Identity(), q, p_WO).s.norm();
    const double rate = -std::log(e_one / e0);
    std::printf("%s: e0 %.4f, e(0.5 s) %.5f (exp(-1.5) e0 = %.5f), e(1 s) %.5f, measured rate %.3f /s (lambda 3)\n",
                mode == GazeMode::kThesis ? "thesis L = [[0,-1],[1,0]]" : "full interaction matrix", e0, e_half,
                std::exp(-1.5) * e0, e_one, rate);
    EXPECT_GT(e0, 0.1);
    EXPECT_LT(e_end, 1e-3);
    if (mode == GazeMode::kFullInteraction) {
      EXPECT_NEAR(e_half / e0, std::exp(-1.5), 0.02 * std::exp(-1.5));
      EXPECT_NEAR(rate, 3.0, 0.06);
    } else {
      EXPECT_GT(rate, 1.5);  // slower: the simplified L ignores the pitched mount and off-centre terms
    }
  }
}

TEST(Gaze, VelocityAndJointLimitsAreRespected) {
  const RobotDescription robot = suralp_description();
  GazeParams p;
  p.lambda_per_s = 50.0;
  Vec2 q = Vec2::Zero();
  bool saturated = false;
  for (int k = 0; k < 2000; ++k) {
    const GazeMeasurement m = observe(robot, Pose::Identity(), q, Vec3(0.3, 1.5, 0.3));
    const GazeCommand c = gaze_control(robot, p, q, m, nullptr, 0.001);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(std::abs(c.q_dot[i]), robot.neck.joints[static_cast<std::size_t>(i)].max_velocity_rad_s + 1e-12);
      EXPECT_GE(c.q_next[i], robot.neck.joints[static_cast<std::size_t>(i)].min_rad);
      EXPECT_LE(c.q_next[i], robot.neck.joints[static_cast<std::size_t>(i)].max_rad);
    }
    saturated |= c.velocity_saturated;
    q = c.q_next;
  }
  EXPECT_TRUE(saturated);
  EXPECT_LT(observe(robot, Pose::Identity(), q, Vec3(0.3, 1.5, 0.3)).s.norm(), 1e-3);
}

TEST(Gaze, LeavesTheTiltLimitAtOnceWhenTheTargetComesBack) {
  const RobotDescription robot = suralp_description();
  GazeParams p;
  Vec2 q = Vec2::Zero();
  const double tilt_max = robot.neck.joints[1].max_rad;
  for (int k = 0; k < 3000; ++k) {  // marker far above: the tilt stays at its limit
    const GazeCommand c = gaze_control(robot, p, q, observe(robot, Pose::Identity(), q, Vec3(2.0, 0.0, 1.6)), nullptr, 0.001);
    q = c.q_next;
    if (k > 1000) {
      EXPECT_TRUE(c.at_limit);
    }
  }
  EXPECT_DOUBLE_EQ(q.y(), tilt_max);
  // Target back in range below: the very next command moves away from the limit.
  const Vec3 low(1.2, 0.0, 0.1);
  const GazeCommand c = gaze_control(robot, p, q, observe(robot, Pose::Identity(), q, low), nullptr, 0.001);
  EXPECT_LT(c.q_dot.y(), -0.1);
  EXPECT_LT(c.q_next.y(), tilt_max);
  for (int k = 0; k < 4000; ++k) q = gaze_control(robot, p, q, observe(robot, Pose::Identity(), q, low), nullptr, 0.001).q_next;
  EXPECT_LT(observe(robot, Pose::Identity(), q, low).s.norm(), 1e-3);
}

TEST(Gaze, FeedForwardCancelsTheHeadMotionOfWalking) {
  const RobotDescription robot = suralp_description();
  WalkingParams wp;
  wp.com_height_m = robot.com_height_m;
  const FootstepPlan plan = make_footstep_plan(wp, 10, PathMap::arc(3.0));
  const Vec3 p_WO(2.0, -0.5, 0.80);  // marker on a table ahead, slightly right
  const double f_px = 800.0;         // ours: focal length for reporting in pixels
  for (GazeMode mode : {GazeMode::kFullInteraction, GazeMode::kThesis}) {
    for (bool ff : {false, true}) {
      PreviewWalkingGenerator gen;
      gen.reset(plan);
      GazeParams p;
      p.mode = mode;
      p.feed_forward = ff;
      p.lambda_per_s = 3.0;
      WalkingReference r;
      Vec2 q = Vec2::Zero();
      double prev_yaw = 0.0, sum = 0.0, emax = 0.0;
      int n = 0;
      bool first = true;
      while (gen.next(r)) {
        BodyMotion body;
        body.X_WB.linear() = Eigen::AngleAxisd(r.pelvis_yaw_rad, Vec3::UnitZ()).toRotationMatrix();
        body.X_WB.translation() = r.p_W_com - robot.p_BCoM;
        body.v_WB = r.v_W_com;
        body.w_WB = Vec3(0, 0, first ? 0.0 : (r.pelvis_yaw_rad - prev_yaw) / wp.dt_s);
        prev_yaw = r.pelvis_yaw_rad;
        const GazeMeasurement m = observe(robot, body.X_WB, q, p_WO);
        if (r.t_s > 1.5) {  // after the initial convergence
          sum += m.s.squaredNorm();
          emax = std::max(emax, m.s.norm());
          ++n;
        }
        first = false;
        q = gaze_control(robot, p, q, m, &body, wp.dt_s).q_next;
      }
      const double rms_px = f_px * std::sqrt(sum / n);
      std::printf("walking, %s, feed-forward %-3s: image error rms %.3f px, max %.3f px (f = 800 px)\n",
                  mode == GazeMode::kThesis ? "thesis law" : "full law  ", ff ? "on" : "off", rms_px, f_px * emax);
      if (mode == GazeMode::kFullInteraction) {
        if (ff) {
          EXPECT_LT(rms_px, 0.5);
        } else {
          EXPECT_GT(rms_px, 1.0);
        }
      }
    }
  }
}

}  // namespace
}  // namespace vgrasp::control

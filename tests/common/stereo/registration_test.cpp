#include "vgrasp/stereo/registration.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "vgrasp/experiments/paper_constants.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kDeg = M_PI / 180.0;

// An irregular cube-like object (§4.2.2): 8 vertices, a few cm, metres.
std::vector<Vec3> object_points() {
  return {{0, 0, 0},          {0.061, 0, 0},     {0.058, 0.042, 0.003}, {0.002, 0.040, -0.002},
          {0.001, 0.002, 0.05}, {0.06, -0.001, 0.047}, {0.057, 0.043, 0.052}, {0.0, 0.041, 0.049}};
}

Pose motion(double angle_rad, const Vec3& axis) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  X.translation() = Vec3(-0.055, 0.0046, 0.219);
  return X;
}

TEST(Registration, CayleyAndSvdAreExactWithoutNoiseFrom10To178Degrees) {
  const auto pB = object_points();
  for (double deg = 10; deg <= 178.0 + 1e-9; deg += 8) {
    for (const Vec3& axis : {Vec3(0, 1, 0), Vec3(0.3, 0.9, -0.2), Vec3(1, 0, 0)}) {
      const Pose X = motion(deg * kDeg, axis);
      const auto pA = transform_points(X, pB);
      const RegistrationResult c = register_cayley(pA, pB), s = register_svd(pA, pB);
      ASSERT_TRUE(c.ok) << deg << " " << c.reason;
      EXPECT_FALSE(c.fell_back) << deg << " deg: " << c.reason;
      EXPECT_EQ(c.method, RegistrationMethod::kCayley);
      EXPECT_LT((c.X_AB.matrix() - X.matrix()).norm(), 1e-9) << deg;
      EXPECT_LT((s.X_AB.matrix() - X.matrix()).norm(), 1e-9) << deg;
      EXPECT_LT(c.max_m, 1e-10);
    }
  }
}

TEST(Registration, CayleyDetectsSingular180DegreesAndFallsBackToSvd) {
  const auto pB = object_points();
  for (double deg : {180.0, 179.9, 179.5}) {
    const Pose X = motion(deg * kDeg, Vec3(0.2, 1, 0.1));
    const auto pA = transform_points(X, pB);
    const RegistrationResult c = register_cayley(pA, pB);
    EXPECT_TRUE(c.ok);
    EXPECT_TRUE(c.fell_back) << deg;
    EXPECT_EQ(c.method, RegistrationMethod::kSvd);
    EXPECT_NE(c.reason.find("singular"), std::string::npos) << c.reason;
    EXPECT_LT((c.X_AB.matrix() - X.matrix()).norm(), 1e-9);
    CayleyOptions strict;
    strict.fall_back_to_svd = false;
    EXPECT_FALSE(register_cayley(pA, pB, strict).ok);
  }
}

TEST(Registration, CayleyAndSvdAgreeUnderPointTwoMillimetreNoiseUpTo90Degrees) {
  const auto pB0 = object_points();
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0.0, 0.2e-3);
  std::printf("angle  rms Cayley [mm]  rms SVD [mm]  rot. diff [deg]\n");
  for (double deg : {10.0, 30.0, 50.0, 76.4, 90.0}) {
    double rc = 0, rs = 0, dmax = 0;
    for (int t = 0; t < 50; ++t) {
      const Pose X = motion(deg * kDeg, Vec3(0.1, 1, 0.05));
      auto pA = transform_points(X, pB0);
      auto pB = pB0;
      for (auto& p : pA) p += Vec3(g(rng), g(rng), g(rng));
      for (auto& p : pB) p += Vec3(g(rng), g(rng), g(rng));
      const RegistrationResult c = register_cayley(pA, pB), s = register_svd(pA, pB);
      ASSERT_TRUE(c.ok && s.ok && !c.fell_back);
      rc += c.rms_m / 50;
      rs += s.rms_m / 50;
      dmax = std::max(dmax, rotation_angle_between(c.X_AB, s.X_AB));
    }
    std::printf("%5.1f  %8.4f         %8.4f      %.4f\n", deg, rc * 1e3, rs * 1e3, dmax / kDeg);
    EXPECT_LE(rs, rc * 1.0 + 1e-12);          // SVD is the least-squares optimum
    EXPECT_LT((rc - rs) / rs, 0.05) << deg;   // agree within a few percent
    EXPECT_LT(dmax, 0.5 * kDeg);
  }
}

TEST(Registration, PapersPrintedRotationIsOrthonormal76DegreesAboutY) {
  const Mat3 R = paper::R_multiview();
  EXPECT_LT((R * R.transpose() - Mat3::Identity()).norm(), 2e-5);
  EXPECT_NEAR(R.determinant(), 1.0, 2e-5);
  const Eigen::AngleAxisd aa(R);
  std::printf("paper R: %.2f deg about [%.3f %.3f %.3f], |T| = %.2f cm\n", aa.angle() / kDeg,
              aa.axis().x(), aa.axis().y(), aa.axis().z(), paper::T_multiview_cm().norm());
  EXPECT_NEAR(aa.angle() / kDeg, 76.4, 0.1);
  EXPECT_GT(std::abs(aa.axis().y()), 0.99);
  EXPECT_NEAR(paper::T_multiview_cm().norm(), 22.6, 0.1);
}

TEST(Registration, ThreeViewpointsChainIntoTheFirstFrame) {
  const auto p0 = object_points();
  const Pose X01 = motion(40 * kDeg, Vec3(0, 1, 0)), X12 = motion(70 * kDeg, Vec3(0.2, 1, 0));
  const auto p1 = transform_points(X01.inverse(), p0);
  const auto p2 = transform_points(X12.inverse(), p1);
  const RegistrationResult r01 = register_cayley(p0, p1), r12 = register_cayley(p1, p2);
  const auto chain = chain_viewpoints({r01.X_AB, r12.X_AB});
  ASSERT_EQ(chain.size(), 3u);
  EXPECT_TRUE(chain[0].isApprox(Pose::Identity()));
  const auto back = transform_points(chain[2], p2);
  for (size_t i = 0; i < p0.size(); ++i) EXPECT_LT((back[i] - p0[i]).norm(), 1e-9);
}

TEST(Registration, TwoLocalModelsMergeIntoTheWholeObject) {
  // View A sees vertices 0..5, view B sees 2..7 (in its own frame); 2..5 are common.
  const auto obj = object_points();
  const Pose X_AB = motion(76.4 * kDeg, Vec3(0.014, 1, -0.02));
  const std::vector<Vec3> A(obj.begin(), obj.begin() + 6);
  std::vector<Vec3> B;
  for (int i = 2; i < 8; ++i) B.push_back(X_AB.inverse() * obj[i]);
  const std::vector<Vec3> cA(A.begin() + 2, A.end()), cB(B.begin(), B.begin() + 4);
  const RegistrationResult r = register_cayley(cA, cB);
  ASSERT_TRUE(r.ok);
  const MergedModel m = merge_local_models(A, B, {{2, 0}, {3, 1}, {4, 2}, {5, 3}}, r.X_AB);
  ASSERT_EQ(m.points_A.size(), 8u);
  for (size_t i = 0; i < 8; ++i) EXPECT_LT((m.points_A[i] - obj[i]).norm(), 1e-9) << i;
  EXPECT_EQ(m.index_of_B[4], 6);
  EXPECT_THROW(merge_local_models(A, B, {{2, 0}, {3, 0}}, r.X_AB), std::invalid_argument);
  EXPECT_THROW(merge_local_models(A, B, {{9, 0}}, r.X_AB), std::invalid_argument);
}

TEST(Registration, SizeErrorsCompareMeasuredAndKnownLengths) {
  const auto p = object_points();
  const auto s = size_errors(p, {{0, 1}, {0, 3}}, {0.060, 0.040});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s[0].error_m, 0.001, 1e-12);
  EXPECT_NEAR(s[1].relative_error, (std::sqrt(0.002 * 0.002 + 0.04 * 0.04 + 0.002 * 0.002) - 0.04) / 0.04, 1e-12);
  EXPECT_THROW(size_errors(p, {{0, 9}}, {0.1}), std::invalid_argument);
  EXPECT_THROW(size_errors(p, {{0, 1}}, {}), std::invalid_argument);
}

TEST(Registration, CollinearPointsAreReportedAndBadInputThrows) {
  const std::vector<Vec3> line{{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}};
  const RegistrationResult r = register_svd(line, line);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("collinear"), std::string::npos);
  EXPECT_THROW(register_cayley(line, {{0, 0, 0}}), std::invalid_argument);
}

// Joint registration over a ring of views: 8 viewpoints 45° apart around an object of
// 12 points, each view measuring the points with 0.3 mm of noise and seeing only the
// 7 points on its side, so view k shares points with its neighbours (and view 7 with
// view 0: the loop closes). Chained pairwise registrations accumulate error along the
// ring; the joint adjustment spreads it, ends at a lower sum of squares, and its
// result is a fixed point (each pose is Kabsch of its points to the adjusted scene).
TEST(Registration, JointAdjustmentBeatsTheChainAroundARing) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.3e-3);
  constexpr int kViews = 8, kTrials = 20;
  std::vector<Vec3> object;
  for (int i = 0; i < 12; ++i) {
    const double a = 2 * M_PI * i / 12;
    object.emplace_back(0.06 * std::cos(a), 0.06 * std::sin(a), (i % 3) * 0.02);
  }
  double chain_err = 0, joint_err = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<Pose> X_0v_true(kViews);
    std::vector<std::map<std::string, Vec3>> points(kViews);
    for (int v = 0; v < kViews; ++v) {
      X_0v_true[v] = Pose::Identity();
      X_0v_true[v].linear() = Eigen::AngleAxisd(v * M_PI / 4, Vec3::UnitZ()).toRotationMatrix();
      X_0v_true[v].translation() = Vec3(0.01 * v, -0.005 * v, 0.002 * v);
      for (int i = 0; i < 12; ++i) {
        const double a = 2 * M_PI * i / 12 - v * M_PI / 4;  // the point's bearing seen from view v
        if (std::cos(a) < -0.3) continue;                     // its far side is hidden
        const Vec3 noisy(noise(rng), noise(rng), noise(rng));
        points[v]["p" + std::to_string(i)] = X_0v_true[v].inverse() * object[i] + noisy;
      }
    }
    std::vector<Pose> chain(kViews, Pose::Identity());
    for (int v = 1; v < kViews; ++v) {
      std::vector<Vec3> a, b;
      for (const auto& [n, p] : points[v])
        if (points[v - 1].count(n)) {
          a.push_back(points[v - 1].at(n));
          b.push_back(p);
        }
      ASSERT_GE(a.size(), 3u);
      chain[v] = chain[v - 1] * register_svd(a, b).X_AB;
    }
    const JointRegistration j = register_jointly(points, chain, std::vector<bool>(kViews, true));
    EXPECT_LE(j.cost_m2, j.cost_initial_m2);
    EXPECT_TRUE(j.X_0v[0].isApprox(Pose::Identity()));
    for (int v = 1; v < kViews; ++v) {
      chain_err += (chain[v].translation() - X_0v_true[v].translation()).norm() / (kTrials * (kViews - 1));
      joint_err += (j.X_0v[v].translation() - X_0v_true[v].translation()).norm() / (kTrials * (kViews - 1));
      EXPECT_EQ(j.names[v].size(), j.residuals_m[v].size());
      EXPECT_LT(j.max_m[v], 2e-3);
    }
    // Fixed point: one more Kabsch step from the adjusted scene moves no pose.
    const JointRegistration again = register_jointly(points, j.X_0v, std::vector<bool>(kViews, true), 1);
    for (int v = 1; v < kViews; ++v) EXPECT_LT((again.X_0v[v].matrix() - j.X_0v[v].matrix()).norm(), 1e-7) << v;
  }
  EXPECT_LT(joint_err, 0.7 * chain_err) << "joint " << joint_err << " m, chain " << chain_err << " m";
}

TEST(Registration, JointAdjustmentLeavesOutUnusedViewsAndChecksSizes) {
  const auto obj = object_points();
  std::vector<std::map<std::string, Vec3>> points(3);
  const Pose X1 = motion(30 * kDeg, Vec3::UnitY());
  for (size_t i = 0; i < obj.size(); ++i) {
    points[0]["p" + std::to_string(i)] = obj[i];
    points[1]["p" + std::to_string(i)] = X1.inverse() * obj[i];
    points[2]["p" + std::to_string(i)] = obj[i] + Vec3(1, 2, 3);  // garbage, not used
  }
  const JointRegistration j = register_jointly(points, {Pose::Identity(), Pose::Identity(), Pose::Identity()},
                                               {true, true, false});
  EXPECT_LT((j.X_0v[1].matrix() - X1.matrix()).norm(), 1e-9);
  EXPECT_TRUE(j.X_0v[2].isApprox(Pose::Identity()));
  EXPECT_TRUE(j.residuals_m[2].empty());
  EXPECT_LT(j.rms_m[1], 1e-9);
  EXPECT_THROW(register_jointly(points, {Pose::Identity()}, {true, true, true}), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::stereo

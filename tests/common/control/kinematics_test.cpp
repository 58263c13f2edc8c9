#include "vgrasp/control/kinematics.hpp"

#include <random>

#include <gtest/gtest.h>

#include "vgrasp/control/robot_description.hpp"

namespace vgrasp::control {
namespace {

Eigen::VectorXd random_in_limits(const DhChain& c, std::mt19937& rng) {
  Eigen::VectorXd q(c.size());
  for (int i = 0; i < c.size(); ++i) {
    std::uniform_real_distribution<double> u(c.joints[static_cast<std::size_t>(i)].min_rad,
                                             c.joints[static_cast<std::size_t>(i)].max_rad);
    q[i] = u(rng);
  }
  return q;
}

TEST(RobotDescription, SuralpDefaultsAreValid) {
  const RobotDescription r = suralp_description();
  const auto errors = r.validate();
  for (const auto& e : errors) ADD_FAILURE() << e;
  EXPECT_NO_THROW(r.validate_or_throw());
}

TEST(RobotDescription, ValidateNamesTheOffendingKeyAndValues) {
  RobotDescription r = suralp_description();
  r.right_arm.joints[3].min_rad = deg2rad(120);  // elbow min above max
  r.com_height_m = -1.0;
  const auto errors = r.validate();
  ASSERT_GE(errors.size(), 2u);
  bool elbow = false, com = false;
  for (const auto& e : errors) {
    elbow |= e.find("right_arm.joints[3] (r_elbow).min_deg/max_deg") != std::string::npos &&
             e.find("120") != std::string::npos;
    com |= e.find("com.height_m") != std::string::npos && e.find("-1") != std::string::npos;
  }
  EXPECT_TRUE(elbow);
  EXPECT_TRUE(com);
  EXPECT_THROW(r.validate_or_throw(), std::invalid_argument);
}

TEST(RobotDescription, ValidateRejectsArmThatBreaksTheAnalyticStructure) {
  RobotDescription r = suralp_description();
  r.right_arm.links[3].a_m = 0.02;  // elbow offset: no longer intersecting axes
  bool found = false;
  for (const auto& e : r.validate()) found |= e.find("right_arm.links[3].a_m") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST(Kinematics, ArmAtZeroHangsStraightDownWithApproachDown) {
  const RobotDescription r = suralp_description();
  const Pose X_BG = forward_kinematics(r.right_arm, Eigen::VectorXd::Zero(6));
  const Vec3 S = r.right_arm.X_B0.translation();
  EXPECT_LT((X_BG.translation() - (S - Vec3(0, 0, 0.219 + 0.255 + 0.10))).norm(), 1e-12);
  EXPECT_LT((X_BG.linear().col(2) - Vec3(0, 0, -1)).norm(), 1e-12);
  const Pose X_BGl = forward_kinematics(r.left_arm, Eigen::VectorXd::Zero(6));
  EXPECT_NEAR(X_BGl.translation().y(), -X_BG.translation().y(), 1e-12);
  EXPECT_NEAR(X_BGl.translation().z(), X_BG.translation().z(), 1e-12);
}

TEST(Kinematics, ElbowPositiveFlexesForearmForwardOnBothArms) {
  const RobotDescription r = suralp_description();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[3] = deg2rad(90);
  for (const DhChain* arm : {&r.right_arm, &r.left_arm}) {
    const Vec3 S = arm->X_B0.translation();
    const Pose X = forward_kinematics(*arm, q);
    EXPECT_LT((X.translation() - (S + Vec3(0.255 + 0.10, 0, -0.219))).norm(), 1e-12) << arm->name;
    EXPECT_LT((X.linear().col(2) - Vec3(1, 0, 0)).norm(), 1e-12) << arm->name;
  }
  // Positive shoulder pitch abducts each arm outwards.
  q.setZero();
  q[1] = deg2rad(90);
  EXPECT_LT(forward_kinematics(r.right_arm, q).translation().y(), -0.22 - 0.5);
  EXPECT_GT(forward_kinematics(r.left_arm, q).translation().y(), 0.22 + 0.5);
}

TEST(Kinematics, LegAtZeroIsStraightAndBentLegKeepsSoleFlat) {
  const RobotDescription r = suralp_description();
  for (const DhChain* leg : {&r.right_leg, &r.left_leg}) {
    const Vec3 H = leg->X_B0.translation();
    const Pose X0 = forward_kinematics(*leg, Eigen::VectorXd::Zero(6));
    EXPECT_LT((X0.translation() - (H - Vec3(0, 0, 0.280 + 0.270 + 0.124))).norm(), 1e-12) << leg->name;
    EXPECT_LT((X0.linear() - Mat3::Identity()).norm(), 1e-12) << leg->name;
    const double phi = deg2rad(25);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
    q[2] = -phi;     // hip flexes forward
    q[3] = 2 * phi;  // knee bends
    q[4] = -phi;     // ankle pitch keeps the sole flat
    const Pose X = forward_kinematics(*leg, q);
    EXPECT_LT((X.linear() - Mat3::Identity()).norm(), 1e-12) << leg->name;
    EXPECT_NEAR(X.translation().x(), H.x() + (0.280 - 0.270) * std::sin(phi), 1e-12);  // thigh forward, shank back
    EXPECT_NEAR(X.translation().z(), H.z() - 0.124 - (0.280 + 0.270) * std::cos(phi), 1e-12);
    EXPECT_TRUE(within_limits(*leg, q));
  }
  // Positive hip roll moves each leg outwards.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[1] = deg2rad(10);
  EXPECT_LT(forward_kinematics(r.right_leg, q).translation().y(), -0.10 - 0.05);
  EXPECT_GT(forward_kinematics(r.left_leg, q).translation().y(), 0.10 + 0.05);
}

TEST(Kinematics, CameraLooksForwardAndDownAtZeroAndPanTurnsItLeft) {
  const RobotDescription r = suralp_description();
  const Pose X_BC = camera_in_pelvis(r, 0.0, 0.0);
  const double s = std::sin(deg2rad(30)), c = std::cos(deg2rad(30));
  EXPECT_LT((X_BC.linear().col(2) - Vec3(c, 0, -s)).norm(), 1e-12);  // optical axis
  EXPECT_LT((X_BC.linear().col(0) - Vec3(0, -1, 0)).norm(), 1e-12);  // image x right
  EXPECT_LT((X_BC.translation() - Vec3(0.08, 0.0, 0.62 + 0.06)).norm(), 1e-12);
  const Pose X_pan = camera_in_pelvis(r, deg2rad(90), 0.0);
  EXPECT_GT(X_pan.linear().col(2).y(), 0.8);
  const Pose X_up = camera_in_pelvis(r, 0.0, deg2rad(30));  // positive tilt looks up
  EXPECT_NEAR(X_up.linear().col(2).z(), 0.0, 1e-12);
  // X_BO = X_BC * X_CO: a marker 1 m along the optical axis.
  Pose X_CO = Pose::Identity();
  X_CO.translation() = Vec3(0, 0, 1.0);
  const Vec3 p_BO = (X_BC * X_CO).translation();
  EXPECT_LT((p_BO - (X_BC.translation() + Vec3(c, 0, -s))).norm(), 1e-12);
}

TEST(Kinematics, GeometricJacobianMatchesFiniteDifferencesOnEveryChain) {
  const RobotDescription r = suralp_description();
  std::mt19937 rng(11);
  ChainFrames frames;
  ChainJacobian J;
  for (const DhChain* c : {&r.neck, &r.right_arm, &r.left_arm, &r.right_leg, &r.left_leg}) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd q = random_in_limits(*c, rng);
      geometric_jacobian(*c, q, J, frames);
      const Pose X = forward_kinematics(*c, q);
      const double h = 1e-6;
      for (int i = 0; i < c->size(); ++i) {
        Eigen::VectorXd qp = q, qm = q;
        qp[i] += h;
        qm[i] -= h;
        const Pose Xp = forward_kinematics(*c, qp), Xm = forward_kinematics(*c, qm);
        const Vec3 v = (Xp.translation() - Xm.translation()) / (2 * h);
        const Vec3 w = rotation_log(Xp.linear() * Xm.linear().transpose()) / (2 * h);
        EXPECT_LT((J.block<3, 1>(0, i) - v).norm(), 1e-7) << c->name << " joint " << i;
        EXPECT_LT((J.block<3, 1>(3, i) - w).norm(), 1e-7) << c->name << " joint " << i;
      }
      EXPECT_TRUE(frames.X_BT.isApprox(X, 1e-12));
    }
  }
}

TEST(Kinematics, WrongJointCountThrows) {
  const RobotDescription r = suralp_description();
  EXPECT_THROW(forward_kinematics(r.right_arm, Eigen::VectorXd::Zero(5)), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::control

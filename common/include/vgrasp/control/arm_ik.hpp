#pragma once
// Analytic 6-DoF arm inverse kinematics and the grasp decision (thesis Sec. 6.2).
//
// Structure (our arm DH, see suralp.yaml): a spherical shoulder (joints 1-3 meet at the
// shoulder centre S), an elbow (joint 4), a wrist roll about the forearm (joint 5) and a
// wrist pitch (joint 6) whose axis is perpendicular to the forearm and crosses it at the
// wrist W; the gripper point is a6 beyond W. Given the gripper pose X_BG, W and the pitch
// axis are known; the forearm direction d lies in the plane normal to the pitch axis, and
// |W - L2 d - S| = L1 gives d in closed form (two branches); the elbow axis (two signs) and
// the shoulder axis (two signs) follow, and every joint angle is the angle between
// consecutive DH x axes about the joint's z axis. Up to 8 exact solutions; the one inside
// the limits (with margin) closest to the seed wins. LM refinement only at singular
// branches (straight elbow, wrist centre on the shoulder roll-1 axis).

#include <string>
#include <vector>

#include "vgrasp/control/ik.hpp"

namespace vgrasp::control {

using Vec6d = Eigen::Matrix<double, 6, 1>;

/// Problems that make the analytic solver inapplicable to `arm` (each names the key);
/// empty when the structure above holds.
std::vector<std::string> arm_structure_problems(const DhChain& arm);

/// Right/left arm IK for the gripper pose X_BG (in the pelvis frame). Throws
/// std::invalid_argument when arm_structure_problems(arm) is not empty.
IkResult solve_arm_ik(const DhChain& arm, const Pose& X_BG, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& options = {});

/// The box carrying the marker: width along x_O, height along y_O, depth behind the
/// marked face (along -z_O); the marker centre O is the centre of that face.
struct BoxDimensions {
  double width_m = 0.06;
  double height_m = 0.12;
  double depth_m = 0.06;
};

enum class GraspApproach {
  kFront,  ///< approach along -z_O (towards the marked face), fingers close along x_O
  kTop,    ///< approach along -y_O (downwards onto the box), fingers close along x_O
};

struct GraspTarget {
  Pose X_BG = Pose::Identity();           ///< gripper at the grasp point (box centre)
  Pose X_BG_pregrasp = Pose::Identity();  ///< backed off along the approach axis
  double opening_m = 0.0;                 ///< gripper opening needed (width + clearance)
};

/// Gripper target from the marker pose X_BO and the box size; `flip` turns the gripper
/// 180 deg about its approach axis (a parallel gripper grasps the same way).
/// Throws std::invalid_argument for non-positive box dimensions or a negative distance.
GraspTarget grasp_target_from_box(const Pose& X_BO, const BoxDimensions& box, GraspApproach approach,
                                  double pregrasp_distance_m = 0.08, double finger_clearance_m = 0.01,
                                  bool flip = false);

struct GraspOptions {
  GraspApproach approach = GraspApproach::kFront;
  double pregrasp_distance_m = 0.08;
  double finger_clearance_m = 0.01;
  double limit_margin_rad = deg2rad(5.0);  ///< "graspable" needs this distance from every limit
};

struct GraspDecision {
  bool graspable = false;
  IkStatus status = IkStatus::kUnreachable;  ///< of the grasp pose (the worse of grasp and pre-grasp)
  Vec6d q_grasp = Vec6d::Zero();
  Vec6d q_pregrasp = Vec6d::Zero();
  GraspTarget target;
  std::string reason;  ///< why not graspable ("" when graspable)
};

/// Graspable = the right arm reaches both the grasp and the pre-grasp pose inside the
/// limits with the margin (either gripper flip); otherwise the reason says what failed.
GraspDecision decide_grasp(const RobotDescription& robot, const Pose& X_BO, const BoxDimensions& box,
                           const Vec6d& q_seed, const GraspOptions& options = {});

}  // namespace vgrasp::control

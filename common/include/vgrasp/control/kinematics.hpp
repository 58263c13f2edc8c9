#pragma once
// Forward kinematics and geometric Jacobians of the DH chains of a RobotDescription.
// Standard (distal) DH as in the thesis's Tables 3.4 and 6.1:
//   X_{i-1,i}(q_i) = Rz(q_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
// Every pose is expressed in the pelvis frame B. No allocation: joint vectors and
// Jacobians are fixed-capacity Eigen types (at most kMaxChainJoints columns).

#include <Eigen/Core>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxChainJoints, 1>;
/// Rows: linear velocity of the tool origin (m/s per rad/s) then angular velocity, both in B.
using ChainJacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxChainJoints>;

/// One DH link transform X_{i-1,i} at joint angle q (radians).
Pose dh_transform(const DhLink& link, double q);

/// Tool pose in B (X_BT: camera, gripper or sole) for joint angles q (size = chain.size();
/// throws std::invalid_argument when the size differs).
Pose forward_kinematics(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q);

/// Frames along the chain in B: X_Bi[0] = X_B0 ... X_Bi[n] = last DH frame; X_BT the tool.
struct ChainFrames {
  int n = 0;
  Pose X_Bi[kMaxChainJoints + 1];
  Pose X_BT = Pose::Identity();
};
void chain_frames(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, ChainFrames& out);

/// Geometric Jacobian of the tool frame in B: [v_BT; w_BT] = J qdot (joint i turns about
/// z_{i-1}; column i = [z_{i-1} x (p_T - p_{i-1}); z_{i-1}]).
void geometric_jacobian(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, ChainJacobian& J,
                        ChainFrames& frames_workspace);

/// Camera optical frame in the pelvis frame, X_BC, from neck pan and tilt (radians):
/// Table 6.1 plus the camera mount of the description; then X_BO = X_BC * X_CO.
Pose camera_in_pelvis(const RobotDescription& robot, double pan_rad, double tilt_rad);

/// X_BO = X_BC(pan, tilt) * X_CO: the vision server's marker pose in the pelvis frame (Sec. 6.2).
Pose object_in_pelvis(const RobotDescription& robot, double pan_rad, double tilt_rad, const Pose& X_CO);

/// True when every q_i lies in [min_i + margin, max_i - margin].
bool within_limits(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q, double margin_rad = 0.0);

/// Smallest distance (radians) of q to any joint limit (negative when outside).
double limit_margin(const DhChain& chain, const Eigen::Ref<const Eigen::VectorXd>& q);

/// Wraps an angle into (-pi, pi].
double wrap_angle(double a);

/// 6-D pose error [p_target - p; log(R_target R^T)] in B, as used by the IK solvers.
Vec6 pose_error(const Pose& X_target, const Pose& X);

}  // namespace vgrasp::control

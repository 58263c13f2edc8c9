#pragma once
// Analytic leg inverse kinematics for the 6-DoF leg of Table 3.4 (hip yaw, hip roll,
// hip pitch meeting at the hip centre H; knee; ankle pitch and roll meeting at the ankle
// A; sole a6 below the ankle). From the sole pose X_BF: A = p_6 - a6 x6; the pitch axes
// are normal to both H-A and the ankle-roll axis; the knee follows from the triangle
// (L3, L4, |A - H|), and each angle is read between consecutive DH x axes. Up to 8
// branches; the one inside the limits closest to the seed wins (knee bent positive).

#include <string>
#include <vector>

#include "vgrasp/control/ik.hpp"
#include "vgrasp/control/walking.hpp"

namespace vgrasp::control {

/// Problems that make the analytic leg solver inapplicable (each names the key).
std::vector<std::string> leg_structure_problems(const DhChain& leg);

/// Leg IK for the sole pose X_BF in the pelvis frame. Throws std::invalid_argument when
/// leg_structure_problems(leg) is not empty.
IkResult solve_leg_ik(const DhChain& leg, const Pose& X_BF, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& options = {});

/// Pelvis pose in W for a walking reference: upright, yaw = ref.pelvis_yaw_rad, origin at the
/// CoM minus the description's p_BCoM (the LIPM keeps the CoM at z_c).
Pose pelvis_pose_for(const RobotDescription& robot, const WalkingReference& ref);

/// Joint angles of both legs for one walking reference (X_BF = X_WB^-1 X_WF); q_right and
/// q_left hold the seeds (the previous tick) on entry and the solutions on exit (unchanged
/// for a leg that failed). Returns true when both legs are solved inside the limits.
bool leg_angles_for(const RobotDescription& robot, const WalkingReference& ref, Eigen::Ref<Eigen::VectorXd> q_right,
                    Eigen::Ref<Eigen::VectorXd> q_left, const IkOptions& options = {});

}  // namespace vgrasp::control

#pragma once
// Inverse-kinematics result types shared by the arm and leg solvers, and the generic
// damped-least-squares (Levenberg–Marquardt) solver with joint limits that the analytic
// solvers fall back on near singular configurations.
// "No solution" is a normal outcome (IkStatus), never an exception; a malformed chain
// or wrong vector size throws std::invalid_argument.

#include "vgrasp/control/kinematics.hpp"

namespace vgrasp::control {

enum class IkStatus {
  kSolved,         ///< q reaches the target (to the tolerances) and lies inside the limits (with the margin)
  kUnreachable,    ///< the target is outside the chain's workspace (no solution at all)
  kOutsideLimits,  ///< geometric solutions exist but none inside the joint limits (with the margin)
};

const char* to_string(IkStatus s);

struct IkOptions {
  double limit_margin_rad = 0.0;   ///< required distance from every joint limit
  double position_tol_m = 1e-6;    ///< accepted FK position error
  double rotation_tol_rad = 1e-6;  ///< accepted FK rotation error
  bool dls_fallback = true;        ///< run the LM solver when the analytic branches are singular
  int dls_max_iterations = 100;
};

struct IkResult {
  IkStatus status = IkStatus::kUnreachable;
  JointVector q;                   ///< the solution (valid when status == kSolved)
  double position_error_m = 0.0;   ///< FK check of q
  double rotation_error_rad = 0.0;
  double limit_margin_rad = 0.0;   ///< smallest distance of q to a joint limit
  bool used_dls = false;           ///< the solution came from the LM fallback
  int geometric_solutions = 0;     ///< analytic branches that reached the target (any limits)
};

/// Levenberg–Marquardt on the 6-D pose error (kinematics.hpp pose_error) with the joints
/// clamped into [min + margin, max - margin] at every step. Works on any DhChain.
/// Returns kSolved or kOutsideLimits (did not converge inside the limits).
IkResult solve_ik_dls(const DhChain& chain, const Pose& X_BT_target, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& options = {});

}  // namespace vgrasp::control

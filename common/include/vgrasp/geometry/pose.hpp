#pragma once
// Rigid transforms named by their frames (see frames.md): `Pose X_AB` maps
// coordinates in B to coordinates in A: p_A = X_AB * p_B. Units: metres, radians.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vgrasp {

using Pose = Eigen::Isometry3d;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// Pose from a translation (metres) and a rotation (any unit quaternion; normalised here).
Pose make_pose(const Vec3& translation_m, const Eigen::Quaterniond& rotation);

/// Pose from OpenCV's Rodrigues rotation vector (radians) and translation (metres).
Pose pose_from_rvec_tvec(const Vec3& rvec, const Vec3& tvec);

/// The rotation vector (axis * angle, radians, angle in [0, pi]) of a rotation matrix.
Vec3 rotation_log(const Mat3& R);

/// The rotation matrix of a rotation vector (Rodrigues' formula; exact near zero).
Mat3 rotation_exp(const Vec3& omega);

/// The left Jacobian of SO(3) at rotation vector phi: exp(phi + d) ≈ exp(J_l(phi)·d)·exp(phi)
/// for a small d. It maps a perturbation of a rotation vector (e.g. OpenCV's Rodrigues
/// rvec) to the rotation increment δω applied on the left: δω = J_l(phi)·d.
Mat3 rotation_left_jacobian(const Vec3& phi);

/// Angle (radians, [0, pi]) of the relative rotation between two poses.
double rotation_angle_between(const Pose& a, const Pose& b);

/// True when every entry of the pose is finite and its rotation is orthonormal
/// with determinant +1 to within `tol`.
bool is_valid_pose(const Pose& X, double tol = 1e-6);

}  // namespace vgrasp

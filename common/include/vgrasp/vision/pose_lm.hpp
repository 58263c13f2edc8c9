#pragma once
// Marker pose from its four corners: IPPE for squares (both solutions, OpenCV's
// solvePnPGeneric with SOLVEPNP_IPPE_SQUARE) refined by our own Levenberg–Marquardt
// (thesis Eqs. 4.32–4.36). Residuals are pixel reprojection errors of undistorted points,
// r = (fx·mx/mz − fx·x_n, fy·my/mz − fy·y_n) (Eq. 4.34 as corrected in the errata; the
// principal point cancels on undistorted normalised points). Parameters: translation t
// (metres) and a rotation increment δω applied on the left, R ← exp(δω)·R (instead of the
// thesis's Rx·Ry·Rz Euler angles of Eq. 4.35, which have a singularity); the LM step is
// Eq. 4.36 with Marquardt's diagonal scaling. Frames: corners_n are normalised image
// coordinates in C of the corners of marker_corners_O(side) (labels 1..4); output X_CO.
// Covariance: sigma²·(JᵀJ)⁻¹ over [t; δω] (camera frame), sigma² = max(SSR/(2N−6), floor²).

#include <array>
#include <optional>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::vision {

struct PoseLmOptions {
  int max_iterations = 20;
  double sigma_floor_px = 0.05;  ///< lower bound of the residual sigma used for the covariance
  /// With a previous pose: take the IPPE branch closer in rotation to it unless its
  /// reprojection RMS exceeds best·flip_rms_factor + flip_rms_slack_px.
  double flip_rms_factor = 3.0;
  double flip_rms_slack_px = 0.5;
};

struct PoseLmResult {
  bool ok = false;              ///< false only for degenerate input (then X_CO is identity)
  Pose X_CO = Pose::Identity();
  double reprojection_rms_px = 0;
  double ambiguity_ratio = 0;   ///< RMS of X_CO / other_rms_px (> 1 when the prior chose the worse fit; 0 if no other)
  /// The best solution other than X_CO (turned by more than 1° from it), refined, and its
  /// RMS; has_other false when there is none (then other_rms_px = reprojection_rms_px).
  bool has_other = false;
  Pose X_CO_other = Pose::Identity();
  double other_rms_px = 0;
  bool used_prior = false;      ///< the prior decided between the two branches
  Mat6 covariance = Mat6::Zero();
  int iterations = 0;           ///< LM iterations of the chosen solution
};

/// Refines X_CO in place by LM on normalised observations (fx, fy scale residuals to pixels).
/// Returns the final RMS in pixels; fills J^T J (6×6, pixel units) when `JtJ` is non-null.
double refine_pose_lm(const std::array<Vec3, 4>& points_O, const std::array<Vec2, 4>& corners_n, double fx,
                      double fy, Pose& X_CO, const PoseLmOptions& opt, Mat6* JtJ = nullptr, int* iterations = nullptr);

/// Residual vector (8, pixels) and its analytic Jacobian (8×6, columns [t; δω]).
void pose_residuals_jacobian(const std::array<Vec3, 4>& points_O, const std::array<Vec2, 4>& corners_n, double fx,
                             double fy, const Pose& X_CO, Eigen::Matrix<double, 8, 1>& r,
                             Eigen::Matrix<double, 8, 6>* J);

/// The smallest covariance estimate_square_pose reports for a square of side `side_m`
/// seen at X_CO: its four corners exact, the residual sigma at its floor
/// (`sigma_floor_px`): floor²·(JᵀJ)⁻¹ over [t; δω]. A consumer that receives a smaller
/// covariance than this can treat it as impossible for this detector.
Mat6 square_pose_covariance_floor(const Pose& X_CO, double side_m, double fx, double fy,
                                  double sigma_floor_px = PoseLmOptions{}.sigma_floor_px);

/// Full pose estimate of a square of side `side_m` from undistorted normalised corners.
PoseLmResult estimate_square_pose(const std::array<Vec2, 4>& corners_n, double side_m, double fx, double fy,
                                  const std::optional<Pose>& prior_X_CO, const PoseLmOptions& opt = {});

}  // namespace vgrasp::vision

#pragma once
// 3×4 projection matrices P (world frame W → pixels): linear calibration from
// 3D–2D pairs, decomposition into intrinsics / rotation / camera centre, and
// reprojection error. Paper: "Human-assisted virtual environment modeling for
// robots", Eq. (1) and §4.1. Errata (seeds README): Eq. (1) as printed fits an
// affine camera; the paper's matrices come from the 11-parameter fit with
// h34 = 1, implemented here, together with the better normalised DLT.
// Units: whatever the 3D points are in (metres in vgrasp; the paper used cm).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::stereo {

using Mat34 = Eigen::Matrix<double, 3, 4>;

/// Pixel of world point p_W through P (no distortion). Points behind the
/// camera still project (the sign is lost); see `depth_in_camera`.
Vec2 project(const Mat34& P, const Vec3& p_W);

/// The paper's Eq. (1) done as the usual 11-parameter linear least-squares
/// fit with h34 = 1. Needs ≥ 6 non-coplanar points; throws
/// std::invalid_argument when the sizes differ or fewer than 6 are given.
Mat34 calibrate_h34(const std::vector<Vec3>& p_W, const std::vector<Vec2>& uv_px);

/// Normalised DLT (Hartley & Zisserman Alg. 7.1: isotropic normalisation of
/// both point sets, SVD null vector, denormalisation); returned scaled so
/// that P(2,3) = 1 when that entry is not ~0 (the paper's convention), else
/// so that the point centroid has positive depth. Same preconditions.
Mat34 calibrate_dlt(const std::vector<Vec3>& p_W, const std::vector<Vec2>& uv_px);

/// P = s·K·[R_CW | t_CW] with K upper triangular, positive diagonal, K(2,2)=1.
struct CameraDecomposition {
  Mat3 K;          ///< fx = K(0,0), skew = K(0,1), cx = K(0,2), fy = K(1,1), cy = K(1,2); pixels
  Mat3 R_CW;       ///< world → camera-optical-frame rotation (det +1)
  Vec3 p_WC;       ///< camera centre in W (same unit as P's world)
  Pose X_WC;       ///< camera pose in W (rotation R_CW^T, translation p_WC)
  double scale;    ///< s (P = s·K·[R|t]); sign chosen so that s > 0
  Vec3 optical_axis_W() const { return R_CW.row(2).transpose(); }
};

/// RQ decomposition of P's left 3×3 block (Givens rotations), signs fixed so
/// K has a positive diagonal and det R = +1. Throws std::invalid_argument when
/// the left 3×3 block is singular (not a finite camera).
CameraDecomposition decompose(const Mat34& P);

/// Rebuild P = K·[R_CW | −R_CW·p_WC] (scaled so P(2,3) = 1 when possible).
Mat34 compose(const Mat3& K, const Mat3& R_CW, const Vec3& p_WC);

/// Depth of p_W along the camera's optical axis (positive in front).
double depth_in_camera(const Mat34& P, const Vec3& p_W);

struct ReprojectionReport {
  double rms_px = 0;
  double max_px = 0;
  double mean_px = 0;
  std::vector<double> per_point_px;
};

/// Reprojection error of the pairs through P. Throws when sizes differ.
ReprojectionReport reprojection_error(const Mat34& P, const std::vector<Vec3>& p_W,
                                      const std::vector<Vec2>& uv_px);

}  // namespace vgrasp::stereo

#pragma once
// Two-view triangulation. Linear: the paper's Eqs. (2)–(3), A·X = B with A
// 4×3 (errata: the print says 3×4) built from the rows u·h3 − h1, v·h3 − h2 of
// each camera, solved as X = (AᵀA)⁻¹AᵀB — in closed form on the 3×3 normal
// equations, so the batch API does no allocation. Optional Gauss–Newton
// refinement minimising the reprojection error in both images. Pixels are
// ideal (undistorted): call `undistort_pixels` first where distortion is known.
// Units: world points in P's world unit (metres in vgrasp).

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/stereo/camera_matrix.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::stereo {

/// Eq. (3) for one pair. std::nullopt when AᵀA is (numerically) singular,
/// e.g. both rays parallel.
std::optional<Vec3> triangulate(const Mat34& P_L, const Mat34& P_R, const Vec2& uv_L,
                                const Vec2& uv_R);

/// Eq. (3) for N pairs: columns of uv_L, uv_R (2×N) → columns of p_W (3×N,
/// preallocated by the caller). Singular pairs give NaN columns. Returns the
/// number of singular pairs. Throws std::invalid_argument on size mismatch.
int triangulate_batch(const Mat34& P_L, const Mat34& P_R,
                      const Eigen::Ref<const Eigen::Matrix2Xd>& uv_L,
                      const Eigen::Ref<const Eigen::Matrix2Xd>& uv_R,
                      Eigen::Ref<Eigen::Matrix3Xd> p_W);

struct RefinedPoint {
  Vec3 p_W;
  double rms_px;   ///< RMS reprojection error per image point (pixels), after refinement
  int iterations;
};

/// Gauss–Newton on the reprojection error Σ‖π(P_k·X) − uv_k‖² over both
/// images, starting from `initial` (e.g. Eq. (3)), analytic Jacobian; stops
/// when the step is below `step_tol` (world units) or after `max_iterations`.
RefinedPoint refine_reprojection(const Mat34& P_L, const Mat34& P_R, const Vec2& uv_L,
                                 const Vec2& uv_R, const Vec3& initial, int max_iterations = 10,
                                 double step_tol = 1e-12);

/// Eq. (3) followed by `refine_reprojection` for every pair (in place on p_W).
int triangulate_batch_refined(const Mat34& P_L, const Mat34& P_R,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& uv_L,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& uv_R,
                              Eigen::Ref<Eigen::Matrix3Xd> p_W, int max_iterations = 5);

/// Distorted (measured) pixels → ideal pixels of the same K (Brown model,
/// OpenCV's iterative inversion). Returns the input unchanged when the camera
/// has no distortion. Throws std::invalid_argument when `camera.validate()`
/// reports a problem.
std::vector<Vec2> undistort_pixels(const vision::CameraIntrinsics& camera,
                                   const std::vector<Vec2>& uv_distorted);

}  // namespace vgrasp::stereo

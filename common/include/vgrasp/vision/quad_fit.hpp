#pragma once
// Sub-pixel corners of a small convex quadrilateral by fitting an image model to the pixels
// themselves, for squares too small or too foreshortened for per-edge profile scans (a 5 cm
// marker 2 m away tilted 55° is a parallelogram of about 9 × 15 px; its edges leave no room
// for a scan clear of the neighbouring edges).
//
// Model of one scalar channel (the detector's projection of BGR on the inside − outside
// colour difference) at pixel centre p:
//   m(p) = a + b · Π_k Φ(s_k(p) / σ_k),
// s_k the signed distance of p from edge k (positive inside), Φ the normal CDF, σ_k the blur
// across edge k (optics, motion and the pixel's own area in one Gaussian; one σ for each pair
// of opposite edges, since motion blur widens the edges across its direction more than those
// along it), a the surround's level and b the contrast. For a Gaussian blur of a right-angled corner the product is exact; for other
// angles it rounds the corner slightly differently than the blur does, a bias well under the
// noise at these sizes (quad_fit_test measures it).
// Parameters: the four corners, a, b, the two σ (12). Levenberg–Marquardt on an analytic Jacobian,
// residuals weighted by Huber's rule (scale from the median absolute residual) so that an
// unrelated edge inside the window (the box's border, a neighbour) moves the corners little.
// Only pixels within `band_px` outside the starting quadrilateral take part, and none within
// `corner_exclusion_px` of a starting corner: there the product is not the blurred corner
// (at 60°/120° corners its bias reaches 0.06 px), so the corners follow from the edges.
// The corner covariance is σ_r²·(JᵀWJ)⁻¹ restricted to the corners, σ_r² the weighted
// residual variance (pixels minus 12 degrees of freedom).

#include <array>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vgrasp::vision {

struct QuadFitOptions {
  double band_px = 3.5;       ///< pixels this far outside the initial quad take part
  double sigma_init_px = 1.0; ///< starting blur
  double sigma_min_px = 0.3, sigma_max_px = 4.0;
  int max_iterations = 30;
  double huber_k = 1.5;       ///< Huber's threshold in robust sigmas
  /// Pixels this close to an initial corner are left out: there the product of edge
  /// profiles is not the blurred corner (its bias), so the corners follow from the edges.
  double corner_exclusion_px = 2.0;
  /// After the first pass, the band and the exclusion are at least these multiples of the
  /// larger blur it found (a motion-blurred square's corners spread further).
  double band_sigmas = 3.0, corner_exclusion_sigmas = 1.5;
  double band_max_px = 6.0;   ///< the band never wider than this
  /// Fits in a row, each from the previous one's corners (the pixels taking part, and those
  /// left out near the corners, are chosen around its starting corners): the second pass
  /// halves the worst errors on the cluttered scene sets (p90 0.48 → 0.17 px).
  int passes = 2;
};

struct QuadFitResult {
  bool ok = false;
  std::array<Eigen::Vector2d, 4> corners{};  ///< same order as the initial corners
  double level_out = 0, contrast = 0;
  std::array<double, 2> sigma_px{};  ///< blur across edges 0 and 2, across edges 1 and 3
  double residual_rms = 0;   ///< weighted, in channel units
  int pixels = 0, iterations = 0;
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();  ///< corners, px²
  const char* failure = "";  ///< why not ok (static text)
};

/// `channel`: CV_32F image (one channel); `origin`: the pixel position of its (0, 0) in the
/// coordinates the corners use; `init`: clockwise (y down) convex corners. The quadrilateral
/// with its band (and, after the first pass, the refined one's with up to `band_max_px`) must
/// lie inside `channel`.
QuadFitResult fit_quad_to_pixels(const cv::Mat& channel, const Eigen::Vector2d& origin,
                                 const std::array<Eigen::Vector2d, 4>& init, const QuadFitOptions& opt = {});

}  // namespace vgrasp::vision

#pragma once
// Operator-guided feature extraction (§2.2 of the paper): in a rectangle the
// operator draws, detect edges with the chosen operator and threshold, keep
// the dominant connected edge chain (the paper's "region following", so noise
// does not pull the fit), then fit a line (total least squares) or an ellipse
// (direct least squares, Fitzgibbon et al. 1999, in the numerically stable
// Halir–Flusser form; optionally after mapping points through K⁻¹), and find
// vertices as the intersection of two or more lines. Image coordinates are
// pixels, OpenCV convention (centre of pixel (i, j) at u = i, v = j);
// results are sub-pixel. Expected failures ("no edge found", "lines
// parallel", ...) are statuses, never exceptions; a non-8-bit-grey image
// throws std::invalid_argument.

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::stereo {

enum class EdgeOperator { kRoberts, kSobel, kLaplacian, kKirsch, kThreshold };

enum class FeatureStatus {
  kOk,
  kRectOutsideImage,  ///< the rectangle does not overlap the image (or is empty)
  kNoEdgeFound,       ///< no response above threshold in the rectangle
  kTooFewPoints,      ///< an edge, but too few points for the requested fit
  kFitFailed,         ///< e.g. the points are not on an ellipse
  kLinesParallel,     ///< the lines meet at a too-small angle for a vertex
};
const char* to_string(FeatureStatus s);

struct EdgeOptions {
  EdgeOperator op = EdgeOperator::kSobel;
  /// Gradient operators (Roberts, Sobel, Kirsch) are scaled so that a sharp
  /// step of height h gives a response h (grey levels), and keep only local
  /// maxima along the gradient (sub-pixel by a parabola; for Kirsch, whose
  /// kernels are off-centre, the parabola runs on the Sobel profile);
  /// Laplacian: zero crossings of the Laplacian of Gaussian (σ = 1 px; the
  /// bare 3×3 Laplacian is too noise-sensitive) whose two sides differ by
  /// ≥ 2·threshold (sub-pixel, linear);
  /// kThreshold: the boundary of {I ≥ threshold}, points midway between the
  /// boundary pixels.
  double threshold = 30.0;
  /// Region following: keep only the largest 8-connected chain of edge pixels.
  bool keep_dominant_chain = true;
};

struct EdgePoints {
  FeatureStatus status = FeatureStatus::kNoEdgeFound;
  std::vector<Vec2> points_px;  ///< sub-pixel edge points (full-image coordinates)
  int detected = 0;             ///< points above threshold before region following
};

/// Edge points of `gray` (CV_8UC1) inside `rect` (clipped to the image).
EdgePoints detect_edges(const cv::Mat& gray, const cv::Rect& rect, const EdgeOptions& options);

/// A 2-D line n·x = c with ‖n‖ = 1 (pixels unless stated otherwise).
struct Line2 {
  Vec2 point;      ///< centroid of the fitted points
  Vec2 direction;  ///< unit
  Vec2 normal;     ///< unit, direction rotated by +90°
  double c = 0;    ///< n·x = c
  double rms_residual = 0, max_residual = 0;  ///< orthogonal distances of the points
  int n_points = 0;
  double distance(const Vec2& x) const { return normal.dot(x) - c; }
};

/// Total least squares (orthogonal regression). std::nullopt for < 2 points
/// or coincident points.
std::optional<Line2> fit_line(const std::vector<Vec2>& points);

/// A conic x̃ᵀ·Q·x̃ = 0 (x̃ = [x y 1]) that is an ellipse, with its geometry.
struct Ellipse2 {
  Mat3 Q;            ///< symmetric, scaled to ‖Q‖_F = 1
  Vec2 centre;
  double a = 0, b = 0;  ///< semi-axes, a ≥ b
  double angle = 0;     ///< of the major axis from +x (radians)
  Vec2 major_end_1, major_end_2;  ///< ends of the major axis (the paper's A, C)
  double rms_residual = 0;        ///< first-order geometric (Sampson) distance of the points
  int n_points = 0;
};

/// Direct least-squares ellipse (Fitzgibbon/Halir–Flusser) after isotropic
/// normalisation of the points. std::nullopt for < 6 points or when the best
/// conic is not an ellipse.
std::optional<Ellipse2> fit_ellipse(const std::vector<Vec2>& points);

/// First-order geometric (Sampson) distance of x to the conic Q (Q's units).
double sampson_distance(const Mat3& Q, const Vec2& x);

/// An ellipse outline is often split into several edge chains (occlusion,
/// contact with another surface) and a rectangle can catch a few foreign
/// edges (e.g. a cylinder's silhouette lines leaving its cap): fit all the
/// points, then repeatedly keep those within max(min_band, robust band)
/// of the current fit (Sampson distance; median + 3·1.4826·MAD) and refit. `inliers` (optional)
/// receives the kept points. std::nullopt as fit_ellipse.
std::optional<Ellipse2> fit_ellipse_trimmed(const std::vector<Vec2>& points, double min_band = 1.0,
                                            int iterations = 6, std::vector<Vec2>* inliers = nullptr);

/// Geometry of the conic Q; std::nullopt when it is not a real ellipse.
std::optional<Ellipse2> ellipse_from_conic(const Mat3& Q);

/// The ellipse mapped by a homography H (x' ~ H·x): Q' = H⁻ᵀ·Q·H⁻¹.
std::optional<Ellipse2> transform_ellipse(const Ellipse2& e, const Mat3& H);

struct LineFeature {
  FeatureStatus status = FeatureStatus::kNoEdgeFound;
  std::string reason;
  Line2 line;
  EdgePoints edges;
};
/// detect_edges + fit_line.
LineFeature fit_line_in_rect(const cv::Mat& gray, const cv::Rect& rect, const EdgeOptions& options);

struct EllipseFeature {
  FeatureStatus status = FeatureStatus::kNoEdgeFound;
  std::string reason;
  Ellipse2 ellipse_px;                   ///< in pixels
  std::optional<Ellipse2> ellipse_norm;  ///< in normalised coordinates K⁻¹·x̃, when K given
  EdgePoints edges;
};
/// detect_edges + fit_ellipse. With K, the fit is done on K⁻¹-mapped points
/// (removes the bias that skew and fx ≠ fy cause, seeds README) and
/// ellipse_px is its image through K.
EllipseFeature fit_ellipse_in_rect(const cv::Mat& gray, const cv::Rect& rect,
                                   const EdgeOptions& options,
                                   const std::optional<Mat3>& K = std::nullopt);

struct Vertex2 {
  FeatureStatus status = FeatureStatus::kLinesParallel;
  std::string reason;
  Vec2 point_px = Vec2::Zero();
  double rms_residual = 0;  ///< RMS distance from the vertex to the lines
};
/// Intersection of two lines, or the least-squares point of ≥ 3 lines
/// (min Σ (nᵢ·x − cᵢ)²). kLinesParallel when the lines' directions span less
/// than `min_angle_rad`; kTooFewPoints for < 2 lines.
Vertex2 intersect_lines(const std::vector<Line2>& lines, double min_angle_rad = 0.5 * M_PI / 180);

/// The operator's vertex (§2.2, Fig. 3): one line fitted per rectangle, then
/// `intersect_lines`. On failure, `failed_rect` is the index of the first
/// rectangle that gave no line (−1 when the lines themselves failed, e.g.
/// parallel) and `reason` names it.
struct VertexFeature {
  FeatureStatus status = FeatureStatus::kNoEdgeFound;
  std::string reason;
  int failed_rect = -1;
  Vertex2 vertex;
  std::vector<LineFeature> lines;
};
VertexFeature vertex_from_rects(const cv::Mat& gray, const std::vector<cv::Rect>& rects,
                                const EdgeOptions& options);

}  // namespace vgrasp::stereo

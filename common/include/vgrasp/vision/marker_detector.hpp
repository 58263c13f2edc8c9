#pragma once
// Fast coloured-square marker detector (thesis §4.1–4.3 and §6.1, made fast and sub-pixel).
//
// Per frame (BGR, CV_8UC3, any size matching `cam`):
//  1. find:    HSV test through a 32³ colour table (rebuilt when the range changes) on a
//              grid decimated by `find_step_px`, 8-connected components, largest blob
//              (full frame; skipped when tracking);
//  2. segment: the exact fused per-pixel HSV test (hue wraps around red; saturation and
//              value ranges; OpenCV's cvtColor rounding) at a step chosen from the blob size, in its bounding
//              box (or the tracking window); optional opening + dilation 3×3 on that grid (the
//              thesis's cleaning; off by default: with it 362/500 instead of 490/500 views were
//              detected, the dilated outline moving the hull corners); the largest blob's
//              convex hull (immune to holes; noise specks are not the largest blob), and its quadrilateral
//              (farthest-point rule); solidity and quad/hull area checks;
//  3. corners: Harris response (Eq. 4.1–4.5, k = 0.04, 3×3 block) in a small window around
//              each hull corner, strongest point = first estimate (the thesis's Harris step);
//  4. refine:  per edge, gradient-weighted centroid of the 1-D profile across the edge at
//              each pixel column/row (channel = projection of BGR on the inside−outside
//              colour difference), undistorted (exact Brown inverse), total-least-squares
//              line fit (as the paper 000 §2.2 does for vertices), corners = intersections
//              of neighbouring lines; two passes. Alternative: cv::cornerSubPix.
//              A square of at most pixel_fit_max_side_px whose edges leave too little room
//              for clean scans (or whose blob outline, under the operator's click, is too
//              ragged to test): a fit of an image model to its pixels (quad_fit.hpp),
//              published only where the operator clicked or the track predicted it.
//  5. pose:    estimate_square_pose (pose_lm.hpp) on the undistorted corners.
// Labels (see marker_types.hpp): corners are ordered clockwise in the image; without a
// previous detection, label 1 is the corner whose direction from the square's centre is
// nearest the image's up-left diagonal (thesis rule generalised: correct for in-plane
// rotations in (−45°, +45°)); while tracking, the cyclic order closest to the predicted
// previous corners is kept, so labels stay stable through any rotation.
// Not a clean square (touching the image border, occluded, too small, not convex or not
// quadrilateral, bent edges, poor square fit) → found = false with `lost_reason`.
// Tracking: after a detection the constant-velocity prediction of the corners is refined
// directly (edge lines; no segmentation) when the colour inside still matches; else the
// window around the prediction is segmented; if that fails, the same call searches the
// full frame.
// Buffers live in MarkerWorkspace (reused); what still allocates per frame: cv::convexHull's
// and cv::solvePnPGeneric's internals (small) and `lost_reason` when a frame is lost.
// Throws std::invalid_argument on an invalid config, camera or image type (values printed).

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/marker_types.hpp"
#include "vgrasp/vision/pose_lm.hpp"

namespace vgrasp::vision {

enum class CornerRefinement { kEdgeLines, kCornerSubPix, kHarrisOnly };

struct MarkerDetectorConfig {
  HsvRange hsv = default_red_range();
  double marker_side_m = 0.10;
  CornerRefinement refinement = CornerRefinement::kEdgeLines;  ///< kEdgeLines is more accurate (see test)
  int find_step_px = 4;             ///< decimation of the full-frame search
  int min_blob_samples = 4;         ///< at find_step_px
  double min_side_px = 5;           ///< shortest refined side
  double border_margin_px = 2;      ///< corners closer than this to the image border → LOST
  double min_solidity = 0.78;       ///< blob samples / lattice count of its convex hull
  double min_quad_hull_ratio = 0.88;///< area of the 4-corner quad / area of the hull
  double max_edge_rms_px = 0.6;     ///< line-fit residual (bent edge = occlusion)
  /// A square whose shortest side is at most this long, and whose edges leave too little room
  /// for clean profile scans, gets its corners from a fit of its pixels (quad_fit.hpp).
  /// 0 = never.
  double pixel_fit_max_side_px = 20;
  /// The pixel fit's corners: its own covariance plus this sigma per corner coordinate for
  /// what its model leaves out (motion blur's box, aliasing), and the pose-ambiguity test
  /// takes at least this corner sigma. Chosen on the cluttered tuning seeds, where those
  /// corners are off by 0.10 px rms on sharp images, 0.19 px blurred and 0.3 px under motion
  /// blur, while the fit alone claims a few hundredths.
  double pixel_fit_sigma_px = 0.15;
  /// The pose-ambiguity test's least corner sigma for edge-line corners of a square no longer
  /// than pixel_fit_max_side_px on its shortest side: on the cluttered tuning seeds they are
  /// off by 0.1 px (median) where their residuals say 0.02 (few scans; aliasing and blur at
  /// the corners). Not added to the covariance: on clean renders the lines' own model holds
  /// (covariance_consistency_test).
  double small_square_sigma_px = 0.10;
  /// A pixel fit whose corners are less certain than this (largest sigma, the above
  /// included) is LOST: on the tuning seeds the one fit beyond it had corners 1.5 px off.
  double pixel_fit_max_sigma_px = 0.4;
  /// Nor is a pixel fit narrower than this across (between opposite edges): a square seen
  /// nearly edge-on, whose blurred tips the fit cannot place.
  double pixel_fit_min_width_px = 4.0;
  double min_edge_support = 0.75;   ///< fraction of scans with a clean contrast step
  double max_reprojection_rms_px = 0.6;  ///< a clean square fits to ~0.05 px
  double max_split_ratio = 0.2;     ///< another same-colour blob this large, adjacent → LOST
  /// The colour 3 px outside one edge may differ from the other edges' by this fraction of
  /// the inside/outside contrast (a marker lies on one surface; more = an occluder's edge).
  /// 0 = off, the default: a marker nearly as wide as its face (the simulator's 5 cm on a
  /// 6 cm box) borders the background itself. 0.3 for photos of stickers with a margin
  /// (docs/perception.md; vision_server --max-surround-change).
  double max_surround_change = 0.0;
  int max_candidates = 8;           ///< blobs tried by the full-frame search, largest first
  /// Without a click or a track, the largest passing square is taken only when its area is
  /// at least this multiple of the next one's; else LOST (ambiguous candidates).
  double min_candidate_area_ratio = 2.0;
  /// The operator's click (pixels): the full-frame search takes the square under it, or
  /// none. Unset: no click.
  std::optional<Vec2> click_px;
  /// The previous pose picks the IPPE branch only when the corners are within
  /// max(prior_max_corner_px, prior_max_corner_frac · side) of the track's prediction.
  double prior_max_corner_px = 4.0;
  double prior_max_corner_frac = 0.15;
  /// Pose ambiguity (the planar flip): the other branch turns the marker by more than
  /// ambiguity_min_angle_deg and its summed squared residuals exceed the chosen one's by
  /// less than ambiguity_sigmas² corner variances (the corner sigma from the edge fits), with
  /// no verified track to decide → MarkerDetection::pose_ambiguous. 4 sigmas: no wrong
  /// branch published in 1000 cluttered views (tuning seeds; 21 % ambiguous).
  double ambiguity_min_angle_deg = 5.0;
  double ambiguity_sigmas = 4.0;
  /// The corner noise model behind the published covariance (edge-line refinement): each
  /// edge line's residual variance times this factor (neighbouring edge samples share blur
  /// and noise, so the fit's residuals understate its error), floored at this sigma.
  /// Checked on rendered views (covariance_consistency_test: corner_sigma_px chosen on seed
  /// 77, seed 91 held out; the factor is 1: the line fits' own residuals).
  double corner_noise_factor = 1.0;
  double corner_sigma_floor_px = 0.005;
  /// Plus an independent error per corner coordinate (what the lines do not explain: the
  /// pixel lattice, the blur's rounding of the corner), sigma in pixels.
  double corner_sigma_px = 0.003;
  /// An edge whose bright side is clipped (a channel at 254–255: overexposure) is pulled
  /// towards the dark side, the same way on all four: a bias the residuals cannot show. Its
  /// line offset gets this sigma times the share of clipped scans, shared by the four lines
  /// (chosen at exposure ×1.3, blur 0.7 px on seed 77: translation NEES 38 → about 1).
  double saturation_bias_px = 0.03;
  bool thesis_morphology = false;   ///< opening + dilation 3×3 before labelling (see above)
  bool tracking = true;
  double roi_margin_frac = 0.35;    ///< tracking window margin, fraction of the marker side
  double roi_margin_min_px = 12;
  PoseLmOptions pose;
  /// Empty when usable, else which field is wrong.
  std::string validate() const;
};

/// Preallocated buffers and the tracking state (one per camera stream; not thread-safe).
struct MarkerWorkspace {
  std::vector<std::uint8_t> mask, mask2;
  std::vector<std::int32_t> label;
  std::vector<std::int32_t> stack;
  std::vector<cv::Point> pts, hull;
  std::vector<float> profile;
  std::vector<std::uint8_t> lut;  ///< 32³ HSV-range table for the decimated search
  HsvRange lut_range;
  cv::Mat grey_patch;
  // Tracking state.
  bool have_prev = false, have_prev2 = false;
  std::array<Vec2, 4> prev_corners{}, prev2_corners{};
  Pose prev_X_CO = Pose::Identity();
  bool prev_ambiguous = false;      ///< the previous pose was ambiguous (a weak prior)
  int frames_since_full = 0;
  void reset_tracking() { have_prev = have_prev2 = false; }
};

/// Detects the marker in `bgr` and fills `out` (capacity reused). Updates the tracking state.
void detect_marker(const cv::Mat& bgr, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg,
                   MarkerWorkspace& ws, MarkerDetection& out);

/// Convenience overload returning by value.
MarkerDetection detect_marker(const cv::Mat& bgr, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg,
                              MarkerWorkspace& ws);

/// The fused HSV test of one BGR pixel (exposed for tests: equals cvtColor+inRange). The
/// whole-image form, an HSV image to a mask, is hsv_range_mask (naive_pipeline.hpp).
bool hsv_in_range(std::uint8_t b, std::uint8_t g, std::uint8_t r, const HsvRange& range);

/// Labels four clockwise corners: first-frame rule (index of label 1 = up-left-most direction).
int first_label_index(const std::array<Vec2, 4>& clockwise_px);

}  // namespace vgrasp::vision

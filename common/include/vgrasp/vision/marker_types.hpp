#pragma once
// Types shared by every marker detector (the plain thesis pipeline and the fast one).
//
// Marker frame O: origin at the square's centre, x right, y up (seen facing the
// marked face, upright), z out of the face towards the viewer — the ArUco /
// SOLVEPNP_IPPE_SQUARE convention. Corner labels, in O (side s):
//   1 = (-s/2, +s/2, 0) top-left      2 = (+s/2, +s/2, 0) top-right
//   4 = (-s/2, -s/2, 0) bottom-left   3 = (+s/2, -s/2, 0) bottom-right
// i.e. clockwise in the image starting top-left.

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::vision {

/// Colour selection in OpenCV's HSV scale: hue 0..179, saturation and value 0..255.
/// Hue wraps around red: hue_min > hue_max selects [hue_min, 179] ∪ [0, hue_max].
struct HsvRange {
  int hue_min = 0, hue_max = 179;
  int sat_min = 0, sat_max = 255;
  int val_min = 0, val_max = 255;
  bool wraps() const { return hue_min > hue_max; }
  /// Empty string when valid; otherwise which field is out of range.
  std::string validate() const;
};

/// The red of the synthetic marker, a reasonable start before the operator picks.
HsvRange default_red_range();

/// "HMIN,HMAX,SMIN,SMAX,VMIN,VMAX" (OpenCV's scale, HMIN > HMAX wraps). Throws
/// std::invalid_argument naming what was expected, or the field out of range.
HsvRange parse_hsv_range(const std::string& text);

/// Per-stage processing times, microseconds, in pipeline order.
using StageTimes = std::vector<std::pair<std::string, std::uint32_t>>;

/// One frame's detection result. When `found` is false only `lost_reason` and
/// `stage_times` are meaningful; no pose is ever reported that did not come from the frame.
struct MarkerDetection {
  bool found = false;
  std::string lost_reason;
  std::array<Vec2, 4> corners_px{};  ///< labels 1..4 at indices 0..3, pixels
  Vec2 centre_px = Vec2::Zero();     ///< image of the square's centre (diagonal intersection)
  Pose X_CO = Pose::Identity();      ///< marker in camera, metres
  double reprojection_rms_px = 0;
  /// Of [t (m); δω (rad)], camera frame: δω is the small rotation applied on the left,
  /// R_CO ← exp(δω)·R_CO (both detectors).
  Mat6 covariance = Mat6::Zero();
  /// Reprojection RMS of X_CO / of X_CO_alternative: above 1 when a verified track chose
  /// the branch that fits less well; 0 when there is no other solution.
  double ambiguity_ratio = 0;
  /// The other pose solution (the planar flip) and its reprojection RMS; how far it turns
  /// the marker from X_CO. pose_ambiguous: it fits about as well and nothing decided
  /// between them (fast detector only; see MarkerDetectorConfig::ambiguity_*).
  Pose X_CO_alternative = Pose::Identity();
  double alternative_rms_px = 0;
  double alternative_angle_deg = 0;
  bool pose_ambiguous = false;
  int candidates = 0;                ///< squares that passed every check in the full-frame search
  StageTimes stage_times;
  // Added by the fast detector (marker_detector.hpp); zero/false from other detectors.
  bool tracked = false;              ///< found inside the tracking window (no full-frame search)
  double edge_fit_rms_px = 0;        ///< worst of the four edge-line fit residuals, pixels
  /// The square was too small for edge lines; its corners come from a fit of its pixels
  /// (quad_fit.hpp), and edge_fit_rms_px is then the corners' largest standard deviation.
  bool pixel_fit = false;
  /// The corners' squared residuals from the fitted square over what their noise model
  /// expects (about 1 for a square; far above: the corners are not a square's).
  double square_fit_ratio = 0;
};

/// The four corners of a square of side `side_m` in frame O, labels 1..4.
std::array<Vec3, 4> marker_corners_O(double side_m);

}  // namespace vgrasp::vision

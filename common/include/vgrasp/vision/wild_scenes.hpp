#pragma once
// Cluttered scenes for evaluating marker detection the way a new user's photos would test
// it: a red square on a box in a room with red-brown wooden furniture, floor and table,
// smaller red / orange / pink / magenta objects around (never square: a red square is a
// marker), a colour cast and exposure
// change, sensor noise (σ up to 8 grey levels), optical and motion blur, markers of 5 and
// 10 cm at 0.4–3 m, tilted up to 60°, any in-plane rotation.
//
// A scene is a pure function of (seed, kind): sample_wild_scene(s, k) is the same on every
// machine, so a set is named by its seed range. Kinds:
//   kVisible        the marker fully inside the image (corners ≥ 4 px from the border);
//   kPartlyOutside  at least one corner outside the image, at least one inside;
//   kHalfOccluded   an occluder (skin-coloured, grey, blue, black, brown, green: never the
//                   box's colour, which would leave a red rectangle on it, a legitimate
//                   tilted-square look-alike) in front of the marker hiding 35–65 % of it;
//   kAbsent         no marker (the box face is bare); decoys and furniture as usual.
// Only kVisible images may yield a pose; for the others any FOUND is wrong.
// Throws std::invalid_argument on an invalid camera.

#include <array>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/renderer.hpp"

namespace vgrasp::vision {

enum class WildKind { kVisible, kPartlyOutside, kHalfOccluded, kAbsent };

/// "visible", "partly_outside", "half_occluded", "absent".
const char* to_string(WildKind kind);

struct WildScene {
  std::uint64_t seed = 0;
  WildKind kind = WildKind::kVisible;
  MarkerScene scene;          ///< marker, box and every surface of the room (in frame O)
  RenderOptions render;       ///< cast, exposure, blur, motion blur, noise
  double distance_m = 0;      ///< camera to marker centre
  double tilt_deg = 0;        ///< angle between the marker's normal and the line of sight's reverse
  int wooden_surfaces = 0;    ///< red-brown panels, table top and floor among them
  int decoys = 0;             ///< red / orange / pink / magenta objects
  double occluded_fraction = 0;  ///< kHalfOccluded: share of the marker's area hidden
  /// One line: seed, kind, side, distance, tilt, cast, noise, blur.
  std::string describe() const;
};

/// The scene for (seed, kind), seen through `cam` (the view is placed so that the marker's
/// image satisfies the kind).
WildScene sample_wild_scene(std::uint64_t seed, WildKind kind, const CameraIntrinsics& cam);

struct WildRender {
  cv::Mat image;                 ///< CV_8UC3
  RenderResult truth;            ///< ground-truth corners and pose (meaningful for kVisible)
  double min_side_px = 0;        ///< shortest side of the marker's image
  Vec2 click_px = Vec2::Zero();  ///< where an operator would click: the marker's centre
};

WildRender render_wild_scene(const CameraIntrinsics& cam, const WildScene& scene, RenderWorkspace& ws);

/// A detection against the ground truth of its image, modulo the square's four-fold
/// symmetry (the labelling that fits the corners best is used for the pose too).
struct TruthError {
  double corner_px = 0;       ///< mean distance of the four corners
  double translation_m = 0;
  double translation_frac = 0;  ///< of the distance to the marker
  double rotation_deg = 0;
  /// The definition of a wrong pose: rotation > 10° or translation > 10 % of the
  /// distance (or corners more than 2 px off: another object).
  bool wrong() const { return rotation_deg > 10 || translation_frac > 0.10 || corner_px > 2.0; }
};

/// The ground truth in a detection's labelling: the square is four-fold symmetric, so the
/// truth's labels are shifted cyclically to fit `corners_px` best and its marker frame turned
/// with them (−s·90° about z). `corner_px`: the mean corner distance after the shift.
Pose truth_in_detection_labels(const std::array<Vec2, 4>& truth_corners_px, const Pose& truth_X_CO,
                               const std::array<Vec2, 4>& corners_px, double* corner_px = nullptr);

TruthError compare_to_truth(const std::array<Vec2, 4>& truth_corners_px, const Pose& truth_X_CO,
                            const std::array<Vec2, 4>& corners_px, const Pose& X_CO);

}  // namespace vgrasp::vision

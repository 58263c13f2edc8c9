#pragma once
// The modelling pipeline (§2–§3 of the paper) from an operator script, the
// stereo images of each view and the rig calibration to a scene: per
// object, the image features (edges, lines, ellipses, vertices — kept for
// the overlay images), the triangulated points and the primitives; per
// view, its pose in the scene frame (view 0's world): registered first to the
// placed view it shares most points with, then all views adjusted together; the part-mating checks and
// the known-size checks. Pure computation; one object's failure never
// stops the others (it is reported in that object's `error`).

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/stereo/edge_features.hpp"
#include "vgrasp/stereo/operator_script.hpp"
#include "vgrasp/stereo/part_mating.hpp"
#include "vgrasp/stereo/primitives.hpp"
#include "vgrasp/stereo/registration.hpp"
#include "vgrasp/stereo/stereo_rig.hpp"

namespace vgrasp::stereo {

/// The two grey images of one view (CV_8UC1; colour images are converted).
/// An empty image means it could not be read; `missing_reason` says why.
struct ViewImages {
  cv::Mat image[2];
  std::string missing_reason[2];
};

/// One operator rectangle's result, kept for the overlays.
struct FeatureTrace {
  int image = 0;       ///< 0 left, 1 right
  std::string label;   ///< "box/vertex 2/left/rect 1"
  cv::Rect rect;
  FeatureStatus status = FeatureStatus::kNoEdgeFound;
  std::string reason;                ///< why it failed, or why an ok line was left out of its vertex
  std::vector<Vec2> edge_points_px;  ///< measured (distorted) pixels, as detected
  /// Fitted to the undistorted edge points: in ideal pixels (to_measured_pixel
  /// maps it back onto the image, where a straight edge of a distorting lens is curved).
  std::optional<Line2> line;
  std::optional<Ellipse2> ellipse;   ///< likewise fitted in ideal pixels
};

struct MeasuredPoint {
  std::string name;
  Vec3 p_W = Vec3::Zero();            ///< in the scene frame
  Vec2 uv_px[2];                      ///< measured (vertex intersections), left / right
  double line_rms_px[2] = {0, 0};     ///< RMS distance of the vertex to its lines
  double reprojection_rms_px = 0;     ///< after the non-linear refinement
};

using PrimitiveGeometry = std::variant<Cuboid, Sphere, Cylinder, Cone, Pyramid, PlanarRect>;

struct Primitive {
  std::string name;  ///< "box", or "desk/top", "desk/leg 2"
  PrimitiveGeometry geometry;
  /// Named dimensions (metres) and residuals (metres, radians or pixels as
  /// the name's suffix says: _m, _rad, _px, _ratio), for reports.
  std::vector<std::pair<std::string, double>> dimensions_m;
  std::vector<std::pair<std::string, double>> residuals;
  Pose X_WO() const;
};

struct ObjectResult {
  std::string name, label;
  PrimitiveType type = PrimitiveType::kCuboid;
  std::string view;              ///< where it was measured (first view for merged objects)
  std::vector<std::string> seen_in_views;
  bool ok = false;
  std::string error;             ///< why not ok: names the object, feature and rectangle
  std::vector<MeasuredPoint> points;
  std::vector<Primitive> primitives;
  std::vector<FeatureTrace> features;  ///< every rectangle's trace (for overlays)
  /// For spheres: the radius by the corrected Eqs. (4)–(6) next to the
  /// cone-tangency solution that the primitive uses.
  std::optional<double> sphere_radius_paper_corrected_m;
};

/// A view's shared points after the joint adjustment of all views: each one's
/// distance to its scene position (the mean over the views that measured it).
struct ViewAdjustment {
  std::vector<std::string> points;  ///< "object/point"
  std::vector<double> residuals_m;
  double rms_m = 0, max_m = 0;
};

struct ViewResult {
  std::string name;
  bool ok = false;
  std::string error;
  Pose X_scene_view = Pose::Identity();  ///< the view's world in the scene frame (after the adjustment)
  /// The pairwise registration that placed the view first (views ≥ 1): to the
  /// placed view it shares most points with (`registered_to`).
  std::optional<RegistrationResult> registration;
  std::string registered_to;
  std::vector<std::string> common_points;  ///< "object/point" used by that registration
  std::optional<ViewAdjustment> adjustment;  ///< when ≥ 2 views were placed and adjusted jointly
};

struct MatingCheck {
  std::string name;
  bool ok = false;
  std::string error;
  MatingResult result;
};

struct SizeCheckResult {
  KnownSize known;
  bool ok = false;
  std::string error;
  double measured_m = 0, error_m = 0, relative_error = 0;
};

struct Scene {
  std::string name;
  std::vector<ViewResult> views;
  std::vector<ObjectResult> objects;   ///< merged: one per object name, scene frame
  /// Per view, the objects as measured in that view's own world (before the
  /// registration moved them), for the overlays of that view's images.
  std::vector<std::vector<ObjectResult>> local_objects;
  std::vector<MatingCheck> mating;
  std::vector<SizeCheckResult> size_checks;
  std::vector<std::string> errors;     ///< every problem, one line each
  int objects_ok() const;
};

struct ModellingOptions {
  bool refine_points = true;       ///< Gauss–Newton on the reprojection error after Eq. (3)
  CayleyOptions cayley;
  /// After the pairwise registrations, adjust all views together over every
  /// shared point (register_jointly); false keeps the pairwise poses.
  bool joint_adjustment = true;
};

/// Builds the scene. `images[k]` belongs to `script.views[k]`; throws
/// std::invalid_argument only when the sizes differ or the rig is invalid
/// (bad input to the library, not bad measurements).
Scene build_scene(const OperatorScript& script, const std::vector<ViewImages>& images,
                  const StereoRig& rig, const ModellingOptions& options = {});

/// One object in one view, in that view's world.
ObjectResult build_object(const ObjectSpec& object, const ViewImages& images,
                          const StereoRig& rig, const ModellingOptions& options = {});

/// "cuboid", "sphere", "cylinder", "cone", "pyramid" or "rectangle".
const char* primitive_kind(const Primitive& p);

/// The same primitive moved by X (p' = X·p), dimensions unchanged.
Primitive transformed(const Primitive& p, const Pose& X);

/// 3-D polylines outlining the primitive (edges of boxes, rims of
/// cylinders/cones, three great circles of a sphere), for wireframes.
std::vector<std::vector<Vec3>> wireframe(const Primitive& p);

}  // namespace vgrasp::stereo

#pragma once
// Primitive models built from stereo measurements (§2.1 of the paper). Every
// primitive carries its pose X_WO (object frame O in the world W), its
// dimensions in metres and the residuals of the measurements it was built
// from. Degenerate measurements (coincident points, left-handed vertex
// order, non-ellipse conics, ...) are normal results with ok = false and a
// reason; nothing here throws on measured data.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/stereo/camera_matrix.hpp"

namespace vgrasp::stereo {

// ---------------------------------------------------------------- cuboid
// Vertex convention (the paper's Fig. 1 names vertices 1, 2, 3, 6):
//
//            8 ------------ 7
//           /|             /|
//          5 ------------ 6 |        z (height: 2 → 6)
//          | |            | |        |   y (width: 2 → 3)
//          | 4 -----------|-3        |  /
//          |/             |/         | /
//          1 ------------ 2          +------ x (length: 1 → 2)
//
// 1, 2, 3 are consecutive corners of the base face and 6 is above 2, so the
// three measured edges meet at vertex 2 and (1→2, 2→3, 2→6) is right-handed.
// O: origin at the box centre, axes along length, width, height.
struct Cuboid {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();
  Vec3 size_m = Vec3::Zero();          ///< length, width, height
  std::array<Vec3, 8> corners_W{};     ///< 1..8 of the figure at index 0..7, of the fitted box
  double rms_vertex_residual_m = 0;    ///< the 4 measured vertices vs the fitted box
  double max_orthogonality_error_rad = 0;  ///< largest |angle − 90°| among the 3 measured edges
};
Cuboid cuboid_from_vertices(const Vec3& p1, const Vec3& p2, const Vec3& p3, const Vec3& p6);

// ---------------------------------------------------------------- sphere
// From one ellipse (the sphere's outline) per image, cameras P_L, P_R.
struct Sphere {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();  ///< translation = centre, rotation = identity
  double radius_m = 0;
  double radius_L_m = 0, radius_R_m = 0;  ///< per camera
  double centre_ray_gap_m = 0;            ///< closest approach of the two centre rays
  Vec3 centre_W() const { return X_WO.translation(); }
};

/// Eqs. (4)–(6) exactly as printed (with (v−v0)/k2² unsquared, r2 from
/// (u2, v2), r3 from (u2 − u1, v2 − v1)); k1 = fx, k2 = fy, (u0, v0) the
/// principal point. Kept only as a regression guard: the radius comes out
/// about 94 % too small (seeds README). A*/C* are the major-axis ends, pixels.
Sphere sphere_paper_printed(const Mat34& P_L, const Mat34& P_R, const Vec2& A_L, const Vec2& C_L,
                            const Vec2& A_R, const Vec2& C_R);

/// Eqs. (4)–(6) with the errata: n(u, v) = K⁻¹·[u v 1] (the errata's
/// ((u−u0)/k1, (v−v0)/k2, 1) plus skew), r = ‖n(A)‖/‖n(C)‖, bisector
/// u2 = (u1 + r·u3)/(1 + r), α the full angle AOC from r1 = ‖n(A)‖,
/// r2 = ‖n(C)‖, r3 = ‖n(C) − n(A)‖, the centre triangulated from the two
/// bisector points (Eq. 3) and radius = Z·sin(α/2) averaged over the cameras.
/// Exact when A, C are the ends of the major axis of the outline fitted in
/// normalised coordinates (see `major_axis_ends_px`).
Sphere sphere_paper_corrected(const Mat34& P_L, const Mat34& P_R, const Vec2& A_L,
                              const Vec2& C_L, const Vec2& A_R, const Vec2& C_R);

/// The ends of the major axis of an outline conic fitted in normalised
/// coordinates (K⁻¹-mapped points), mapped to pixels through K. std::nullopt
/// when the conic is not an ellipse.
std::optional<std::pair<Vec2, Vec2>> major_axis_ends_px(const Mat3& Q_norm, const Mat3& K);

/// The exact solution: the outline conic Q (pixels) back-projects to the
/// cone of rays tangent to the sphere, a circular cone whose axis passes
/// through the centre and whose half-angle θ satisfies sin θ = r/d. The
/// centre is the midpoint of the two axes' closest approach; r = d·sin θ per
/// camera, averaged.
Sphere sphere_cone_tangency(const Mat34& P_L, const Mat34& P_R, const Mat3& Q_L_px,
                            const Mat3& Q_R_px);

// ---------------------------------------------------------------- circle
// A 3-D circle from its two image conics (pixels): in each view the cone of
// rays has two circular sections per direction (closed form, eigenvectors
// of the cone); the normals that agree between the views are kept, the
// centre is triangulated from the two centre rays, the radius scaled by it.
struct Circle3 {
  bool ok = false;
  std::string reason;
  Vec3 centre_W = Vec3::Zero();
  Vec3 normal_W = Vec3::UnitZ();  ///< unit; sign: pointing towards the left camera
  double radius_m = 0;
  double normal_disagreement_rad = 0;  ///< between the two views' normals
  double centre_ray_gap_m = 0;
  double radius_disagreement_m = 0;    ///< |r_L − r_R|
};
Circle3 circle_from_conics(const Mat34& P_L, const Mat34& P_R, const Mat3& Q_L_px,
                           const Mat3& Q_R_px);

// ---------------------------------------------------------------- cylinder, cone, pyramid
struct Cylinder {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();  ///< origin mid-axis, z along the axis (end 1 → end 2)
  double radius_m = 0, height_m = 0;
  double end_tilt_rad = 0;           ///< largest angle between an end normal and the axis
  double radius_difference_m = 0;    ///< between the two ends
};
Cylinder cylinder_from_end_circles(const Circle3& end1, const Circle3& end2);

struct Cone {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();  ///< origin at the base centre, z towards the apex
  double base_radius_m = 0, height_m = 0;
  double axis_tilt_rad = 0;  ///< angle between the base normal and base-centre → apex
};
Cone cone_from_base_and_apex(const Circle3& base, const Vec3& apex_W);

struct Pyramid {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();  ///< origin at the base centroid, z towards the apex, x → vertex 0
  std::vector<Vec3> base_W;      ///< measured base vertices projected onto the fitted base plane
  Vec3 apex_W = Vec3::Zero();
  double height_m = 0;
  double base_planarity_rms_m = 0;
};
/// A polygonal pyramid from ≥ 3 base vertices (in order around the base) and the apex.
Pyramid pyramid_from_vertices(const std::vector<Vec3>& base_W, const Vec3& apex_W);

// ---------------------------------------------------------------- composites
/// A table (§2.1.4): the top cuboid plus one measured leg cuboid; the legs
/// are assumed symmetric, so the other three are the measured one mirrored
/// through the top's two vertical symmetry planes (x–z and y–z of the top).
struct Table {
  bool ok = false;
  std::string reason;
  Cuboid top;
  std::array<Cuboid, 4> legs;  ///< legs[0] = the measured leg
};
Table table_from_top_and_leg(const Cuboid& top, const Cuboid& leg);

/// A planar rectangle (wall, door, window) by its corners in order around it.
struct PlanarRect {
  bool ok = false;
  std::string reason;
  Pose X_WO = Pose::Identity();  ///< origin at the centre, x along corner 0 → 1, z the normal
  double width_m = 0, height_m = 0;  ///< |0→1|, |1→2| (averaged with the opposite sides)
  double planarity_rms_m = 0;
  double max_orthogonality_error_rad = 0;
};
PlanarRect rectangle_from_corners(const std::array<Vec3, 4>& corners_W);

/// A wall with its openings (doors, windows): each opening's centre in the
/// wall's frame (x, y in the wall plane; z its offset from the plane).
struct Wall {
  PlanarRect wall;
  std::vector<PlanarRect> openings;
  std::vector<Vec3> opening_centres_O;
};
Wall wall_with_openings(const std::array<Vec3, 4>& wall_corners,
                        const std::vector<std::array<Vec3, 4>>& opening_corners);

}  // namespace vgrasp::stereo

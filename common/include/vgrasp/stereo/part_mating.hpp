#pragma once
// Vision-guided part mating (§4.2.4 of the paper): part 1 (the peg face,
// vertices 1, 2, 3) is to be inserted into part 2 (the opening, vertices
// 4, 5, 6; 7 = 4 + 6 − 5 completes the rectangle). Planes π1, π2 from three
// points each, the angle between their normals ("Angle-1" of Table 2), the
// distance between the planes, the projection 1′, 2′, 3′ of part 1's points
// onto π2 along π1's normal, the paper's three insertion conditions and the
// corrections (tilt, lift, shift) that would make them hold. World frame W,
// metres, radians.
//
//   part 2 (opening):  7 ---------- 6      part 1 (peg face):  3
//                      |            |  y                       |
//                      4 ---------- 5  → x              1 ---- 2
//   x along 4 → 5 (width), y along 5 → 6 (height), z = x × y (π2's normal).
//   Part 1: 1 → 2 along its width, 2 → 3 along its height.

#include <array>
#include <optional>
#include <string>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::stereo {

struct Plane3 {
  Vec3 point;   ///< a point on the plane (the centroid of the defining points)
  Vec3 normal;  ///< unit
  double signed_distance(const Vec3& p) const { return normal.dot(p - point); }
};
/// The plane through three points, normal (b − a) × (c − b) normalised;
/// std::nullopt when they are collinear.
std::optional<Plane3> plane_from_points(const Vec3& a, const Vec3& b, const Vec3& c);

struct MatingTolerances {
  double max_normal_angle_rad = 1.5 * 3.14159265358979323846 / 180;  ///< condition 0: π1 ∥ π2
  double max_edge_angle_rad = 1.5 * 3.14159265358979323846 / 180;    ///< condition (1)
  double margin_m = 0.0;  ///< extra clearance required inside the opening, conditions (2)–(3)
};

struct MatingResult {
  bool ok = false;  ///< false: degenerate input (see reason); nothing else is meaningful
  std::string reason;
  Plane3 plane_1, plane_2;
  double normal_angle_rad = 0;  ///< Table 2's Angle-1
  double edge_angle_rad = 0;    ///< between line 1′2′ and line 45 (Table 2's Angle-2)
  double distance_m = 0;        ///< centroid of 1, 2, 3 to π2, along π2's normal (Table 2's Distance)
  std::array<Vec3, 3> projected_W{};  ///< 1′, 2′, 3′ on π2
  std::array<Vec2, 3> projected_O{};  ///< 1′, 2′, 3′ in the opening frame (x, y above; origin 4)
  double width_1_m = 0, height_1_m = 0, width_2_m = 0, height_2_m = 0;
  bool planes_parallel = false;   ///< normal angle within tolerance
  bool condition_1 = false;       ///< line 1′2′ ∥ line 45
  bool condition_2 = false;       ///< 1′, 2′ between lines 47 and 56
  bool condition_3 = false;       ///< 2′, 3′ between lines 45 and 67
  bool can_insert = false;        ///< all of the above
  // Corrections to apply to part 1, in this order, about its centroid (all
  // zero when nothing is needed); lift and shift are those still needed
  // after the tilt and the twist:
  Vec3 tilt_axis_W = Vec3::UnitX();  ///< rotate part 1 about this axis ...
  double tilt_rad = 0;               ///< ... by this angle to make π1 ∥ π2
  double twist_rad = 0;              ///< in-plane rotation (about π2's normal) to make 1′2′ ∥ 45
  double lift_m = 0;   ///< move along +y (4 → 7) to centre 2′3′ between lines 45 and 67
  double shift_m = 0;  ///< move along +x (4 → 5) to centre 1′2′ between lines 47 and 56
};

MatingResult check_part_mating(const std::array<Vec3, 3>& part1_123,
                               const std::array<Vec3, 3>& part2_456,
                               const MatingTolerances& tolerances = {});

}  // namespace vgrasp::stereo

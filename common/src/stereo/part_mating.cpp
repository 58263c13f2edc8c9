#include "vgrasp/stereo/part_mating.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace vgrasp::stereo {

std::optional<Plane3> plane_from_points(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - b);
  const double scale = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), 1e-300});
  if (!(n.norm() > 1e-9 * scale)) return std::nullopt;
  return Plane3{(a + b + c) / 3.0, n.normalized()};
}

MatingResult check_part_mating(const std::array<Vec3, 3>& p1, const std::array<Vec3, 3>& p2,
                               const MatingTolerances& tol) {
  MatingResult r;
  const auto pi1 = plane_from_points(p1[0], p1[1], p1[2]);
  const auto pi2 = plane_from_points(p2[0], p2[1], p2[2]);
  if (!pi1 || !pi2) {
    r.reason = std::string("points of part ") + (pi1 ? "2" : "1") + " are collinear";
    return r;
  }
  r.plane_1 = *pi1;
  r.plane_2 = *pi2;
  const Vec3 n1 = pi1->normal, n2 = pi2->normal;
  // Orient n1 like n2 (the operator may list part 1's points either way).
  const Vec3 n1a = n1.dot(n2) < 0 ? Vec3(-n1) : n1;
  r.normal_angle_rad = std::atan2(n1a.cross(n2).norm(), n1a.dot(n2));
  if (!(n1a.dot(n2) > 1e-6)) {
    r.reason = "the parts' planes are perpendicular: part 1 cannot be projected onto part 2";
    return r;
  }
  // Project 1, 2, 3 onto π2 along n1: p + t·n1 with n2·(p + t·n1 − q) = 0.
  for (int i = 0; i < 3; ++i) {
    const double t = -pi2->signed_distance(p1[i]) / n2.dot(n1a);
    r.projected_W[i] = p1[i] + t * n1a;
  }
  r.distance_m = std::abs(pi2->signed_distance(pi1->point));
  // Opening frame: origin 4, x along 4 → 5, y in-plane towards 6/7.
  const Vec3 o = p2[0];
  const Vec3 x = (p2[1] - p2[0]).normalized();
  const Vec3 y = n2.cross(x);
  r.width_2_m = (p2[1] - p2[0]).norm();
  r.height_2_m = (p2[2] - p2[1]).norm();
  r.width_1_m = (p1[1] - p1[0]).norm();
  r.height_1_m = (p1[2] - p1[1]).norm();
  for (int i = 0; i < 3; ++i)
    r.projected_O[i] = Vec2(x.dot(r.projected_W[i] - o), y.dot(r.projected_W[i] - o));
  const Vec2 e12 = r.projected_O[1] - r.projected_O[0];
  r.edge_angle_rad = std::atan2(e12.y(), e12.x());  // signed, about n2
  const double W = r.width_2_m, H = y.dot(p2[2] - o);
  auto within = [&](double v, double lo, double hi) {
    return v >= lo + tol.margin_m && v <= hi - tol.margin_m;
  };
  r.planes_parallel = r.normal_angle_rad <= tol.max_normal_angle_rad;
  r.condition_1 = std::abs(r.edge_angle_rad) <= tol.max_edge_angle_rad;
  r.condition_2 = within(r.projected_O[0].x(), 0, W) && within(r.projected_O[1].x(), 0, W);
  r.condition_3 = within(r.projected_O[1].y(), 0, H) && within(r.projected_O[2].y(), 0, H);
  r.can_insert = r.planes_parallel && r.condition_1 && r.condition_2 && r.condition_3;
  // Corrections.
  const Vec3 axis = n1a.cross(n2);
  if (axis.norm() > 1e-12) r.tilt_axis_W = axis.normalized();
  r.tilt_rad = r.planes_parallel ? 0.0 : r.normal_angle_rad;
  r.twist_rad = r.condition_1 ? 0.0 : -r.edge_angle_rad;
  // Lift and shift are for the part after the tilt and twist have been
  // applied about its centroid (then π1 ∥ π2 and the projection is orthogonal).
  const Mat3 R_fix = Eigen::AngleAxisd(r.twist_rad, n2).toRotationMatrix() *
                     Eigen::AngleAxisd(r.tilt_rad, r.tilt_axis_W).toRotationMatrix();
  Vec2 q[3];
  for (int i = 0; i < 3; ++i) {
    const Vec3 p = pi1->point + R_fix * (p1[i] - pi1->point);
    q[i] = Vec2(x.dot(p - o), y.dot(p - o));
  }
  const bool c2 = within(q[0].x(), 0, W) && within(q[1].x(), 0, W);
  const bool c3 = within(q[1].y(), 0, H) && within(q[2].y(), 0, H);
  r.lift_m = c3 ? 0.0 : 0.5 * H - 0.5 * (q[1].y() + q[2].y());
  r.shift_m = c2 ? 0.0 : 0.5 * W - 0.5 * (q[0].x() + q[1].x());
  r.ok = true;
  return r;
}

}  // namespace vgrasp::stereo

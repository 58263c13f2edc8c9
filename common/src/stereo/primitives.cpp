#include "vgrasp/stereo/primitives.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Dense>

#include "vgrasp/stereo/edge_features.hpp"
#include "vgrasp/stereo/triangulation.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kEps = 1e-9;

double angle_between(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Pose make_pose(const Mat3& R, const Vec3& t) {
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = t;
  return X;
}

// A rotation whose z axis is `z` (unit), x as close as possible to `x_hint`.
Mat3 frame_from_z(const Vec3& z, const Vec3& x_hint) {
  Vec3 x = x_hint - x_hint.dot(z) * z;
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  Mat3 R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

struct RayMeet {
  bool ok;
  Vec3 mid;
  double gap;
};
RayMeet closest_approach(const Vec3& p1, const Vec3& d1, const Vec3& p2, const Vec3& d2) {
  const Vec3 w0 = p1 - p2;
  const double a = d1.dot(d1), b = d1.dot(d2), c = d2.dot(d2), d = d1.dot(w0), e = d2.dot(w0);
  const double den = a * c - b * b;
  if (!(den > 1e-12 * a * c)) return {false, Vec3::Zero(), 0};
  const double s = (b * e - c * d) / den, t = (a * e - b * d) / den;
  const Vec3 q1 = p1 + s * d1, q2 = p2 + t * d2;
  return {true, 0.5 * (q1 + q2), (q1 - q2).norm()};
}

// Box corners 1..8 of the figure in primitives.hpp from pose and size.
std::array<Vec3, 8> figure_corners(const Pose& X_WO, const Vec3& s) {
  static const int sg[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                               {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  std::array<Vec3, 8> c;
  for (int i = 0; i < 8; ++i)
    c[i] = X_WO * Vec3(0.5 * sg[i][0] * s.x(), 0.5 * sg[i][1] * s.y(), 0.5 * sg[i][2] * s.z());
  return c;
}

Cuboid cuboid_from_pose(const Pose& X_WO, const Vec3& size) {
  Cuboid c;
  c.ok = true;
  c.X_WO = X_WO;
  c.size_m = size;
  c.corners_W = figure_corners(X_WO, size);
  return c;
}

Vec3 ray_of(const CameraDecomposition& d, const Vec2& uv) {
  return (d.R_CW.transpose() * d.K.inverse() * uv.homogeneous()).normalized();
}

// The cone of rays of an outline conic, in the camera frame: Q_n = Kᵀ·Q_px·K
// with eigenvalues ascending, sign-normalised so that exactly one is negative.
struct Cone3 {
  bool ok;
  Eigen::Vector3d lambda;  // ascending: λ0 < 0 < λ1 ≤ λ2
  Mat3 E;                  // eigenvectors as columns
};
Cone3 ray_cone(const Mat3& Q_px, const Mat3& K) {
  Mat3 Q = K.transpose() * Q_px * K;
  Q = 0.5 * (Q + Q.transpose());
  if (!Q.allFinite() || !(Q.norm() > 0)) return {false, {}, {}};
  Q /= Q.norm();
  Eigen::SelfAdjointEigenSolver<Mat3> es(Q);
  int neg = 0;
  for (int i = 0; i < 3; ++i) neg += es.eigenvalues()(i) < 0;
  if (neg == 2) es.compute(-Q);
  else if (neg != 1) return {false, {}, {}};
  const Eigen::Vector3d l = es.eigenvalues();
  if (!(l(0) < 0 && l(1) > 0)) return {false, {}, {}};
  return {true, l, es.eigenvectors()};
}

}  // namespace

Cuboid cuboid_from_vertices(const Vec3& p1, const Vec3& p2, const Vec3& p3, const Vec3& p6) {
  Cuboid c;
  const Vec3 ex = p2 - p1, ey = p3 - p2, ez = p6 - p2;
  const double L = ex.norm(), W = ey.norm(), H = ez.norm();
  if (L < kEps || W < kEps || H < kEps) {
    std::ostringstream os;
    os << "coincident vertices: edge lengths 1-2 " << L << " m, 2-3 " << W << " m, 2-6 " << H << " m";
    c.reason = os.str();
    return c;
  }
  Mat3 M;
  M << ex / L, ey / W, ez / H;
  if (M.determinant() <= 0.1) {
    std::ostringstream os;
    os << "vertices 1,2,3,6 are not a right-handed corner (det of edge directions "
       << M.determinant() << "); see the figure in primitives.hpp";
    c.reason = os.str();
    return c;
  }
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 R = svd.matrixU() * svd.matrixV().transpose();
  const Vec3 v1(-L / 2, -W / 2, -H / 2), v2(L / 2, -W / 2, -H / 2), v3(L / 2, W / 2, -H / 2),
      v6(L / 2, -W / 2, H / 2);
  const Vec3 centre = 0.25 * ((p1 - R * v1) + (p2 - R * v2) + (p3 - R * v3) + (p6 - R * v6));
  c = cuboid_from_pose(make_pose(R, centre), Vec3(L, W, H));
  c.max_orthogonality_error_rad =
      std::max({std::abs(angle_between(ex, ey) - M_PI / 2), std::abs(angle_between(ey, ez) - M_PI / 2),
                std::abs(angle_between(ex, ez) - M_PI / 2)});
  double ss = 0;
  for (auto [p, v] : {std::pair{p1, v1}, {p2, v2}, {p3, v3}, {p6, v6}})
    ss += (p - (centre + R * v)).squaredNorm();
  c.rms_vertex_residual_m = std::sqrt(ss / 4);
  return c;
}

namespace {

// Shared by the printed and corrected sphere formulas: per camera the bisector
// pixel and the angle α; `printed` selects the formulas exactly as printed.
struct SphereView {
  Vec2 B;
  double alpha;
};
SphereView sphere_view(const CameraDecomposition& d, const Vec2& A, const Vec2& C, bool printed) {
  if (printed) {
    const double k1 = d.K(0, 0), k2 = d.K(1, 1), u0 = d.K(0, 2), v0 = d.K(1, 2);
    const double u1 = A.x(), v1 = A.y(), u3 = C.x(), v3 = C.y();
    const double r = std::sqrt((u1 - u0) * (u1 - u0) / (k1 * k1) + (v1 - v0) / (k2 * k2) + 1) /
                     std::sqrt((u3 - u0) * (u3 - u0) / (k1 * k1) + (v3 - v0) * (v3 - v0) / (k2 * k2) + 1);
    const Vec2 B = (A + r * C) / (1 + r);
    const double u2 = B.x(), v2 = B.y();
    const double r1 = std::sqrt((u1 - u0) * (u1 - u0) / (k1 * k1) + (v1 - v0) / (k2 * k2) + 1);
    const double r2 = std::sqrt((u2 - u0) * (u2 - u0) / (k1 * k1) + (v2 - v0) / (k2 * k2) + 1);
    const double r3 = std::sqrt((u2 - u1) * (u2 - u1) / (k1 * k1) + (v2 - v1) / (k2 * k2));
    return {B, std::acos(std::clamp((r1 * r1 + r2 * r2 - r3 * r3) / (2 * r1 * r2), -1.0, 1.0))};
  }
  const Mat3 Ki = d.K.inverse();
  const Vec3 nA = Ki * A.homogeneous(), nC = Ki * C.homogeneous();
  const double r1 = nA.norm(), r2 = nC.norm(), r3 = (nC - nA).norm();
  const double r = r1 / r2;
  const Vec2 B = (A + r * C) / (1 + r);
  return {B, std::acos(std::clamp((r1 * r1 + r2 * r2 - r3 * r3) / (2 * r1 * r2), -1.0, 1.0))};
}

Sphere sphere_from_major_axes(const Mat34& P_L, const Mat34& P_R, const Vec2& A_L, const Vec2& C_L,
                              const Vec2& A_R, const Vec2& C_R, bool printed) {
  Sphere s;
  const CameraDecomposition dL = decompose(P_L), dR = decompose(P_R);
  const SphereView L = sphere_view(dL, A_L, C_L, printed), R = sphere_view(dR, A_R, C_R, printed);
  if (!std::isfinite(L.alpha) || !std::isfinite(R.alpha) || !L.B.allFinite() || !R.B.allFinite()) {
    s.reason = "sphere formulas gave a non-finite angle (check the ellipse ends)";
    return s;
  }
  const auto centre = triangulate(P_L, P_R, L.B, R.B);
  if (!centre) {
    s.reason = "the two centre rays are parallel";
    return s;
  }
  s.X_WO.translation() = *centre;
  s.radius_L_m = (*centre - dL.p_WC).norm() * std::sin(L.alpha / 2);
  s.radius_R_m = (*centre - dR.p_WC).norm() * std::sin(R.alpha / 2);
  s.radius_m = 0.5 * (s.radius_L_m + s.radius_R_m);
  const RayMeet m = closest_approach(dL.p_WC, ray_of(dL, L.B), dR.p_WC, ray_of(dR, R.B));
  s.centre_ray_gap_m = m.gap;
  s.ok = true;
  return s;
}

}  // namespace

Sphere sphere_paper_printed(const Mat34& P_L, const Mat34& P_R, const Vec2& A_L, const Vec2& C_L,
                            const Vec2& A_R, const Vec2& C_R) {
  return sphere_from_major_axes(P_L, P_R, A_L, C_L, A_R, C_R, true);
}

Sphere sphere_paper_corrected(const Mat34& P_L, const Mat34& P_R, const Vec2& A_L,
                              const Vec2& C_L, const Vec2& A_R, const Vec2& C_R) {
  return sphere_from_major_axes(P_L, P_R, A_L, C_L, A_R, C_R, false);
}

std::optional<std::pair<Vec2, Vec2>> major_axis_ends_px(const Mat3& Q_norm, const Mat3& K) {
  const auto E = ellipse_from_conic(Q_norm);
  if (!E) return std::nullopt;
  return std::pair{(K * E->major_end_1.homogeneous()).hnormalized(),
                   (K * E->major_end_2.homogeneous()).hnormalized()};
}

Sphere sphere_cone_tangency(const Mat34& P_L, const Mat34& P_R, const Mat3& Q_L_px,
                            const Mat3& Q_R_px) {
  Sphere s;
  const CameraDecomposition d[2] = {decompose(P_L), decompose(P_R)};
  const Mat3* Q[2] = {&Q_L_px, &Q_R_px};
  Vec3 axis_W[2];
  double sin_theta[2];
  for (int k = 0; k < 2; ++k) {
    const Cone3 c = ray_cone(*Q[k], d[k].K);
    if (!c.ok) {
      s.reason = std::string("outline conic of the ") + (k ? "right" : "left") + " image is not an ellipse";
      return s;
    }
    Vec3 a = c.E.col(0);
    if (a.z() < 0) a = -a;
    const double tan2 = -c.lambda(0) / (0.5 * (c.lambda(1) + c.lambda(2)));
    sin_theta[k] = std::sqrt(tan2 / (1 + tan2));
    axis_W[k] = d[k].R_CW.transpose() * a;
  }
  const RayMeet m = closest_approach(d[0].p_WC, axis_W[0], d[1].p_WC, axis_W[1]);
  if (!m.ok) {
    s.reason = "the two cone axes are parallel";
    return s;
  }
  s.X_WO.translation() = m.mid;
  s.centre_ray_gap_m = m.gap;
  s.radius_L_m = (m.mid - d[0].p_WC).norm() * sin_theta[0];
  s.radius_R_m = (m.mid - d[1].p_WC).norm() * sin_theta[1];
  s.radius_m = 0.5 * (s.radius_L_m + s.radius_R_m);
  s.ok = true;
  return s;
}

Circle3 circle_from_conics(const Mat34& P_L, const Mat34& P_R, const Mat3& Q_L_px,
                           const Mat3& Q_R_px) {
  Circle3 out;
  const CameraDecomposition d[2] = {decompose(P_L), decompose(P_R)};
  const Mat3* Q[2] = {&Q_L_px, &Q_R_px};
  // Per view and sign s: unit-scale centre (camera frame), normal (world), unit radius.
  struct Cand {
    Vec3 c_cam, n_W, ray_W;
    double rho;
  };
  Cand cand[2][2];
  for (int k = 0; k < 2; ++k) {
    const Cone3 c = ray_cone(*Q[k], d[k].K);
    if (!c.ok) {
      out.reason = std::string("conic of the ") + (k ? "right" : "left") + " image is not an ellipse";
      return out;
    }
    const double l3 = c.lambda(0), l2 = c.lambda(1), l1 = c.lambda(2);
    const double a = std::sqrt(std::max(0.0, l1 - l2)), b = std::sqrt(l2 - l3);
    for (int si = 0; si < 2; ++si) {
      const double s = si ? -1.0 : 1.0;
      // Eigen coordinates (e1 = E.col(2), e2 = E.col(1), e3 = E.col(0)).
      const Vec3 m(a, 0, s * b);
      const Vec3 q = -(1.0 / (2 * l2)) * Vec3(a, 0, -s * b);
      const double t = (1.0 - m.dot(q)) / m.squaredNorm();
      const Vec3 ce = q + t * m;
      const double rho2 = q.squaredNorm() - t * t * m.squaredNorm();
      Mat3 E;
      E << c.E.col(2), c.E.col(1), c.E.col(0);
      Vec3 c_cam = E * ce;
      if (c_cam.z() < 0) c_cam = -c_cam;
      cand[k][si] = {c_cam, d[k].R_CW.transpose() * (E * m).normalized(),
                     (d[k].R_CW.transpose() * c_cam).normalized(), std::sqrt(std::max(0.0, rho2))};
    }
  }
  int bi = 0, bj = 0;
  double best = -1;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      const double v = std::abs(cand[0][i].n_W.dot(cand[1][j].n_W));
      if (v > best) best = v, bi = i, bj = j;
    }
  const Cand& L = cand[0][bi];
  const Cand& R = cand[1][bj];
  const RayMeet m = closest_approach(d[0].p_WC, L.ray_W, d[1].p_WC, R.ray_W);
  if (!m.ok) {
    out.reason = "the two centre rays are parallel";
    return out;
  }
  out.centre_W = m.mid;
  out.centre_ray_gap_m = m.gap;
  const double rL = L.rho * (m.mid - d[0].p_WC).norm() / L.c_cam.norm();
  const double rR = R.rho * (m.mid - d[1].p_WC).norm() / R.c_cam.norm();
  out.radius_m = 0.5 * (rL + rR);
  out.radius_disagreement_m = std::abs(rL - rR);
  const Vec3 nR = L.n_W.dot(R.n_W) < 0 ? Vec3(-R.n_W) : R.n_W;
  out.normal_disagreement_rad = angle_between(L.n_W, nR);
  Vec3 n = (L.n_W + nR).normalized();
  if (n.dot(d[0].p_WC - m.mid) < 0) n = -n;
  out.normal_W = n;
  out.ok = true;
  return out;
}

Cylinder cylinder_from_end_circles(const Circle3& end1, const Circle3& end2) {
  Cylinder c;
  if (!end1.ok || !end2.ok) {
    c.reason = "end circle not measured: " + (end1.ok ? end2.reason : end1.reason);
    return c;
  }
  const Vec3 axis = end2.centre_W - end1.centre_W;
  c.height_m = axis.norm();
  if (c.height_m < kEps) {
    c.reason = "the two end circles have the same centre";
    return c;
  }
  const Vec3 z = axis / c.height_m;
  c.X_WO = make_pose(frame_from_z(z, Vec3::UnitX()), 0.5 * (end1.centre_W + end2.centre_W));
  c.radius_m = 0.5 * (end1.radius_m + end2.radius_m);
  c.radius_difference_m = std::abs(end1.radius_m - end2.radius_m);
  auto tilt = [&](const Vec3& n) { return std::min(angle_between(n, z), angle_between(-n, z)); };
  c.end_tilt_rad = std::max(tilt(end1.normal_W), tilt(end2.normal_W));
  c.ok = true;
  return c;
}

Cone cone_from_base_and_apex(const Circle3& base, const Vec3& apex_W) {
  Cone c;
  if (!base.ok) {
    c.reason = "base circle not measured: " + base.reason;
    return c;
  }
  const Vec3 h = apex_W - base.centre_W;
  c.height_m = h.norm();
  if (c.height_m < kEps) {
    c.reason = "apex lies at the base centre";
    return c;
  }
  const Vec3 z = h / c.height_m;
  c.X_WO = make_pose(frame_from_z(z, Vec3::UnitX()), base.centre_W);
  c.base_radius_m = base.radius_m;
  c.axis_tilt_rad = std::min(angle_between(base.normal_W, z), angle_between(-base.normal_W, z));
  c.ok = true;
  return c;
}

Pyramid pyramid_from_vertices(const std::vector<Vec3>& base_W, const Vec3& apex_W) {
  Pyramid p;
  if (base_W.size() < 3) {
    p.reason = "a pyramid needs at least 3 base vertices, got " + std::to_string(base_W.size());
    return p;
  }
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : base_W) c += v;
  c /= static_cast<double>(base_W.size());
  Mat3 S = Mat3::Zero();
  for (const Vec3& v : base_W) S += (v - c) * (v - c).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(S);
  if (!(es.eigenvalues()(1) > 1e-18)) {
    p.reason = "base vertices are collinear";
    return p;
  }
  Vec3 n = es.eigenvectors().col(0);
  if (n.dot(apex_W - c) < 0) n = -n;
  p.height_m = n.dot(apex_W - c);
  if (p.height_m < kEps) {
    p.reason = "apex lies in the base plane";
    return p;
  }
  p.base_planarity_rms_m = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / base_W.size());
  for (const Vec3& v : base_W) p.base_W.push_back(v - n.dot(v - c) * n);
  p.apex_W = apex_W;
  p.X_WO = make_pose(frame_from_z(n, base_W[0] - c), c);
  p.ok = true;
  return p;
}

Table table_from_top_and_leg(const Cuboid& top, const Cuboid& leg) {
  Table t;
  if (!top.ok || !leg.ok) {
    t.reason = std::string(top.ok ? "leg" : "top") + " cuboid not measured: " +
               (top.ok ? leg.reason : top.reason);
    return t;
  }
  t.top = top;
  const Pose X_OL = top.X_WO.inverse() * leg.X_WO;  // leg in the top's frame
  const Eigen::Vector3d mirrors[4] = {{1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};
  for (int k = 0; k < 4; ++k) {
    const Mat3 S = mirrors[k].asDiagonal();
    const Pose X = make_pose(S * X_OL.linear() * S, S * X_OL.translation());
    t.legs[k] = cuboid_from_pose(top.X_WO * X, leg.size_m);
  }
  t.legs[0].rms_vertex_residual_m = leg.rms_vertex_residual_m;
  t.legs[0].max_orthogonality_error_rad = leg.max_orthogonality_error_rad;
  t.ok = true;
  return t;
}

PlanarRect rectangle_from_corners(const std::array<Vec3, 4>& q) {
  PlanarRect r;
  const Vec3 c = 0.25 * (q[0] + q[1] + q[2] + q[3]);
  Vec3 z = (q[1] - q[0]).cross(q[2] - q[1]) + (q[3] - q[2]).cross(q[0] - q[3]);
  if (z.norm() < kEps * kEps) {
    r.reason = "corners are collinear or coincident";
    return r;
  }
  z.normalize();
  const Vec3 x_hint = (q[1] - q[0]) + (q[2] - q[3]);
  r.X_WO = make_pose(frame_from_z(z, x_hint), c);
  r.width_m = 0.5 * ((q[1] - q[0]).norm() + (q[2] - q[3]).norm());
  r.height_m = 0.5 * ((q[2] - q[1]).norm() + (q[3] - q[0]).norm());
  double ss = 0;
  for (int i = 0; i < 4; ++i) {
    ss += std::pow(z.dot(q[i] - c), 2);
    const Vec3 a = q[(i + 1) % 4] - q[i], b = q[(i + 3) % 4] - q[i];
    r.max_orthogonality_error_rad =
        std::max(r.max_orthogonality_error_rad, std::abs(angle_between(a, b) - M_PI / 2));
  }
  r.planarity_rms_m = std::sqrt(ss / 4);
  r.ok = true;
  return r;
}

Wall wall_with_openings(const std::array<Vec3, 4>& wall_corners,
                        const std::vector<std::array<Vec3, 4>>& opening_corners) {
  Wall w;
  w.wall = rectangle_from_corners(wall_corners);
  for (const auto& oc : opening_corners) {
    w.openings.push_back(rectangle_from_corners(oc));
    w.opening_centres_O.push_back(w.wall.X_WO.inverse() * w.openings.back().X_WO.translation());
  }
  return w;
}

}  // namespace vgrasp::stereo

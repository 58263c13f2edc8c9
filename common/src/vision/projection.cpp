#include "vgrasp/vision/projection.hpp"

#include <cmath>

namespace vgrasp::vision {
namespace {
struct Coeffs {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;
};
Coeffs coeffs(const CameraIntrinsics& cam) {
  Coeffs c;
  const auto& d = cam.distortion;
  const size_t n = d.size();
  if (n > 0) c.k1 = d[0];
  if (n > 1) c.k2 = d[1];
  if (n > 2) c.p1 = d[2];
  if (n > 3) c.p2 = d[3];
  if (n > 4) c.k3 = d[4];
  if (n > 7) {
    c.k4 = d[5];
    c.k5 = d[6];
    c.k6 = d[7];
  }
  return c;
}
Vec2 distort(const Coeffs& c, const Vec2& p) {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + c.k1 * r2 + c.k2 * r4 + c.k3 * r6) / (1 + c.k4 * r2 + c.k5 * r4 + c.k6 * r6);
  return {x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x),
          y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y};
}
}  // namespace

Vec2 distort_normalized(const CameraIntrinsics& cam, const Vec2& xn) { return distort(coeffs(cam), xn); }

Vec2 normalized_to_pixel(const CameraIntrinsics& cam, const Vec2& xn) {
  const Vec2 d = distort(coeffs(cam), xn);
  return {cam.fx * d.x() + cam.skew * d.y() + cam.cx, cam.fy * d.y() + cam.cy};
}

Vec2 project_point_px(const CameraIntrinsics& cam, const Vec3& p_C) {
  return normalized_to_pixel(cam, Vec2(p_C.x() / p_C.z(), p_C.y() / p_C.z()));
}

Vec2 undistort_pixel(const CameraIntrinsics& cam, const Vec2& uv) {
  const double yd = (uv.y() - cam.cy) / cam.fy;
  const double xd = (uv.x() - cam.cx - cam.skew * yd) / cam.fx;
  const Vec2 target(xd, yd);
  if (cam.distortion.empty()) return target;
  const Coeffs c = coeffs(cam);
  if (c.k4 == 0 && c.k5 == 0 && c.k6 == 0) {
    // Newton with the analytic Jacobian of the polynomial Brown model (2–3 iterations).
    Vec2 p = target;
    for (int it = 0; it < 12; ++it) {
      const double x = p.x(), y = p.y(), r2 = x * x + y * y;
      const double rad = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
      const double drad = c.k1 + r2 * (2 * c.k2 + 3 * c.k3 * r2);  // d rad / d r2
      const Vec2 f(x * rad + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x) - target.x(),
                   y * rad + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y - target.y());
      if (f.squaredNorm() < 1e-28) break;
      const double j00 = rad + 2 * x * x * drad + 2 * c.p1 * y + 6 * c.p2 * x;
      const double j01 = 2 * x * y * drad + 2 * c.p1 * x + 2 * c.p2 * y;
      const double j10 = 2 * x * y * drad + 2 * c.p1 * x + 2 * c.p2 * y;
      const double j11 = rad + 2 * y * y * drad + 6 * c.p1 * y + 2 * c.p2 * x;
      const double det = j00 * j11 - j01 * j10;
      if (std::abs(det) < 1e-12) break;
      p -= Vec2((j11 * f.x() - j01 * f.y()) / det, (-j10 * f.x() + j00 * f.y()) / det);
    }
    return p;
  }
  // Newton on f(p) = distort(p) - target with a numerical 2x2 Jacobian.
  Vec2 p = target;
  for (int it = 0; it < 20; ++it) {
    const Vec2 f = distort(c, p) - target;
    if (f.norm() < 1e-14) break;
    const double h = 1e-7;
    const Vec2 fx = (distort(c, p + Vec2(h, 0)) - distort(c, p - Vec2(h, 0))) / (2 * h);
    const Vec2 fy = (distort(c, p + Vec2(0, h)) - distort(c, p - Vec2(0, h))) / (2 * h);
    Eigen::Matrix2d J;
    J << fx, fy;
    const double det = J.determinant();
    if (std::abs(det) < 1e-12) break;
    p -= J.inverse() * f;
  }
  return p;
}

bool distortion_monotonic_up_to(const CameraIntrinsics& cam, double r_max) {
  const Coeffs c = coeffs(cam);
  double prev = 0;
  for (int i = 1; i <= 200; ++i) {
    const double r = r_max * i / 200.0;
    const double rd = distort(c, Vec2(r, 0)).x();
    if (rd <= prev) return false;
    prev = rd;
  }
  return true;
}

}  // namespace vgrasp::vision

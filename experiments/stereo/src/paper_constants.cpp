#include "vgrasp/experiments/paper_constants.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace vgrasp::stereo::paper {

AxesCrossing optical_axes_crossing(const Mat34& P_L, const Mat34& P_R) {
  const CameraDecomposition L = decompose(P_L), R = decompose(P_R);
  const Vec3 a = L.optical_axis_W(), b = R.optical_axis_W();
  const Vec3 w0 = L.p_WC - R.p_WC;
  const double aa = a.dot(a), ab = a.dot(b), bb = b.dot(b), ad = a.dot(w0), bd = b.dot(w0);
  const double den = aa * bb - ab * ab;
  const double s = (ab * bd - bb * ad) / den, t = (aa * bd - ab * ad) / den;
  const Vec3 qa = L.p_WC + s * a, qb = R.p_WC + t * b;
  return AxesCrossing{0.5 * (qa + qb), s, t, (qa - qb).norm(),
                      std::acos(std::clamp(a.dot(b), -1.0, 1.0))};
}

std::vector<Vec3> calibration_plate_points_m(int positions, double plate_step_m,
                                             double grid_step_m) {
  // Start at the optical-axes crossing, then slide along world y until the
  // mean image row of both cameras is the image centre (the principal points
  // sit high, v ≈ 172, so the crossing itself is near the top edge).
  Vec3 c = optical_axes_crossing(H_L_m(), H_R_m()).p_W;
  for (int it = 0; it < 5; ++it) {
    const double v = 0.5 * (project(H_L_m(), c).y() + project(H_R_m(), c).y());
    const double dv_dy = 0.5 * ((project(H_L_m(), c + Vec3(0, 1e-4, 0)).y() +
                                 project(H_R_m(), c + Vec3(0, 1e-4, 0)).y()) -
                                (project(H_L_m(), c).y() + project(H_R_m(), c).y())) /
                         1e-4;
    c.y() += (kImageHeight / 2.0 - v) / dv_dy;
  }
  std::vector<Vec3> pts;
  pts.reserve(static_cast<size_t>(positions) * 9);
  for (int k = 0; k < positions; ++k) {
    const double z = c.z() + (k - (positions - 1) / 2.0) * plate_step_m;
    for (int j = -1; j <= 1; ++j)
      for (int i = -1; i <= 1; ++i) pts.emplace_back(c.x() + i * grid_step_m, c.y() + j * grid_step_m, z);
  }
  return pts;
}

std::pair<Mat34, Mat34> rig_8mm_m() {
  auto half = [](const Mat34& P) {
    const CameraDecomposition d = decompose(P);
    Mat3 K = d.K;
    K.topRows<2>().leftCols<2>() *= 0.5;
    return compose(K, d.R_CW, d.p_WC);
  };
  return {half(H_L_m()), half(H_R_m())};
}

}  // namespace vgrasp::stereo::paper

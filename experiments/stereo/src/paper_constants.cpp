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

std::vector<Vec3> plate_points_for_rig_m(const Mat34& P_L, const Mat34& P_R, int positions,
                                         double plate_step_m, double grid_step_m, const Vec3& offset_steps) {
  // Start at the optical-axes crossing, then slide along world y until the
  // mean image row of both cameras is the image centre (the principal points
  // of H_L/H_R sit high, v ≈ 172, so the crossing itself is near the top edge).
  Vec3 c = optical_axes_crossing(P_L, P_R).p_W;
  auto mean_row = [&](const Vec3& p) { return 0.5 * (project(P_L, p).y() + project(P_R, p).y()); };
  for (int it = 0; it < 5; ++it) {
    const double dv_dy = (mean_row(c + Vec3(0, 1e-4, 0)) - mean_row(c)) / 1e-4;
    c.y() += (kImageHeight / 2.0 - mean_row(c)) / dv_dy;
  }
  std::vector<Vec3> pts;
  pts.reserve(static_cast<size_t>(positions) * 9);
  for (int k = 0; k < positions; ++k) {
    const double z = c.z() + (k - (positions - 1) / 2.0 + offset_steps.z()) * plate_step_m;
    for (int j = -1; j <= 1; ++j)
      for (int i = -1; i <= 1; ++i)
        pts.emplace_back(c.x() + (i + offset_steps.x()) * grid_step_m, c.y() + (j + offset_steps.y()) * grid_step_m, z);
  }
  return pts;
}

std::vector<Vec3> calibration_plate_points_m(int positions, double plate_step_m, double grid_step_m) {
  return plate_points_for_rig_m(H_L_m(), H_R_m(), positions, plate_step_m, grid_step_m);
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

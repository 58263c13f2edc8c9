#include "vgrasp/stereo/triangulation.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

namespace vgrasp::stereo {
namespace {

// Accumulates the normal equations of one camera's two rows of A (Eq. 2):
// a = u·h3 − h1, b-part is the negated 4th component.
inline void accumulate(const Mat34& P, double u, double v, double N[6], double r[3]) {
  for (int k = 0; k < 2; ++k) {
    const double w = k == 0 ? u : v;
    const double a0 = w * P(2, 0) - P(k, 0);
    const double a1 = w * P(2, 1) - P(k, 1);
    const double a2 = w * P(2, 2) - P(k, 2);
    const double b = -(w * P(2, 3) - P(k, 3));
    N[0] += a0 * a0;
    N[1] += a0 * a1;
    N[2] += a0 * a2;
    N[3] += a1 * a1;
    N[4] += a1 * a2;
    N[5] += a2 * a2;
    r[0] += a0 * b;
    r[1] += a1 * b;
    r[2] += a2 * b;
  }
}

// Solves the symmetric 3×3 system N·x = r by the adjugate. False when singular.
inline bool solve_sym3(const double N[6], const double r[3], double x[3]) {
  const double c00 = N[3] * N[5] - N[4] * N[4];
  const double c01 = N[2] * N[4] - N[1] * N[5];
  const double c02 = N[1] * N[4] - N[2] * N[3];
  const double c11 = N[0] * N[5] - N[2] * N[2];
  const double c12 = N[1] * N[2] - N[0] * N[4];
  const double c22 = N[0] * N[3] - N[1] * N[1];
  const double det = N[0] * c00 + N[1] * c01 + N[2] * c02;
  const double trace = N[0] + N[3] + N[5];
  if (!(std::abs(det) > 1e-14 * trace * trace * trace)) return false;
  const double inv = 1.0 / det;
  x[0] = (c00 * r[0] + c01 * r[1] + c02 * r[2]) * inv;
  x[1] = (c01 * r[0] + c11 * r[1] + c12 * r[2]) * inv;
  x[2] = (c02 * r[0] + c12 * r[1] + c22 * r[2]) * inv;
  return true;
}

void check_sizes(Eigen::Index a, Eigen::Index b, Eigen::Index c, const char* who) {
  if (a != b || a != c) {
    std::ostringstream os;
    os << who << ": uv_L has " << a << " columns, uv_R " << b << ", p_W " << c;
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

std::optional<Vec3> triangulate(const Mat34& P_L, const Mat34& P_R, const Vec2& uv_L,
                                const Vec2& uv_R) {
  double N[6] = {0, 0, 0, 0, 0, 0}, r[3] = {0, 0, 0}, x[3];
  accumulate(P_L, uv_L.x(), uv_L.y(), N, r);
  accumulate(P_R, uv_R.x(), uv_R.y(), N, r);
  if (!solve_sym3(N, r, x)) return std::nullopt;
  return Vec3(x[0], x[1], x[2]);
}

int triangulate_batch(const Mat34& P_L, const Mat34& P_R,
                      const Eigen::Ref<const Eigen::Matrix2Xd>& uv_L,
                      const Eigen::Ref<const Eigen::Matrix2Xd>& uv_R,
                      Eigen::Ref<Eigen::Matrix3Xd> p_W) {
  check_sizes(uv_L.cols(), uv_R.cols(), p_W.cols(), "triangulate_batch");
  int singular = 0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index i = 0; i < uv_L.cols(); ++i) {
    double N[6] = {0, 0, 0, 0, 0, 0}, r[3] = {0, 0, 0}, x[3];
    accumulate(P_L, uv_L(0, i), uv_L(1, i), N, r);
    accumulate(P_R, uv_R(0, i), uv_R(1, i), N, r);
    if (solve_sym3(N, r, x)) {
      p_W(0, i) = x[0];
      p_W(1, i) = x[1];
      p_W(2, i) = x[2];
    } else {
      p_W.col(i).setConstant(nan);
      ++singular;
    }
  }
  return singular;
}

RefinedPoint refine_reprojection(const Mat34& P_L, const Mat34& P_R, const Vec2& uv_L,
                                 const Vec2& uv_R, const Vec3& initial, int max_iterations,
                                 double step_tol) {
  const Mat34* Ps[2] = {&P_L, &P_R};
  const Vec2* uvs[2] = {&uv_L, &uv_R};
  Vec3 X = initial;
  int it = 0;
  auto residual = [&](const Vec3& Y, Eigen::Matrix<double, 4, 1>& e,
                      Eigen::Matrix<double, 4, 3>* J) {
    for (int k = 0; k < 2; ++k) {
      const Mat34& P = *Ps[k];
      const Eigen::Vector3d h = P.leftCols<3>() * Y + P.col(3);
      const double iw = 1.0 / h.z();
      e(2 * k) = h.x() * iw - uvs[k]->x();
      e(2 * k + 1) = h.y() * iw - uvs[k]->y();
      if (J) {
        J->row(2 * k) = (P.row(0).head<3>() - h.x() * iw * P.row(2).head<3>()) * iw;
        J->row(2 * k + 1) = (P.row(1).head<3>() - h.y() * iw * P.row(2).head<3>()) * iw;
      }
    }
  };
  Eigen::Matrix<double, 4, 1> e;
  Eigen::Matrix<double, 4, 3> J;
  for (; it < max_iterations; ++it) {
    residual(X, e, &J);
    const Mat3 JtJ = J.transpose() * J;
    const Vec3 dx = JtJ.ldlt().solve(-J.transpose() * e);
    if (!dx.allFinite()) break;
    X += dx;
    if (dx.norm() < step_tol * std::max(1.0, X.norm())) {
      ++it;
      break;
    }
  }
  residual(X, e, nullptr);
  return RefinedPoint{X, std::sqrt(e.squaredNorm() / 2.0), it};
}

int triangulate_batch_refined(const Mat34& P_L, const Mat34& P_R,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& uv_L,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& uv_R,
                              Eigen::Ref<Eigen::Matrix3Xd> p_W, int max_iterations) {
  const int singular = triangulate_batch(P_L, P_R, uv_L, uv_R, p_W);
  for (Eigen::Index i = 0; i < uv_L.cols(); ++i) {
    if (!p_W.col(i).allFinite()) continue;
    p_W.col(i) = refine_reprojection(P_L, P_R, uv_L.col(i), uv_R.col(i), p_W.col(i),
                                     max_iterations)
                     .p_W;
  }
  return singular;
}

std::vector<Vec2> undistort_pixels(const vision::CameraIntrinsics& camera,
                                   const std::vector<Vec2>& uv_distorted) {
  const std::string problem = camera.validate();
  if (!problem.empty()) throw std::invalid_argument("undistort_pixels: " + problem);
  bool any = false;
  for (double d : camera.distortion) any = any || d != 0.0;
  if (!any || uv_distorted.empty()) return uv_distorted;
  std::vector<cv::Point2d> in(uv_distorted.size()), out;
  for (size_t i = 0; i < in.size(); ++i) in[i] = {uv_distorted[i].x(), uv_distorted[i].y()};
  const cv::Matx33d K = camera.K_cv();
  cv::undistortPoints(in, out, K, camera.distortion_cv(), cv::noArray(), K);
  std::vector<Vec2> res(out.size());
  for (size_t i = 0; i < out.size(); ++i) res[i] = Vec2(out[i].x, out[i].y);
  return res;
}

}  // namespace vgrasp::stereo

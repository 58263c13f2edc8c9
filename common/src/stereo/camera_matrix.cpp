#include "vgrasp/stereo/camera_matrix.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

namespace vgrasp::stereo {
namespace {

void check_pairs(const std::vector<Vec3>& p_W, const std::vector<Vec2>& uv_px, const char* who) {
  if (p_W.size() != uv_px.size() || p_W.size() < 6) {
    std::ostringstream os;
    os << who << ": need >= 6 matching 3D-2D pairs, got " << p_W.size() << " 3D and "
       << uv_px.size() << " 2D points";
    throw std::invalid_argument(os.str());
  }
}

Mat34 normalise_h34(const Mat34& P) {
  if (std::abs(P(2, 3)) > 1e-12 * P.norm()) return P / P(2, 3);
  return P;
}

}  // namespace

Vec2 project(const Mat34& P, const Vec3& p_W) {
  const Eigen::Vector3d x = P.leftCols<3>() * p_W + P.col(3);
  return x.head<2>() / x.z();
}

double depth_in_camera(const Mat34& P, const Vec3& p_W) {
  const Mat3 M = P.leftCols<3>();
  const double w = P.row(2).head<3>().dot(p_W) + P(2, 3);
  const double sign = M.determinant() < 0 ? -1.0 : 1.0;
  return sign * w / M.row(2).norm();
}

Mat34 calibrate_h34(const std::vector<Vec3>& p_W, const std::vector<Vec2>& uv_px) {
  check_pairs(p_W, uv_px, "calibrate_h34");
  const int n = static_cast<int>(p_W.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 11);
  Eigen::VectorXd b(2 * n);
  for (int i = 0; i < n; ++i) {
    const Vec3& X = p_W[i];
    const double u = uv_px[i].x(), v = uv_px[i].y();
    A.block<1, 3>(2 * i, 0) = X.transpose();
    A(2 * i, 3) = 1;
    A.block<1, 3>(2 * i, 8) = -u * X.transpose();
    A.block<1, 3>(2 * i + 1, 4) = X.transpose();
    A(2 * i + 1, 7) = 1;
    A.block<1, 3>(2 * i + 1, 8) = -v * X.transpose();
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  const Eigen::VectorXd h = A.colPivHouseholderQr().solve(b);
  Mat34 P;
  P << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8), h(9), h(10), 1.0;
  return P;
}

Mat34 calibrate_dlt(const std::vector<Vec3>& p_W, const std::vector<Vec2>& uv_px) {
  check_pairs(p_W, uv_px, "calibrate_dlt");
  const int n = static_cast<int>(p_W.size());
  Vec3 c3 = Vec3::Zero();
  Vec2 c2 = Vec2::Zero();
  for (int i = 0; i < n; ++i) {
    c3 += p_W[i];
    c2 += uv_px[i];
  }
  c3 /= n;
  c2 /= n;
  double d3 = 0, d2 = 0;
  for (int i = 0; i < n; ++i) {
    d3 += (p_W[i] - c3).norm();
    d2 += (uv_px[i] - c2).norm();
  }
  const double s3 = std::sqrt(3.0) * n / d3, s2 = std::sqrt(2.0) * n / d2;
  Eigen::Matrix4d U = Eigen::Matrix4d::Identity();
  U.topLeftCorner<3, 3>() *= s3;
  U.topRightCorner<3, 1>() = -s3 * c3;
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T.topLeftCorner<2, 2>() *= s2;
  T.topRightCorner<2, 1>() = -s2 * c2;

  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d X = U * p_W[i].homogeneous();
    const Vec2 x = (T * uv_px[i].homogeneous()).head<2>();
    A.block<1, 4>(2 * i, 0) = X.transpose();
    A.block<1, 4>(2 * i, 8) = -x.x() * X.transpose();
    A.block<1, 4>(2 * i + 1, 4) = X.transpose();
    A.block<1, 4>(2 * i + 1, 8) = -x.y() * X.transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(11);
  Mat34 Pn;
  Pn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8), h(9), h(10), h(11);
  Mat34 P = T.inverse() * Pn * U;
  if (std::abs(P(2, 3)) > 1e-12 * P.norm()) return P / P(2, 3);
  if (depth_in_camera(P, c3) < 0) P = -P;
  return P;
}

CameraDecomposition decompose(const Mat34& P_in) {
  Mat3 M = P_in.leftCols<3>();
  const double det = M.determinant();
  if (!std::isfinite(det) || !(std::abs(det) > 1e-12 * std::pow(M.norm(), 3))) {
    std::ostringstream os;
    os << "decompose: left 3x3 block of P is singular (det " << det << "), P =\n" << P_in;
    throw std::invalid_argument(os.str());
  }
  double sgn = det < 0 ? -1.0 : 1.0;
  M *= sgn;
  // RQ via QR of the row-reversed transpose: J·M = Uᵀ·Qᵀ  ⇒  M = (J·Uᵀ·J)(J·Qᵀ).
  Mat3 J = Mat3::Zero();
  J(0, 2) = J(1, 1) = J(2, 0) = 1;
  Eigen::HouseholderQR<Mat3> qr((J * M).transpose());
  const Mat3 Q = qr.householderQ();
  const Mat3 Up = qr.matrixQR().triangularView<Eigen::Upper>();
  Mat3 K = J * Up.transpose() * J;
  Mat3 R = J * Q.transpose();
  const Mat3 D = Eigen::Vector3d(K(0, 0) < 0 ? -1 : 1, K(1, 1) < 0 ? -1 : 1, K(2, 2) < 0 ? -1 : 1)
                     .asDiagonal();
  K = K * D;
  R = D * R;
  CameraDecomposition out;
  out.scale = sgn * K(2, 2);
  out.K = K / K(2, 2);
  out.R_CW = R;
  out.p_WC = -P_in.leftCols<3>().inverse() * P_in.col(3);
  out.X_WC = Pose::Identity();
  out.X_WC.linear() = R.transpose();
  out.X_WC.translation() = out.p_WC;
  return out;
}

Mat34 compose(const Mat3& K, const Mat3& R_CW, const Vec3& p_WC) {
  Mat34 Rt;
  Rt.leftCols<3>() = R_CW;
  Rt.col(3) = -R_CW * p_WC;
  return normalise_h34(K * Rt);
}

ReprojectionReport reprojection_error(const Mat34& P, const std::vector<Vec3>& p_W,
                                      const std::vector<Vec2>& uv_px) {
  if (p_W.size() != uv_px.size()) {
    std::ostringstream os;
    os << "reprojection_error: " << p_W.size() << " 3D points but " << uv_px.size()
       << " 2D points";
    throw std::invalid_argument(os.str());
  }
  ReprojectionReport r;
  r.per_point_px.reserve(p_W.size());
  double ss = 0;
  for (size_t i = 0; i < p_W.size(); ++i) {
    const double e = (project(P, p_W[i]) - uv_px[i]).norm();
    r.per_point_px.push_back(e);
    ss += e * e;
    r.mean_px += e;
    r.max_px = std::max(r.max_px, e);
  }
  if (!p_W.empty()) {
    r.rms_px = std::sqrt(ss / p_W.size());
    r.mean_px /= p_W.size();
  }
  return r;
}

}  // namespace vgrasp::stereo

#include "vgrasp/stereo/registration.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

namespace vgrasp::stereo {
namespace {

void check_input(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const char* who) {
  if (a.size() != b.size() || a.size() < 3) {
    std::ostringstream os;
    os << who << ": need >= 3 common points in both models, got " << a.size() << " and "
       << b.size();
    throw std::invalid_argument(os.str());
  }
}

Vec3 centroid(const std::vector<Vec3>& p) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& x : p) c += x;
  return c / static_cast<double>(p.size());
}

void fill_residuals(RegistrationResult& r, const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  r.residuals_m.clear();
  double ss = 0;
  r.max_m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double e = (a[i] - r.X_AB * b[i]).norm();
    r.residuals_m.push_back(e);
    ss += e * e;
    r.max_m = std::max(r.max_m, e);
  }
  r.rms_m = std::sqrt(ss / a.size());
}

Pose make(const Mat3& R, const Vec3& t) {
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = t;
  return X;
}

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

}  // namespace

RegistrationResult register_svd(const std::vector<Vec3>& p_A, const std::vector<Vec3>& p_B) {
  check_input(p_A, p_B, "register_svd");
  const Vec3 cA = centroid(p_A), cB = centroid(p_B);
  Mat3 H = Mat3::Zero();
  double scale = 0;
  for (size_t i = 0; i < p_A.size(); ++i) {
    H += (p_B[i] - cB) * (p_A[i] - cA).transpose();
    scale += (p_B[i] - cB).squaredNorm();
  }
  Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  RegistrationResult r;
  r.method = RegistrationMethod::kSvd;
  if (!(svd.singularValues()(1) > 1e-9 * scale)) {
    r.reason = "common points are collinear or coincident: rotation undetermined";
    return r;
  }
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  Mat3 D = Mat3::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Mat3 R = V * D * U.transpose();
  r.X_AB = make(R, cA - R * cB);
  r.ok = true;
  fill_residuals(r, p_A, p_B);
  return r;
}

RegistrationResult register_cayley(const std::vector<Vec3>& p_A, const std::vector<Vec3>& p_B,
                                   const CayleyOptions& options) {
  check_input(p_A, p_B, "register_cayley");
  const Vec3 cA = centroid(p_A), cB = centroid(p_B);
  const int n = static_cast<int>(p_A.size());
  // Eq. (9) per difference vector: d = U·s with d = a − b, s = a + b;
  // U·s = u × s = −[s]× u, so the rows are −[s]× u = d.
  Eigen::MatrixXd M(3 * n, 3);
  Eigen::VectorXd rhs(3 * n);
  for (int i = 0; i < n; ++i) {
    const Vec3 a = p_A[i] - cA, b = p_B[i] - cB;
    M.block<3, 3>(3 * i, 0) = -skew(a + b);
    rhs.segment<3>(3 * i) = a - b;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Vec3 sv = svd.singularValues();
  const double cond = sv(0) > 0 ? sv(2) / sv(0) : 0.0;
  std::ostringstream why;
  bool singular = false;
  Vec3 u = Vec3::Zero();
  if (!(cond >= options.min_conditioning)) {
    singular = true;
    why << "Cayley form singular (rotation near 180 deg): conditioning " << cond << " < "
        << options.min_conditioning;
  } else {
    u = svd.solve(rhs);
    const double angle = 2.0 * std::atan(u.norm());
    if (!(angle <= options.max_angle_rad)) {
      singular = true;
      why << "Cayley form singular: recovered angle " << angle * 180 / M_PI << " deg > "
          << options.max_angle_rad * 180 / M_PI << " deg";
    }
  }
  if (singular) {
    if (!options.fall_back_to_svd) {
      RegistrationResult r;
      r.method = RegistrationMethod::kCayley;
      r.reason = why.str();
      return r;
    }
    RegistrationResult r = register_svd(p_A, p_B);
    r.fell_back = true;
    r.reason = why.str() + "; solved by SVD instead" + (r.reason.empty() ? "" : ": " + r.reason);
    return r;
  }
  const Mat3 U = skew(u);
  const Mat3 R = (Mat3::Identity() + U) * (Mat3::Identity() - U).inverse();
  RegistrationResult r;
  r.method = RegistrationMethod::kCayley;
  r.X_AB = make(R, cA - R * cB);
  r.ok = true;
  fill_residuals(r, p_A, p_B);
  return r;
}

std::vector<Pose> chain_viewpoints(const std::vector<Pose>& X_prev_next) {
  std::vector<Pose> out{Pose::Identity()};
  for (const Pose& X : X_prev_next) out.push_back(out.back() * X);
  return out;
}

std::vector<Vec3> transform_points(const Pose& X_AB, const std::vector<Vec3>& p_B) {
  std::vector<Vec3> out;
  out.reserve(p_B.size());
  for (const Vec3& p : p_B) out.push_back(X_AB * p);
  return out;
}

MergedModel merge_local_models(const std::vector<Vec3>& model_A, const std::vector<Vec3>& model_B,
                               const std::vector<std::pair<int, int>>& common, const Pose& X_AB) {
  MergedModel m;
  m.points_A = model_A;
  m.index_of_B.assign(model_B.size(), -1);
  std::vector<char> used_A(model_A.size(), 0);
  for (const auto& [ia, ib] : common) {
    if (ia < 0 || ib < 0 || ia >= static_cast<int>(model_A.size()) ||
        ib >= static_cast<int>(model_B.size()) || used_A[ia] || m.index_of_B[ib] >= 0) {
      std::ostringstream os;
      os << "merge_local_models: common pair (" << ia << ", " << ib << ") out of range ("
         << model_A.size() << ", " << model_B.size() << " points) or listed twice";
      throw std::invalid_argument(os.str());
    }
    used_A[ia] = 1;
    m.points_A[ia] = 0.5 * (model_A[ia] + X_AB * model_B[ib]);
    m.index_of_B[ib] = ia;
  }
  for (size_t j = 0; j < model_B.size(); ++j) {
    if (m.index_of_B[j] >= 0) continue;
    m.index_of_B[j] = static_cast<int>(m.points_A.size());
    m.points_A.push_back(X_AB * model_B[j]);
  }
  return m;
}

std::vector<SizeCheck> size_errors(const std::vector<Vec3>& points,
                                   const std::vector<std::pair<int, int>>& pairs,
                                   const std::vector<double>& known_lengths_m) {
  if (pairs.size() != known_lengths_m.size()) {
    std::ostringstream os;
    os << "size_errors: " << pairs.size() << " pairs but " << known_lengths_m.size()
       << " known lengths";
    throw std::invalid_argument(os.str());
  }
  std::vector<SizeCheck> out;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const auto [i, j] = pairs[k];
    if (i < 0 || j < 0 || i >= static_cast<int>(points.size()) ||
        j >= static_cast<int>(points.size())) {
      std::ostringstream os;
      os << "size_errors: pair " << k << " = (" << i << ", " << j << ") out of range for "
         << points.size() << " points";
      throw std::invalid_argument(os.str());
    }
    const double m = (points[i] - points[j]).norm();
    out.push_back({i, j, m, known_lengths_m[k], m - known_lengths_m[k],
                   (m - known_lengths_m[k]) / known_lengths_m[k]});
  }
  return out;
}

}  // namespace vgrasp::stereo

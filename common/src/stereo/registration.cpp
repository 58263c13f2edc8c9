#include "vgrasp/stereo/registration.hpp"

#include <algorithm>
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

JointRegistration register_jointly(const std::vector<std::map<std::string, Vec3>>& points,
                                   const std::vector<Pose>& initial, const std::vector<bool>& use,
                                   int max_iterations, double tolerance_m2) {
  const size_t nv = points.size();
  if (initial.size() != nv || use.size() != nv)
    throw std::invalid_argument("register_jointly: " + std::to_string(nv) + " views of points but " +
                                std::to_string(initial.size()) + " initial poses and " + std::to_string(use.size()) +
                                " use flags");
  JointRegistration out;
  out.X_0v = initial;
  if (nv > 0) out.X_0v[0] = Pose::Identity();
  // Names seen by at least two used views.
  std::map<std::string, int> seen;
  for (size_t v = 0; v < nv; ++v)
    if (use[v])
      for (const auto& [name, p] : points[v]) ++seen[name];
  std::map<std::string, Vec3> q;
  auto scene_points = [&] {
    std::map<std::string, std::pair<Vec3, int>> sum;
    for (size_t v = 0; v < nv; ++v)
      if (use[v])
        for (const auto& [name, p] : points[v])
          if (seen[name] >= 2) {
            auto& [s, n] = sum.try_emplace(name, Vec3::Zero(), 0).first->second;
            s += out.X_0v[v] * p;
            ++n;
          }
    q.clear();
    for (const auto& [name, sn] : sum) q[name] = sn.first / sn.second;
  };
  auto cost = [&] {
    double c = 0;
    for (size_t v = 0; v < nv; ++v)
      if (use[v])
        for (const auto& [name, p] : points[v])
          if (auto it = q.find(name); it != q.end()) c += (out.X_0v[v] * p - it->second).squaredNorm();
    return c;
  };
  scene_points();
  out.cost_initial_m2 = out.cost_m2 = cost();
  // Gauss–Newton over the poses of views 1… (left perturbations X ← exp(ω)·X + δt) and
  // the scene points together: residual X_v·p − q, ∂/∂ω = −[X_v·p]×, ∂/∂t = I, ∂/∂q = −I.
  std::vector<int> pose_col(nv, -1);
  int cols = 0;
  for (size_t v = 1; v < nv; ++v)
    if (use[v]) pose_col[v] = (cols += 6) - 6;
  std::map<std::string, int> point_col;
  for (const auto& [name, p] : q) point_col[name] = (cols += 3) - 3;
  for (out.iterations = 0; out.iterations < max_iterations && cols > 0; ++out.iterations) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(cols, cols);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(cols);
    for (size_t v = 0; v < nv; ++v) {
      if (!use[v]) continue;
      for (const auto& [name, p] : points[v]) {
        auto it = q.find(name);
        if (it == q.end()) continue;
        const Vec3 y = out.X_0v[v] * p;
        const Vec3 r = y - it->second;
        Eigen::Matrix<double, 3, Eigen::Dynamic> J = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, cols);
        if (pose_col[v] >= 0) {
          J.block<3, 3>(0, pose_col[v]) = -skew(y);
          J.block<3, 3>(0, pose_col[v] + 3) = Mat3::Identity();
        }
        J.block<3, 3>(0, point_col[name]) = -Mat3::Identity();
        H.noalias() += J.transpose() * J;
        g.noalias() += J.transpose() * r;
      }
    }
    const Eigen::VectorXd dx = H.ldlt().solve(-g);
    if (!dx.allFinite()) break;
    const std::vector<Pose> X_before = out.X_0v;
    const std::map<std::string, Vec3> q_before = q;
    for (size_t v = 1; v < nv; ++v) {
      if (pose_col[v] < 0) continue;
      const Vec3 w = dx.segment<3>(pose_col[v]), dt = dx.segment<3>(pose_col[v] + 3);
      Pose D = Pose::Identity();
      if (w.norm() > 0) D.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
      out.X_0v[v] = D * out.X_0v[v];
      out.X_0v[v].translation() += dt;
    }
    for (auto& [name, p] : q) p += dx.segment<3>(point_col[name]);
    const double c = cost();
    if (c > out.cost_m2) {  // no descent: keep the previous estimate
      out.X_0v = X_before;
      q = q_before;
      break;
    }
    const double gain = out.cost_m2 - c;
    out.cost_m2 = c;
    if (dx.norm() < 1e-12 || gain <= tolerance_m2) break;
  }
  out.names.resize(nv);
  out.residuals_m.resize(nv);
  out.rms_m.assign(nv, 0);
  out.max_m.assign(nv, 0);
  for (size_t v = 0; v < nv; ++v) {
    if (!use[v]) continue;
    double ss = 0;
    for (const auto& [name, p] : points[v])
      if (auto it = q.find(name); it != q.end()) {
        const double e = (out.X_0v[v] * p - it->second).norm();
        out.names[v].push_back(name);
        out.residuals_m[v].push_back(e);
        ss += e * e;
        out.max_m[v] = std::max(out.max_m[v], e);
      }
    if (!out.residuals_m[v].empty()) out.rms_m[v] = std::sqrt(ss / out.residuals_m[v].size());
  }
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

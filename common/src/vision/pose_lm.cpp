#include "vgrasp/vision/pose_lm.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::vision {

void pose_residuals_jacobian(const std::array<Vec3, 4>& points_O, const std::array<Vec2, 4>& corners_n, double fx,
                             double fy, const Pose& X_CO, Eigen::Matrix<double, 8, 1>& r,
                             Eigen::Matrix<double, 8, 6>* J) {
  const Mat3 R = X_CO.linear();
  const Vec3 t = X_CO.translation();
  for (int k = 0; k < 4; ++k) {
    const Vec3 q = R * points_O[k];  // rotated point, before translation
    const Vec3 m = q + t;            // Eq. 4.35
    const double iz = 1.0 / m.z();
    r(2 * k) = fx * (m.x() * iz - corners_n[k].x());  // Eq. 4.33/4.34 (pixel units)
    r(2 * k + 1) = fy * (m.y() * iz - corners_n[k].y());
    if (J) {
      Eigen::Matrix<double, 2, 3> dproj;
      dproj << fx * iz, 0, -fx * m.x() * iz * iz, 0, fy * iz, -fy * m.y() * iz * iz;
      Mat3 skew_q;  // d(exp(δω) q)/dδω = -[q]×
      skew_q << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
      J->block<2, 3>(2 * k, 0) = dproj;
      J->block<2, 3>(2 * k, 3) = -dproj * skew_q;
    }
  }
}

double refine_pose_lm(const std::array<Vec3, 4>& points_O, const std::array<Vec2, 4>& corners_n, double fx,
                      double fy, Pose& X_CO, const PoseLmOptions& opt, Mat6* JtJ_out, int* iterations) {
  Eigen::Matrix<double, 8, 1> r, r_new;
  Eigen::Matrix<double, 8, 6> J;
  pose_residuals_jacobian(points_O, corners_n, fx, fy, X_CO, r, &J);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  int it = 0;
  for (; it < opt.max_iterations; ++it) {
    const Mat6 A = J.transpose() * J;
    const Eigen::Matrix<double, 6, 1> g = J.transpose() * r;
    bool accepted = false;
    for (int tries = 0; tries < 10 && !accepted; ++tries) {
      Mat6 Al = A;
      Al.diagonal() += lambda * A.diagonal().cwiseMax(1e-9);  // Eq. 4.36 with Marquardt scaling
      const Eigen::Matrix<double, 6, 1> delta = -Al.ldlt().solve(g);
      Pose X = X_CO;
      X.translation() += delta.head<3>();
      X.linear() = rotation_exp(delta.tail<3>()) * X_CO.linear();
      if (X.translation().z() <= 0) {
        lambda *= 10;
        continue;
      }
      pose_residuals_jacobian(points_O, corners_n, fx, fy, X, r_new, nullptr);
      const double c = r_new.squaredNorm();
      if (c <= cost) {
        const bool converged = (cost - c) <= 1e-12 * (1 + cost) || delta.norm() < 1e-12;
        X_CO = X;
        cost = c;
        lambda = std::max(lambda * 0.1, 1e-9);
        accepted = true;
        pose_residuals_jacobian(points_O, corners_n, fx, fy, X_CO, r, &J);
        if (converged) {
          if (iterations) *iterations = it + 1;
          if (JtJ_out) *JtJ_out = J.transpose() * J;
          return std::sqrt(cost / 4.0);
        }
      } else {
        lambda *= 10;
      }
    }
    if (!accepted) break;
  }
  if (JtJ_out) *JtJ_out = J.transpose() * J;
  if (iterations) *iterations = std::min(it, opt.max_iterations);
  return std::sqrt(cost / 4.0);  // RMS over 4 corners (per-corner 2-D error)
}

PoseLmResult estimate_square_pose(const std::array<Vec2, 4>& corners_n, double side_m, double fx, double fy,
                                  const std::optional<Pose>& prior_X_CO, const PoseLmOptions& opt) {
  if (!(side_m > 0) || !(fx > 0) || !(fy > 0))
    throw std::invalid_argument("estimate_square_pose: need side_m, fx, fy > 0, got " + std::to_string(side_m) + ", " +
                                std::to_string(fx) + ", " + std::to_string(fy));
  PoseLmResult out;
  const auto pts_O = marker_corners_O(side_m);
  std::vector<cv::Point3d> obj(4);
  std::vector<cv::Point2d> img(4);
  for (int k = 0; k < 4; ++k) {
    obj[k] = {pts_O[k].x(), pts_O[k].y(), pts_O[k].z()};
    img[k] = {corners_n[k].x(), corners_n[k].y()};
  }
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::solvePnPGeneric(obj, img, cv::Matx33d::eye(), cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE_SQUARE);
  } catch (const cv::Exception&) {
    return out;  // degenerate corners
  }
  if (rvecs.empty()) return out;
  struct Cand {
    Pose X;
    double rms;
    Mat6 JtJ;
    int its;
  };
  std::vector<Cand> cands;
  for (size_t s = 0; s < rvecs.size(); ++s) {
    Cand c;
    c.X = pose_from_rvec_tvec(Vec3(rvecs[s].at<double>(0), rvecs[s].at<double>(1), rvecs[s].at<double>(2)),
                              Vec3(tvecs[s].at<double>(0), tvecs[s].at<double>(1), tvecs[s].at<double>(2)));
    if (!(c.X.translation().z() > 0) || !is_valid_pose(c.X, 1e-6)) continue;
    c.rms = refine_pose_lm(pts_O, corners_n, fx, fy, c.X, opt, &c.JtJ, &c.its);
    if (std::isfinite(c.rms)) cands.push_back(c);
  }
  if (cands.empty()) return out;
  size_t best = 0;
  if (cands.size() > 1 && cands[1].rms < cands[0].rms) best = 1;
  size_t chosen = best;
  if (prior_X_CO) {
    // Third start: the previous pose itself (its basin may differ from both IPPE starts).
    Cand c;
    c.X = *prior_X_CO;
    if (c.X.translation().z() > 0 && is_valid_pose(c.X, 1e-6)) {
      c.rms = refine_pose_lm(pts_O, corners_n, fx, fy, c.X, opt, &c.JtJ, &c.its);
      if (std::isfinite(c.rms)) cands.push_back(c);
    }
    double best_angle = 1e300;
    for (size_t k = 0; k < cands.size(); ++k) {
      if (cands[k].rms > cands[best].rms * opt.flip_rms_factor + opt.flip_rms_slack_px) continue;
      const double a = rotation_angle_between(cands[k].X, *prior_X_CO);
      if (a < best_angle) best_angle = a, chosen = k;
    }
    out.used_prior = true;
  }
  const Cand& c = cands[chosen];
  out.ok = true;
  out.X_CO = c.X;
  out.reprojection_rms_px = c.rms;
  out.iterations = c.its;
  out.other_rms_px = c.rms;
  for (size_t k = 0; k < cands.size(); ++k) {
    if (k == chosen || rotation_angle_between(cands[k].X, c.X) < M_PI / 180) continue;
    if (!out.has_other || cands[k].rms < out.other_rms_px) {
      out.has_other = true;
      out.X_CO_other = cands[k].X;
      out.other_rms_px = cands[k].rms;
    }
  }
  out.ambiguity_ratio = out.has_other ? c.rms / std::max(out.other_rms_px, 1e-12) : 0.0;
  // sigma² from the residuals (2N − 6 = 2 degrees of freedom), floored.
  const double ssr = 4.0 * c.rms * c.rms;
  const double sigma2 = std::max(ssr / 2.0, opt.sigma_floor_px * opt.sigma_floor_px);
  Eigen::FullPivLU<Mat6> lu(c.JtJ);
  out.covariance = lu.isInvertible() ? Mat6(sigma2 * lu.inverse()) : Mat6(Mat6::Identity() * 1e6);
  return out;
}

Mat6 square_pose_covariance_floor(const Pose& X_CO, double side_m, double fx, double fy, double sigma_floor_px) {
  const auto pts_O = marker_corners_O(side_m);
  std::array<Vec2, 4> corners_n;
  for (int i = 0; i < 4; ++i) {
    const Vec3 p = X_CO * pts_O[static_cast<std::size_t>(i)];
    corners_n[static_cast<std::size_t>(i)] = Vec2(p.x() / p.z(), p.y() / p.z());
  }
  Eigen::Matrix<double, 8, 1> r;
  Eigen::Matrix<double, 8, 6> J;
  pose_residuals_jacobian(pts_O, corners_n, fx, fy, X_CO, r, &J);
  Eigen::FullPivLU<Mat6> lu(J.transpose() * J);
  return lu.isInvertible() ? Mat6(sigma_floor_px * sigma_floor_px * lu.inverse()) : Mat6(Mat6::Identity() * 1e6);
}

}  // namespace vgrasp::vision

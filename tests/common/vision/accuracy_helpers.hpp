#pragma once
// Shared by the accuracy tests. Accuracy of the full pipeline (detector + pose) on rendered views with ground truth:
// 10 cm red square, 640×480, distances 0.3–3 m, tilt up to 60° (random axis), roll ±45°,
// noise sigma 4 grey levels, blur 0.7 px, non-red clutter. Fixed seeds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>


#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/renderer.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace accuracy {
constexpr double kD2R = M_PI / 180;

Pose sample_view(std::mt19937_64&, const CameraIntrinsics& cam, double dist, double tilt_deg, double az_deg,
                 double roll_deg, double ux, double vy) {
  return marker_view_pose(cam, dist, tilt_deg, az_deg, roll_deg, ux, vy);
}

// The detector's first-frame labelling rule applied to the ground truth: a square is 4-fold
// symmetric, so the "correct" labels are those the documented rule gives on exact corners.
int rule_shift(const std::array<Vec2, 4>& gt) { return first_label_index(gt); }

struct Stats {
  int views = 0, found = 0, wrong = 0, flips = 0;
  std::vector<double> corner, trans_mm, trans_pct, rot_deg;
  double far_found_m = 0;
  static double mean(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
  }
  static double pct(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
  }
  void print(const char* name) const {
    std::printf("%s: views %d, found %d (%.1f%%), wrong %d, flips %d, farthest found %.2f m\n", name, views, found,
                100.0 * found / std::max(views, 1), wrong, flips, far_found_m);
    std::printf("  corner error px: mean %.3f, p95 %.3f | translation: mean %.2f mm, mean %.3f %% of distance, p95 %.3f %% | "
                "rotation: mean %.3f deg, p95 %.3f deg\n",
                mean(corner), pct(corner, 0.95), mean(trans_mm), mean(trans_pct), pct(trans_pct, 0.95), mean(rot_deg),
                pct(rot_deg, 0.95));
  }
};

void score(const RenderResult& r, const MarkerDetection& d, bool relabel, Stats& st) {
  ++st.views;
  if (!d.found) return;
  ++st.found;
  int s = relabel ? rule_shift(r.corners_px) : 0;
  std::array<Vec2, 4> gt;
  for (int k = 0; k < 4; ++k) gt[k] = r.corners_px[(k + s) % 4];
  // Relabelling by s rotates O about z by -s·90°: corner k of the new labels is old corner k+s.
  Pose X_gt = r.X_CO;
  X_gt.linear() = r.X_CO.linear() * Eigen::AngleAxisd(-s * M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  double ce = 0;
  for (int k = 0; k < 4; ++k) ce += (d.corners_px[k] - gt[k]).norm();
  ce /= 4;
  const double dist = r.X_CO.translation().norm();
  const double te = (d.X_CO.translation() - X_gt.translation()).norm();
  const double re = rotation_angle_between(d.X_CO, X_gt) / kD2R;
  if (ce > 2.0 || te > 0.05 * dist || re > 10) {
    ++st.wrong;
    if (ce < 2.0 && re > 10) ++st.flips;
    std::printf("  wrong: dist %.2f ce %.2f te %.1f mm re %.1f deg ambiguity %.2f\n", dist, ce, te * 1000, re, d.ambiguity_ratio);
    return;
  }
  st.corner.push_back(ce);
  st.trans_mm.push_back(te * 1000);
  st.trans_pct.push_back(100 * te / dist);
  st.rot_deg.push_back(re);
  st.far_found_m = std::max(st.far_found_m, r.X_CO.translation().z());
}

struct ViewParams {
  double dist, tilt, az, roll, u, v;
};

ViewParams draw(std::mt19937_64& rng, const CameraIntrinsics& cam) {
  std::uniform_real_distribution<double> U(0, 1);
  ViewParams p;
  p.dist = 0.3 + 2.7 * U(rng);
  p.tilt = 60 * U(rng);
  p.az = 360 * U(rng);
  p.roll = -45 + 90 * U(rng);
  const double side_px = cam.fx * 0.1 / p.dist;
  const double mx = std::max(0.0, cam.cx - side_px), my = std::max(0.0, cam.cy - side_px);
  p.u = cam.cx + (2 * U(rng) - 1) * mx;
  p.v = cam.cy + (2 * U(rng) - 1) * my;
  return p;
}
}  // namespace accuracy


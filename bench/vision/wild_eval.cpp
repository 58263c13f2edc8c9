// Marker detection on cluttered scenes (wild_scenes.hpp): independent images, the
// detector's default settings, or with the operator's click on the marker in each image.
//   wild_eval [FIRST_SEED] [COUNT] [--click] [--track] [--verbose] [--write DIR] [--surround F (0.3; 0 = off)]
//             [--pixel-fit-max-side PX (the detector's 20; 0 = edge lines only)]
//             [--kind visible|partly_outside|half_occluded|absent] [--hsv HMIN,HMAX,SMIN,SMAX,VMIN,VMAX]
// Prints, per kind, found / wrong / LOST reasons, and corner and translation errors. With
// --click the operator also clicks the visible part of a marker partly outside the image or
// half hidden (its red pixel nearest its centre), where nothing may be FOUND either.
// --write DIR: the images as <kind>_<seed>.jpg, with camera.yaml, truth.csv (marker side,
// corners and X_CO of each image) and picks.csv (an operator's click on each visible
// marker), as `detect --calib DIR/camera.yaml --picks DIR/picks.csv DIR` reads them.
// Seeds 1–1000 are the tuning set; 100001 and above were never tuned on.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "vgrasp/io/calibration_yaml.hpp"

#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/target_selection.hpp"
#include "vgrasp/vision/wild_scenes.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
// Where an operator clicks on a marker that is partly outside the image or half hidden: its
// red pixel nearest its centre (inside the true quadrilateral, in the default range); none
// when no part of it shows.
std::optional<Vec2> click_on_visible_part(const WildRender& r) {
  const auto& q = r.truth.corners_px;
  const Vec2 c = (q[0] + q[1] + q[2] + q[3]) / 4;
  const HsvRange range = default_red_range();
  std::optional<Vec2> best;
  double best_d = 1e300;
  for (int y = 0; y < r.image.rows; ++y)
    for (int x = 0; x < r.image.cols; ++x) {
      const Vec2 p(x, y);
      bool in = true;
      for (int k = 0; k < 4 && in; ++k) {
        const Vec2 e = q[(k + 1) % 4] - q[k], u = p - q[k];
        in = e.x() * u.y() - e.y() * u.x() > 0;
      }
      if (!in) continue;
      const cv::Vec3b b = r.image.at<cv::Vec3b>(y, x);
      if (!hsv_in_range(b[0], b[1], b[2], range)) continue;
      const double d = (p - c).squaredNorm();
      if (d < best_d) best_d = d, best = p;
    }
  return best;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  std::uint64_t first = 1;
  int count = 200;
  bool click = false, track = false, verbose = false;
  std::string write_dir, only_kind;
  HsvRange range = default_red_range();
  double pixel_fit_max_side = MarkerDetectorConfig{}.pixel_fit_max_side_px;  // 0: edge lines only
  double surround = 0.3;  // photos of stickers with a margin (MarkerDetectorConfig::max_surround_change)
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--click") click = true;
    else if (a == "--track") track = true;
    else if (a == "--verbose") verbose = true;
    else if (a == "--write" && i + 1 < argc) write_dir = argv[++i];
    else if (a == "--surround" && i + 1 < argc) surround = std::atof(argv[++i]);
    else if (a == "--pixel-fit-max-side" && i + 1 < argc) pixel_fit_max_side = std::atof(argv[++i]);
    else if (a == "--kind" && i + 1 < argc) only_kind = argv[++i];
    else if (a == "--hsv" && i + 1 < argc) {
      try {
        range = parse_hsv_range(argv[++i]);
      } catch (const std::invalid_argument& e) {
        std::fprintf(stderr, "wild_eval: --hsv: %s\n", e.what());
        return 2;
      }
    }
    else pos.push_back(a);
  }
  if (pos.size() > 0) first = std::strtoull(pos[0].c_str(), nullptr, 10);
  if (pos.size() > 1) count = std::atoi(pos[1].c_str());
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  const WildKind kinds[] = {WildKind::kVisible, WildKind::kPartlyOutside, WildKind::kHalfOccluded, WildKind::kAbsent};
  double total_us = 0;
  int frames = 0;
  std::ofstream truth_csv, picks_csv;
  if (!write_dir.empty()) {
    io::save_camera_calibration(write_dir + "/camera.yaml", cam, 0.0);
    truth_csv.open(write_dir + "/truth.csv");
    picks_csv.open(write_dir + "/picks.csv");
    if (!truth_csv || !picks_csv) {
      std::fprintf(stderr, "wild_eval: cannot write into %s\n", write_dir.c_str());
      return 2;
    }
    truth_csv << "file,kind,marker_side_m,u1,v1,u2,v2,u3,v3,u4,v4,tx_m,ty_m,tz_m,qw,qx,qy,qz\n";
    picks_csv << "file,u,v\n";
  }
  if (!only_kind.empty() &&
      std::none_of(std::begin(kinds), std::end(kinds), [&](WildKind k) { return only_kind == to_string(k); })) {
    std::fprintf(stderr, "wild_eval: --kind: expected visible, partly_outside, half_occluded or absent, got '%s'\n",
                 only_kind.c_str());
    return 2;
  }
  for (WildKind kind : kinds) {
    if (!only_kind.empty() && only_kind != to_string(kind)) continue;
    MarkerWorkspace ws;
    int n = 0, found = 0, wrong = 0, small = 0, found_small = 0, ambiguous = 0, ambiguous_wrong = 0, ambiguous_neither = 0;
    std::map<std::string, int> reasons;
    std::vector<double> corner, trans, nees_full;
    std::array<double, 6> nees_axis{};
    for (int k = 0; k < count; ++k) {
      const WildScene sc = sample_wild_scene(first + k, kind, cam);
      const WildRender r = render_wild_scene(cam, sc, rws);
      if (!write_dir.empty()) {
        const std::string name = std::string(to_string(kind)) + "_" + std::to_string(first + k) + ".jpg";
        cv::imwrite(write_dir + "/" + name, r.image, {cv::IMWRITE_JPEG_QUALITY, 92});
        truth_csv << name << "," << to_string(kind) << "," << sc.scene.marker_side_m;
        const bool has_truth = kind == WildKind::kVisible;
        for (const Vec2& c : r.truth.corners_px) {
          if (has_truth) truth_csv << "," << c.x() << "," << c.y();
          else truth_csv << ",,";
        }
        const Eigen::Quaterniond q(r.truth.X_CO.linear());
        if (has_truth)
          truth_csv << "," << r.truth.X_CO.translation().x() << "," << r.truth.X_CO.translation().y() << ","
                    << r.truth.X_CO.translation().z() << "," << q.w() << "," << q.x() << "," << q.y() << "," << q.z();
        else truth_csv << ",,,,,,,";
        truth_csv << "\n";
        if (has_truth) picks_csv << name << "," << r.click_px.x() << "," << r.click_px.y() << "\n";
      }
      MarkerDetectorConfig cfg;
      cfg.marker_side_m = sc.scene.marker_side_m;
      cfg.hsv = range;
      cfg.tracking = track;
      cfg.max_surround_change = surround;
      cfg.pixel_fit_max_side_px = pixel_fit_max_side;
      // The operator clicks the marker wherever some of it shows (never on an absent one).
      std::optional<Vec2> click_px;
      if (click && kind == WildKind::kVisible) click_px = r.click_px;
      else if (click && kind != WildKind::kAbsent) click_px = click_on_visible_part(r);
      if (click_px) {
        const PickResult p = hsv_range_from_pick(r.image, static_cast<int>(std::lround(click_px->x())),
                                                 static_cast<int>(std::lround(click_px->y())));
        cfg.hsv = p.range;
        cfg.click_px = *click_px;
      }
      if (!track) ws.reset_tracking();
      const auto t0 = std::chrono::steady_clock::now();
      const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
      total_us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      ++frames;
      ++n;
      const bool is_small = r.min_side_px < 12;
      small += is_small;
      if (!d.found) {
        std::string reason = d.lost_reason.substr(0, d.lost_reason.find_first_of("(0123456789"));
        ++reasons[reason];
        if (verbose && kind == WildKind::kVisible) std::printf("  LOST %s | side %.1f px | %s\n", d.lost_reason.c_str(), r.min_side_px, sc.describe().c_str());
        continue;
      }
      if (verbose && kind == WildKind::kVisible) {
        const TruthError e = compare_to_truth(r.truth.corners_px, r.truth.X_CO, d.corners_px, d.X_CO);
        std::printf("  POSE %s %s rms %.4f other %.4f angle %.1f wrong %d side %.1f noise %.1f edge %.4f ce %.4f sq %.2f | %s\n",
                    d.pose_ambiguous ? "AMBIGUOUS" : "FOUND", d.pixel_fit ? "pixels" : "edges", d.reprojection_rms_px,
                    d.alternative_rms_px, d.alternative_angle_deg, e.wrong() ? 1 : 0, r.min_side_px, sc.render.noise_sigma, d.edge_fit_rms_px, e.corner_px,
                    d.square_fit_ratio, sc.describe().c_str());
      }
      if (d.pose_ambiguous) {
        ++ambiguous;
        if (kind == WildKind::kVisible) {
          const TruthError e = compare_to_truth(r.truth.corners_px, r.truth.X_CO, d.corners_px, d.X_CO);
          ambiguous_wrong += e.wrong();
          const TruthError e2 = compare_to_truth(r.truth.corners_px, r.truth.X_CO, d.corners_px, d.X_CO_alternative);
          if (e.wrong() && e2.wrong()) {
            ++ambiguous_neither;
            if (verbose)
              std::printf("  AMBIGUOUS NEITHER ce %.2f px rot %.1f / %.1f deg trans %.1f / %.1f %% | %s\n", e.corner_px,
                          e.rotation_deg, e2.rotation_deg, 100 * e.translation_frac, 100 * e2.translation_frac,
                          sc.describe().c_str());
          }
        }
        continue;
      }
      ++found;
      found_small += is_small;
      if (kind != WildKind::kVisible) {
        ++wrong;
        if (verbose)
          std::printf("  FOUND on %s rms %.3f px, alternative %.3f px, square fit ratio %.1f | %s\n", to_string(kind),
                      d.reprojection_rms_px, d.alternative_rms_px, d.square_fit_ratio, sc.describe().c_str());
        continue;
      }
      const TruthError e = compare_to_truth(r.truth.corners_px, r.truth.X_CO, d.corners_px, d.X_CO);
      if (e.wrong()) {
        ++wrong;
        if (verbose)
          std::printf("  WRONG ce %.2f px rot %.1f deg trans %.1f %% amb %.2f | %s\n", e.corner_px, e.rotation_deg,
                      100 * e.translation_frac, d.ambiguity_ratio, sc.describe().c_str());
        continue;
      }
      corner.push_back(e.corner_px);
      trans.push_back(100 * e.translation_frac);
      {  // NEES of the published covariance, the truth in the detector's labelling
        const Pose X_gt = truth_in_detection_labels(r.truth.corners_px, r.truth.X_CO, d.corners_px);
        Eigen::Matrix<double, 6, 1> err;
        err.head<3>() = d.X_CO.translation() - X_gt.translation();
        err.tail<3>() = rotation_log(d.X_CO.linear() * X_gt.linear().transpose());
        for (int i = 0; i < 6; ++i) nees_axis[static_cast<std::size_t>(i)] += err(i) * err(i) / d.covariance(i, i);
        nees_full.push_back(err.dot(d.covariance.ldlt().solve(err)));
        if (verbose && nees_full.back() > 100)
          std::printf("  NEES %.0f corners %.3f px rms %.3f | %s\n", nees_full.back(), e.corner_px, d.reprojection_rms_px,
                      sc.describe().c_str());
      }
    }
    std::printf("%-15s %4d images: FOUND %4d (%.1f %%), wrong %d; AMBIGUOUS %d (wrong branch first %d, neither right %d); side < 12 px: %d "
                "(found %d); corners median %.3f px, translation median %.3f %% of distance\n",
                to_string(kind), n, found, 100.0 * found / std::max(n, 1), wrong, ambiguous, ambiguous_wrong, ambiguous_neither, small,
                found_small, median(corner), median(trans));
    if (!nees_full.empty()) {
      const double m = static_cast<double>(nees_full.size());
      std::printf("    NEES per axis (1 expected): t %.2f %.2f %.2f, rotation %.2f %.2f %.2f; full median %.2f (5.35 "
                  "expected)\n",
                  nees_axis[0] / m, nees_axis[1] / m, nees_axis[2] / m, nees_axis[3] / m, nees_axis[4] / m,
                  nees_axis[5] / m, median(nees_full));
      std::vector<double> q = nees_full;
      std::sort(q.begin(), q.end());
      std::printf("    full NEES p90 %.1f (10.6 expected), p99 %.1f (16.8), over 100: %ld of %zu\n", q[q.size() * 9 / 10],
                  q[q.size() * 99 / 100], std::count_if(q.begin(), q.end(), [](double x) { return x > 100; }), q.size());
    }
    for (const auto& [r, c] : reasons) std::printf("    LOST %4d  %s\n", c, r.c_str());
  }
  std::printf("mean detection time %.3f ms per image\n", total_us / std::max(frames, 1) / 1000);
  return 0;
}

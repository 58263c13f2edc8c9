// marker_bench: single thread, 640×480, the same rendered frames for every method.
// Ours (full frame, tracking), the naive thesis pipeline (detect_marker_naive), AprilTag 3
// (36h11, decimate 1 and 2) and OpenCV aruco (4x4_50, sub-pixel corners), each on a
// marker of the same 10 cm size at the same poses (red square for ours and the naive
// pipeline, the tag's black square for the others). Poses: 20 smooth runs × 10 frames,
// 0.3–3 m, tilt ≤ 60°, roll ±45°, noise sigma 4, blur 0.7 px. Peers' poses: cv::solvePnP
// IPPE_SQUARE with the calibration's distortion, corners matched to ground truth.
// AprilTag corners are shifted by −0.5 px (its pixel-centre convention differs from OpenCV's).
// Usage: marker_bench [frames_per_run=10] [runs=20] [reps=3] [ours]   ("ours": skip the peers)
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/naive_pipeline.hpp"
#include "vgrasp/vision/renderer.hpp"

#ifdef VGRASP_HAVE_ARUCO
#include <opencv2/aruco.hpp>
#endif
#ifdef VGRASP_HAVE_APRILTAG
extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}
#endif

using namespace vgrasp;
using namespace vgrasp::vision;
using Clock = std::chrono::steady_clock;

namespace {
constexpr double kD2R = M_PI / 180;
constexpr double kSide = 0.10;

struct Frame {
  RenderResult red, tag, aruco;
};

struct Result {
  std::string name;
  std::vector<double> t_us;
  int frames = 0, found = 0, wrong = 0;
  int label_errors = 0;    // corners right but labelled otherwise than the ground truth says (counted in wrong)
  std::vector<int> shifts;  // coded tags: the label shift of each detection, checked against the modal one
  std::vector<double> corner, tpct, rdeg;
  double bias_x = 0, bias_y = 0;  // mean signed corner offset (detected − GT), px
  int bias_n = 0;
  std::map<std::string, std::vector<double>> stages;  // per-stage µs of the fastest rep
};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

// Scores detected corners and pose against the ground truth. Labels are scored too: for our
// detector and the thesis pipeline (a plain square, 4-fold symmetric) the correct labels are
// those the documented rule gives on the exact corners (`first_label_index`) — of this frame
// without tracking, of the run's first frame with it — passed as `expected_shift`; corners in
// the right places with other labels are a label error, counted as wrong. For coded tags
// (`own_pose` null, `expected_shift` -1) the label shift of each detection is recorded and
// checked against the modal one after the run (a tag's code fixes its labels).
void score_corners(const CameraIntrinsics& cam, const RenderResult& gt, std::array<Vec2, 4> c, const Pose* own_pose,
                   Result& r, int expected_shift = -1) {
  // Orientation: make clockwise.
  double area = 0;
  for (int k = 0; k < 4; ++k) area += c[k].x() * c[(k + 1) % 4].y() - c[(k + 1) % 4].x() * c[k].y();
  if (area < 0) std::swap(c[1], c[3]);
  int best = 0;
  double be = 1e300;
  for (int s = 0; s < 4; ++s) {
    double e = 0;
    for (int k = 0; k < 4; ++k) e += (c[(k + s) % 4] - gt.corners_px[k]).squaredNorm();
    if (e < be) be = e, best = s;
  }
  std::array<Vec2, 4> m;
  double ce = 0;
  for (int k = 0; k < 4; ++k) m[k] = c[(k + best) % 4], ce += (m[k] - gt.corners_px[k]).norm() / 4;
  if (ce < 2) {
    for (int k = 0; k < 4; ++k) r.bias_x += m[k].x() - gt.corners_px[k].x(), r.bias_y += m[k].y() - gt.corners_px[k].y();
    r.bias_n += 4;
  }
  Pose X;
  Pose X_gt = gt.X_CO;
  if (own_pose) {
    X = *own_pose;
    // Which ground-truth corner each of our labels sits on (our corner k = GT corner k + s).
    int s_own = 0;
    double bo = 1e300;
    for (int s = 0; s < 4; ++s) {
      double e = 0;
      for (int k = 0; k < 4; ++k) e += (c[k] - gt.corners_px[(k + s) % 4]).squaredNorm();
      if (e < bo) bo = e, s_own = s;
    }
    if (expected_shift >= 0 && s_own != expected_shift && ce <= 2) {
      ++r.label_errors;
      ++r.wrong;
      return;
    }
    X_gt.linear() = gt.X_CO.linear() * Eigen::AngleAxisd(-s_own * M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  } else {
    const auto O = marker_corners_O(kSide);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (int k = 0; k < 4; ++k) obj.emplace_back(O[k].x(), O[k].y(), O[k].z()), img.emplace_back(m[k].x(), m[k].y());
    cv::Mat rvec, tvec;
    if (ce <= 2) r.shifts.push_back(best);
    cv::solvePnP(obj, img, cam.K_cv(), cam.distortion_cv(), rvec, tvec, false, cv::SOLVEPNP_IPPE_SQUARE);
    X = pose_from_rvec_tvec(Vec3(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
                            Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  }
  const double dist = gt.X_CO.translation().norm();
  const double te = (X.translation() - X_gt.translation()).norm();
  const double re = rotation_angle_between(X, X_gt) / kD2R;
  if (ce > 2 || re > 10 || te > 0.05 * dist) {
    ++r.wrong;
    return;
  }
  r.corner.push_back(ce);
  r.tpct.push_back(100 * te / dist);
  r.rdeg.push_back(re);
}

template <class F>
double time_us(F&& f, int reps) {
  double best = 1e300;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  const int per_run = argc > 1 ? std::atoi(argv[1]) : 10;
  const int runs = argc > 2 ? std::atoi(argv[2]) : 20;
  const int reps = argc > 3 ? std::atoi(argv[3]) : 3;
  const bool ours_only = argc > 4 && std::string(argv[4]) == "ours";
  cv::setNumThreads(1);
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  RenderOptions ropt;
  ropt.noise_sigma = 4;
  ropt.blur_sigma_px = 0.7;

  cv::Mat tag_tex, aruco_tex;
#ifdef VGRASP_HAVE_APRILTAG
  apriltag_family_t* fam = tag36h11_create();
  {
    image_u8_t* im = apriltag_to_image(fam, 0);  // 10×10 cells incl. the 1-cell white border
    tag_tex.create(im->height, im->width, CV_8UC1);
    for (int y = 0; y < im->height; ++y)
      for (int x = 0; x < im->width; ++x) tag_tex.at<std::uint8_t>(y, x) = im->buf[y * im->stride + x];
    std::free(im->buf);  // image_u8_destroy is not exported by Debian's libapriltag
    std::free(im);
  }
  apriltag_detector_t* td1 = apriltag_detector_create();
  apriltag_detector_add_family(td1, fam);
  td1->nthreads = 1;
  td1->quad_decimate = 1;
  td1->refine_edges = true;  // AprilTag's own default, stated: edges refined on the full-resolution image
  apriltag_detector_t* td2 = apriltag_detector_create();
  apriltag_detector_add_family(td2, fam);
  td2->nthreads = 1;
  td2->quad_decimate = 2;
  td2->refine_edges = true;
#endif
#ifdef VGRASP_HAVE_ARUCO
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::aruco::drawMarker(dict, 0, 6, aruco_tex, 1);  // 6×6 cells, black border included
  cv::Ptr<cv::aruco::DetectorParameters> aparams = cv::aruco::DetectorParameters::create();
  aparams->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
#endif

  std::printf("rendering %d frames x 3 scenes...\n", per_run * runs);
  std::vector<Frame> frames;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> U(0, 1);
  auto draw = [&](double* p) {
    p[0] = 0.3 + 2.7 * U(rng);
    p[1] = 60 * U(rng);
    p[2] = 360 * U(rng);
    p[3] = -45 + 90 * U(rng);
    const double side = cam.fx * 0.125 / p[0];
    p[4] = cam.cx + (2 * U(rng) - 1) * std::max(0.0, cam.cx - side);
    p[5] = cam.cy + (2 * U(rng) - 1) * std::max(0.0, cam.cy - side);
  };
  for (int r = 0; r < runs; ++r) {
    double a[6], b[6];
    draw(a);
    draw(b);
    for (int f = 0; f < per_run; ++f) {
      const double t = per_run > 1 ? f / (per_run - 1.0) : 0;
      double p[6];
      for (int i = 0; i < 6; ++i) p[i] = a[i] + t * (b[i] - a[i]);
      p[2] = a[2] + 0.2 * t * (b[2] - a[2]);
      MarkerScene sc;
      sc.X_CO = marker_view_pose(cam, p[0], p[1], p[2], p[3], p[4], p[5]);
      sc.clutter_seed = static_cast<std::uint64_t>(r);
      ropt.seed = static_cast<std::uint64_t>(r * 1000 + f + 1);
      Frame fr;
      fr.red = render_marker_scene(cam, sc, ropt, rws);
      fr.red.image = fr.red.image.clone();
      if (!tag_tex.empty()) {
        sc.texture = tag_tex;
        sc.texture_side_m = kSide * 10.0 / 8.0;
        fr.tag = render_marker_scene(cam, sc, ropt, rws);
        fr.tag.image = fr.tag.image.clone();
      }
      if (!aruco_tex.empty()) {
        sc.texture = aruco_tex;
        sc.texture_side_m = kSide;
        fr.aruco = render_marker_scene(cam, sc, ropt, rws);
        fr.aruco.image = fr.aruco.image.clone();
      }
      frames.push_back(std::move(fr));
    }
  }

  std::vector<Result> results;
  // Ours, full frame and tracking.
  for (int tracking = 0; tracking < 2; ++tracking) {
    Result res;
    res.name = tracking ? "ours tracking" : "ours full frame";
    MarkerDetectorConfig cfg;
    cfg.tracking = tracking != 0;
    MarkerWorkspace ws;
    MarkerDetection d;
    for (size_t i = 0; i < frames.size(); ++i) {
      if (i % per_run == 0) ws.reset_tracking();
      const MarkerWorkspace saved = ws;
      double best = 1e300;
      StageTimes best_stages;
      for (int k = 0; k < reps; ++k) {
        ws = saved;
        const auto t0 = Clock::now();
        detect_marker(frames[i].red.image, cam, cfg, ws, d);
        const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
        if (us < best) best = us, best_stages = d.stage_times;
      }
      ++res.frames;
      if (tracking && i % per_run == 0) {
        --res.frames;  // first frame of a run is a full-frame search: not a tracking sample
      } else {
        res.t_us.push_back(best);
      }
      if (!d.found) continue;
      if (!(tracking && i % per_run == 0)) {
        ++res.found;
        for (const auto& [n, us] : best_stages) res.stages[n].push_back(us);
        const std::size_t first = i - i % static_cast<std::size_t>(per_run);
        const int expected = first_label_index(frames[tracking ? first : i].red.corners_px);
        const int label_errors_before = res.label_errors;
        score_corners(cam, frames[i].red, d.corners_px, &d.X_CO, res, expected);
        if (res.label_errors > label_errors_before)
          std::printf("  %s: label error in frame %zu of run %zu\n", res.name.c_str(), i % per_run, i / per_run);
      }
    }
    results.push_back(res);
  }
  if (!ours_only) {
    Result res;
    res.name = "naive thesis pipeline";
    NaivePipelineParams np;
    MarkerDetection d;
    for (const auto& f : frames) {
      res.t_us.push_back(time_us([&] { d = detect_marker_naive(f.red.image, cam, np); }, reps));
      ++res.frames;
      if (!d.found) continue;
      ++res.found;
      score_corners(cam, f.red, d.corners_px, &d.X_CO, res, first_label_index(f.red.corners_px));
    }
    results.push_back(res);
  }
#ifdef VGRASP_HAVE_APRILTAG
  for (int dec = 1; dec <= 2 && !ours_only; ++dec) {
    Result res;
    res.name = "AprilTag 3 36h11 decimate " + std::to_string(dec);
    apriltag_detector_t* td = dec == 1 ? td1 : td2;
    cv::Mat grey;
    for (const auto& f : frames) {
      std::array<Vec2, 4> c{};
      bool found = false;
      res.t_us.push_back(time_us(
          [&] {
            cv::cvtColor(f.tag.image, grey, cv::COLOR_BGR2GRAY);
            image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step), grey.data};
            zarray_t* dets = apriltag_detector_detect(td, &im);
            found = false;
            for (int i = 0; i < zarray_size(dets); ++i) {
              apriltag_detection_t* det;
              zarray_get(dets, i, &det);
              if (det->id != 0) continue;
              found = true;
              // AprilTag's corners put pixel centres at +0.5 (measured offset +0.50/+0.48 px
              // against ground truth): convert to OpenCV's convention for a fair comparison.
              for (int k = 0; k < 4; ++k) c[k] = Vec2(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
            }
            apriltag_detections_destroy(dets);
          },
          reps));
      ++res.frames;
      if (!found) continue;
      ++res.found;
      score_corners(cam, f.tag, c, nullptr, res);
    }
    results.push_back(res);
  }
#endif
#ifdef VGRASP_HAVE_ARUCO
  // aruco with sub-pixel corners, and with its AprilTag-style edge refinement (its most
  // accurate setting in OpenCV 4.6).
  for (int refine = 0; refine < 2 && !ours_only; ++refine) {
    Result res;
    res.name = refine == 0 ? "OpenCV aruco 4x4 subpix" : "OpenCV aruco 4x4 apriltag-refine";
    aparams->cornerRefinementMethod = refine == 0 ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_APRILTAG;
    for (const auto& f : frames) {
      std::vector<int> ids;
      std::vector<std::vector<cv::Point2f>> corners;
      res.t_us.push_back(time_us([&] { cv::aruco::detectMarkers(f.aruco.image, dict, corners, ids, aparams); }, reps));
      ++res.frames;
      bool found = false;
      std::array<Vec2, 4> c{};
      for (size_t i = 0; i < ids.size(); ++i)
        if (ids[i] == 0) {
          found = true;
          // The AprilTag refinement returns AprilTag's convention (pixel centres at +0.5:
          // measured offset +0.48/+0.46 px against ground truth), like AprilTag itself.
          const double off = refine == 1 ? 0.5 : 0.0;
          for (int k = 0; k < 4; ++k) c[k] = Vec2(corners[i][k].x - off, corners[i][k].y - off);
        }
      if (!found) continue;
      ++res.found;
      score_corners(cam, f.aruco, c, nullptr, res);
    }
    results.push_back(res);
  }
#endif
  // Reference floor: what one pass over the BGR frame costs — a copy (std::memcpy), a
  // vectorised read (cv::sum), and a plain scalar byte loop — and cvtColor BGR→HSV.
  volatile std::uint64_t sink = 0;
  volatile double sink_d = 0;
  std::vector<double> t_pass, t_hsv, t_copy, t_sum;
  cv::Mat hsv, copy(frames[0].red.image.size(), frames[0].red.image.type());
  for (int i = 0; i < 50; ++i) {
    const cv::Mat& im = frames[i % frames.size()].red.image;
    t_pass.push_back(time_us(
        [&] {
          std::uint64_t s = 0;
          for (int y = 0; y < im.rows; ++y) {
            const std::uint8_t* p = im.ptr<std::uint8_t>(y);
            for (int x = 0; x < im.cols * 3; ++x) s += p[x];
          }
          sink = sink + s;
        },
        reps));
    t_hsv.push_back(time_us([&] { cv::cvtColor(im, hsv, cv::COLOR_BGR2HSV); }, reps));
    t_copy.push_back(time_us([&] { std::memcpy(copy.data, im.data, im.total() * im.elemSize()); }, reps));
    t_sum.push_back(time_us([&] { sink_d = sink_d + cv::sum(im)[0]; }, reps));
  }

  for (auto& r : results) {  // coded tags: a detection whose labels differ from the modal shift is wrong
    if (r.shifts.empty()) continue;
    int count[4] = {0, 0, 0, 0};
    for (int sh : r.shifts) ++count[sh];
    const int mode = static_cast<int>(std::max_element(count, count + 4) - count);
    r.label_errors = static_cast<int>(r.shifts.size()) - count[mode];
    r.wrong += r.label_errors;
  }
  std::printf("\n%-32s %9s %9s %8s %7s %7s %7s %10s %10s %10s %9s\n", "method", "median_us", "p99_us", "detect%", "wrong",
              "labels", "ratio", "corner_px", "trans_%", "rot_deg", "p95corner");
  const double ours_full = pct(results[0].t_us, 0.5);
  for (const auto& r : results) {
    const double med = pct(r.t_us, 0.5);
    std::printf("%-32s %9.1f %9.1f %8.1f %7d %7d %7.1f %10.3f %10.3f %10.3f %9.3f\n", r.name.c_str(), med, pct(r.t_us, 0.99),
                100.0 * r.found / std::max(1, r.frames), r.wrong, r.label_errors, med / ours_full, mean(r.corner), mean(r.tpct),
                mean(r.rdeg), pct(r.corner, 0.95));
  }
  std::printf("(ratio = median time / ours full-frame median; wrong includes the label errors (labels); accuracy over detected, "
              "non-wrong frames)\n");
  for (const auto& r : results)
    std::printf("mean signed corner offset %-30s dx %+.3f dy %+.3f px\n", r.name.c_str(), r.bias_x / std::max(1, r.bias_n),
                r.bias_y / std::max(1, r.bias_n));
  for (int k = 0; k < 2; ++k) {
    std::printf("per-stage median / p99 us (%s):", results[k].name.c_str());
    for (const char* n : {"find", "segment", "corners", "refine", "pose", "total"})
      std::printf(" %s %.0f/%.0f", n, pct(results[k].stages[n], 0.5), pct(results[k].stages[n], 0.99));
    std::printf("\n");
  }
  std::printf("reference floor, one pass over a 640x480x3 frame (medians): memcpy %.1f us, cv::sum %.1f us, scalar byte loop %.1f us; "
              "cv::cvtColor BGR2HSV %.1f us\n",
              pct(t_copy, 0.5), pct(t_sum, 0.5), pct(t_pass, 0.5), pct(t_hsv, 0.5));
#ifdef VGRASP_HAVE_APRILTAG
  apriltag_detector_destroy(td1);
  apriltag_detector_destroy(td2);
  tag36h11_destroy(fam);
#endif
  return 0;
}

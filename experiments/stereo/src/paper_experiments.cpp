#include "vgrasp/experiments/paper_experiments.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <random>
#include <thread>

#include "vgrasp/experiments/example_scene.hpp"
#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/stereo_calibration.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"
#include "vgrasp/stereo/triangulation.hpp"

namespace vgrasp::stereo {
namespace {

StereoRig rig_of(const Mat34& PL, const Mat34& PR) {
  StereoRig r;
  r.left.P = PL;
  r.right.P = PR;
  r.width = paper::kImageWidth;
  r.height = paper::kImageHeight;
  return r;
}

using Noise = std::normal_distribution<double>;

std::vector<Vec2> noisy_pixels(const Mat34& P, const std::vector<Vec3>& p_W, std::mt19937_64& rng, Noise& N) {
  std::vector<Vec2> uv;
  uv.reserve(p_W.size());
  for (const Vec3& p : p_W) uv.push_back(project(P, p) + Vec2(N(rng), N(rng)));
  return uv;
}

// What a user of the rig (true_rig) would have: both cameras calibrated from the
// plate's noisy pixels. Plate marks outside an image are an error of the set-up.
StereoRig calibrated_rig(const StereoRig& true_rig, const std::vector<Vec3>& plate, LinearMethod method,
                         std::mt19937_64& rng, Noise& N, std::vector<std::string>& errors, const std::string& what) {
  for (int i = 0; i < 2; ++i)
    for (const Vec3& p : plate) {
      const Vec2 uv = project(true_rig.camera(i).P, p);
      if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() < true_rig.width && uv.y() < true_rig.height)) {
        errors.push_back(what + ": a calibration mark falls outside the " + (i ? "right" : "left") + " image");
        return true_rig;
      }
    }
  const auto uvL = noisy_pixels(true_rig.left.P, plate, rng, N);
  const auto uvR = noisy_pixels(true_rig.right.P, plate, rng, N);
  return calibrate_stereo_linear(plate, uvL, plate, uvR, true_rig.width, true_rig.height, method).rig;
}

cv::Rect around(const std::vector<Vec2>& pts, int pad) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Vec2& p : pts) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  const int a = static_cast<int>(std::floor(x0)) - pad, b = static_cast<int>(std::floor(y0)) - pad;
  return {a, b, static_cast<int>(std::ceil(x1)) + pad - a, static_cast<int>(std::ceil(y1)) + pad - b};
}

// Operator rectangles for polygon corner k: around 30–50 % of its two edges.
VertexSpec corner_vertex(const std::string& name, const Mat34 P[2], const std::vector<Vec3>& poly, size_t k) {
  VertexSpec v{name, {}};
  const Vec3& c = poly[k];
  for (const Vec3* n : {&poly[(k + 1) % poly.size()], &poly[(k + poly.size() - 1) % poly.size()]})
    for (int i = 0; i < 2; ++i)
      v.rects[i].push_back(RectSpec{around({project(P[i], c + 0.3 * (*n - c)), project(P[i], c + 0.5 * (*n - c))}, 4), {}, {}});
  return v;
}


std::string fmt_quantity(const char* what, double sigma_px, const char* fit) {
  char s[24];
  std::snprintf(s, sizeof s, ", σ %.2g px, ", sigma_px);
  return what + std::string(s) + fit;
}

}  // namespace

PaperReproduction reproduce_paper(unsigned seed, double sigma_px) {
  PaperReproduction out;
  out.seed = seed;
  out.sigma_px = sigma_px;
  std::mt19937_64 rng(seed);
  Noise N(0, sigma_px);
  PaperFigures* fig[2] = {&out.exact, &out.calibrated};

  // §4.1: calibrate from the plate's noisy pixels, then triangulate 99 other
  // points (between the calibration points) with fresh noise.
  const StereoRig rig16 = rig_of(paper::H_L_m(), paper::H_R_m());
  const auto plate = paper::calibration_plate_points_m();
  const auto other = paper::plate_points_for_rig_m(paper::H_L_m(), paper::H_R_m(), 11, 0.010, 0.015, Vec3(0.5, 0.5, 0.5));
  StereoRig cal16[2];
  for (int m = 0; m < 2; ++m)
    cal16[m] = calibrated_rig(rig16, plate, m ? LinearMethod::kH34 : LinearMethod::kNormalisedDlt, rng, N, out.errors,
                              "§4.1 calibration");
  {
    const auto uvL = noisy_pixels(rig16.left.P, other, rng, N), uvR = noisy_pixels(rig16.right.P, other, rng, N);
    auto errors_of = [&](const StereoRig& r, double* mean_mm, double* max_mm) {
      double sum = 0, worst = 0;
      for (size_t i = 0; i < other.size(); ++i) {
        const double e = (*triangulate(r.left.P, r.right.P, uvL[i], uvR[i]) - other[i]).norm();
        sum += e;
        worst = std::max(worst, e);
      }
      *mean_mm = 1e3 * sum / other.size();
      *max_mm = 1e3 * worst;
    };
    for (int m = 0; m < 2; ++m) errors_of(cal16[m], &out.calib_mean_mm[m], &out.calib_max_mm[m]);
    errors_of(rig16, &out.exact_mean_mm, &out.exact_max_mm);
  }

  // Table 1: the sphere, rendered through the true 8 mm rig, through an operator script.
  {
    const auto [L8, R8] = paper::rig_8mm_m();
    const StereoRig rig8 = rig_of(L8, R8);
    const StereoRig rigs[2] = {
        rig8, calibrated_rig(rig8, paper::plate_points_for_rig_m(L8, R8), LinearMethod::kNormalisedDlt, rng, N,
                             out.errors, "Table 1 calibration")};
    const CameraDecomposition dL = decompose(L8), dR = decompose(R8);
    const Vec3 bis = (dL.optical_axis_W() + dR.optical_axis_W()).normalized();
    const Vec3 cross = paper::optical_axes_crossing(L8, R8).p_W;
    const Vec3 centres[2] = {cross - 0.07 * bis, cross};
    for (int pos = 0; pos < 2; ++pos) {
      OperatorScript s;
      s.views.push_back(ViewSpec{"v", {"l", "r"}});
      ObjectSpec ball{"sphere", PrimitiveType::kSphere, "", "v", EdgeOptions{}, {}, {EllipseSpec{"outline", {}}}};
      ViewImages vi;
      for (int i = 0; i < 2; ++i) {
        const Mat34& P = i ? R8 : L8;
        const Mat3 Q = sphere_image_conic(P, centres[pos], paper::kSphereRadius_m);
        cv::Mat img(480, 640, CV_8U, cv::Scalar(50));
        fill_ellipse_aa(img, Q, 190);
        blur_and_noise(img, 1.0, 2.0, static_cast<unsigned>(seed * 31 + pos * 2 + i));
        vi.image[i] = img;
        const auto E = ellipse_from_conic(Q);
        const int m = static_cast<int>(E->a) + 8;
        ball.ellipses[0].rect[i].rect = cv::Rect(static_cast<int>(E->centre.x()) - m, static_cast<int>(E->centre.y()) - m, 2 * m, 2 * m);
      }
      s.objects.push_back(ball);
      for (int g = 0; g < 2; ++g) {
        const Scene sc = build_scene(s, {vi}, rigs[g]);
        for (const auto& e : sc.errors) out.errors.push_back("sphere: " + e);
        if (!sc.objects.at(0).ok) continue;
        const ObjectResult& o = sc.objects[0];
        const double r = paper::kSphereRadius_m;
        double* err = fig[g]->sphere_err_pct[pos];
        err[0] = 100 * (std::get<Sphere>(o.primitives[0].geometry).radius_m - r) / r;
        if (o.sphere_radius_paper_corrected_m) err[1] = 100 * (*o.sphere_radius_paper_corrected_m - r) / r;
        // The formulas as printed, on the same fitted outlines.
        std::pair<Vec2, Vec2> ends[2];
        for (int i = 0; i < 2; ++i)
          for (const auto& t : o.features)
            if (t.image == i && t.ellipse) ends[i] = {t.ellipse->major_end_1, t.ellipse->major_end_2};
        const Sphere pr = sphere_paper_printed(rigs[g].left.P, rigs[g].right.P, ends[0].first, ends[0].second,
                                               ends[1].first, ends[1].second);
        err[2] = 100 * (pr.radius_m - r) / r;
      }
    }
  }

  // §4.2.2: the two-view example, rendered through H_L/H_R; the calibrated rig is §4.1's (DLT).
  {
    ExampleOptions eo;
    eo.seed = seed;
    const ExampleScene ex = make_example_scene(eo);
    const StereoRig* rigs[2] = {&ex.rig, &cal16[0]};
    for (int g = 0; g < 2; ++g) {
      const Scene sc = build_scene(ex.script, ex.images, *rigs[g]);
      for (const auto& e : sc.errors) out.errors.push_back("multi-view: " + e);
      if (sc.views.size() > 1 && sc.views[1].registration) {
        fig[g]->multiview_rms_mm = 1e3 * sc.views[1].registration->rms_m;
        fig[g]->multiview_max_mm = 1e3 * sc.views[1].registration->max_m;
      }
      for (const auto& c : sc.size_checks)
        if (c.ok) fig[g]->multiview_size_err_max_mm = std::max(fig[g]->multiview_size_err_max_mm, 1e3 * std::abs(c.error_m));
    }
  }

  // Table 2: part mating, both parts rendered as bright faces.
  {
    const CameraDecomposition L = decompose(paper::H_L_m()), R = decompose(paper::H_R_m());
    const Mat34 P[2] = {compose(L.K, L.R_CW, L.p_WC - 0.25 * L.optical_axis_W()),
                        compose(R.K, R.R_CW, R.p_WC - 0.25 * R.optical_axis_W())};
    const StereoRig rig = rig_of(P[0], P[1]);
    const StereoRig rigs[2] = {
        rig, calibrated_rig(rig, paper::plate_points_for_rig_m(P[0], P[1], 11, 0.010, 0.050),
                            LinearMethod::kNormalisedDlt, rng, N, out.errors, "Table 2 calibration")};
    const Vec3 w = (L.optical_axis_W() + R.optical_axis_W()).normalized();
    const Vec3 u = (Vec3::UnitX() - Vec3::UnitX().dot(w) * w).normalized();
    const Vec3 h = w.cross(u);
    const Vec3 mid = paper::optical_axes_crossing(P[0], P[1]).p_W + 0.012 * h;
    for (int k = 0; k < 3; ++k) {
      const double d = paper::kMatingDistances_m[k];
      const Vec3 c2 = mid - 0.5 * d * u, c1 = mid + 0.5 * d * u;
      auto rect = [&](const Vec3& c, double W, double H) {
        const Vec3 o = c - 0.5 * W * w - 0.5 * H * h;
        return std::vector<Vec3>{o, o + W * w, o + W * w + H * h, o + H * h};
      };
      const auto part1 = rect(c1, paper::kPart1Width_m, paper::kPart1Height_m);
      const auto part2 = rect(c2, paper::kPart2Width_m, paper::kPart2Height_m);
      OperatorScript s;
      s.views.push_back(ViewSpec{"v", {"l", "r"}});
      ObjectSpec peg{"peg", PrimitiveType::kPoints, "", "v", EdgeOptions{EdgeOperator::kSobel, 20, true}, {}, {}};
      ObjectSpec hole = peg;
      hole.name = "opening";
      for (size_t i = 0; i < 3; ++i) {
        peg.vertices.push_back(corner_vertex(std::to_string(i + 1), P, part1, i));
        hole.vertices.push_back(corner_vertex(std::to_string(i + 4), P, part2, i));
      }
      s.objects = {peg, hole};
      s.mating.push_back(MatingSpec{"insert", "peg", "opening", 0.0});
      ViewImages vi;
      for (int i = 0; i < 2; ++i) {
        cv::Mat img(480, 640, CV_8U, cv::Scalar(40));
        for (const auto* part : {&part2, &part1}) {
          std::vector<Vec2> px;
          for (const Vec3& p : *part) px.push_back(project(P[i], p));
          fill_polygon_aa(img, px, part == &part1 ? 200 : 150);
        }
        blur_and_noise(img, 0.8, 2.0, static_cast<unsigned>(seed * 57 + k * 2 + i));
        vi.image[i] = img;
      }
      for (int g = 0; g < 2; ++g) {
        const Scene sc = build_scene(s, {vi}, rigs[g]);
        for (const auto& e : sc.errors) out.errors.push_back("mating at " + std::to_string(d) + " m: " + e);
        if (sc.mating.empty() || !sc.mating[0].ok) continue;
        fig[g]->mating_err_pct[k] = 100 * std::abs(sc.mating[0].result.distance_m - d) / d;
        fig[g]->mating_go[k] = sc.mating[0].result.can_insert;
      }
    }
  }
  return out;
}

std::vector<PaperReproduction> reproduce_paper_seeds(unsigned first_seed, int n, double sigma_px, int threads) {
  std::vector<PaperReproduction> runs(static_cast<size_t>(std::max(0, n)));
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int t = std::clamp(threads > 0 ? threads : hw, 1, std::max(1, n));
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i; (i = next++) < n;) runs[static_cast<size_t>(i)] = reproduce_paper(first_seed + static_cast<unsigned>(i), sigma_px);
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  return runs;
}

FigureStats figure_stats(const std::vector<double>& v) {
  FigureStats s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  for (double x : v) {
    s.mean += x;
    s.mean_abs += std::abs(x);
  }
  s.mean /= s.n;
  s.mean_abs /= s.n;
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean);
  s.sd = s.n > 1 ? std::sqrt(s.sd / (s.n - 1)) : 0;
  return s;
}

bool PaperRow::beats_paper() const { return paper_value > 0 && calibrated.mean_abs < paper_value; }

std::vector<PaperRow> paper_table(const std::vector<PaperReproduction>& runs) {
  std::vector<PaperRow> rows;
  auto add = [&](std::string experiment, std::string quantity, std::string unit, std::string paper, double paper_value,
                 auto exact_of, auto calibrated_of) {
    std::vector<double> e, c;
    for (const PaperReproduction& r : runs) {
      e.push_back(exact_of(r));
      c.push_back(calibrated_of(r));
    }
    PaperRow row{std::move(experiment), std::move(quantity), std::move(unit), figure_stats(e), figure_stats(c),
                 std::move(paper), paper_value};
    rows.push_back(std::move(row));
  };
  const double sigma = runs.empty() ? 0.5 : runs.front().sigma_px;
  const char* fit[2] = {"normalised DLT", "h34 = 1 fit"};
  for (int m = 0; m < 2; ++m) {
    add("§4.1 stereo accuracy", fmt_quantity("mean 3-D error of 99 other points", sigma, fit[m]), "mm", "—", 0,
        [](const PaperReproduction& r) { return r.exact_mean_mm; },
        [m](const PaperReproduction& r) { return r.calib_mean_mm[m]; });
    add("§4.1 stereo accuracy", fmt_quantity("largest 3-D error of 99 other points", sigma, fit[m]), "mm",
        "< 0.6 mm (16 mm lenses)", 0.6, [](const PaperReproduction& r) { return r.exact_max_mm; },
        [m](const PaperReproduction& r) { return r.calib_max_mm[m]; });
  }
  const char* where[2] = {"≈ 0.30 m", "≈ 0.37 m"};
  const double paper_sphere[2] = {0.82, 0.74};
  const char* method[3] = {"cone tangency", "corrected Eqs. 4–6", "Eqs. 4–6 as printed (errata guard)"};
  for (int p = 0; p < 2; ++p)
    for (int k = 0; k < 3; ++k)
      add("Table 1 sphere r = 1.885 cm", std::string("radius error at ") + where[p] + " (8 mm lenses), " + method[k], "%",
          k < 2 ? (p ? "0.74 %" : "0.82 %") : "—", k < 2 ? paper_sphere[p] : 0,
          [p, k](const PaperReproduction& r) { return r.exact.sphere_err_pct[p][k]; },
          [p, k](const PaperReproduction& r) { return r.calibrated.sphere_err_pct[p][k]; });
  add("§4.2.2 multi-view", "rms of the common points after registration (Cayley)", "mm", "vertex errors < 0.6 mm", 0.6,
      [](const PaperReproduction& r) { return r.exact.multiview_rms_mm; },
      [](const PaperReproduction& r) { return r.calibrated.multiview_rms_mm; });
  add("§4.2.2 multi-view", "largest common-point residual after registration", "mm", "vertex errors < 0.6 mm", 0.6,
      [](const PaperReproduction& r) { return r.exact.multiview_max_mm; },
      [](const PaperReproduction& r) { return r.calibrated.multiview_max_mm; });
  add("§4.2.2 multi-view", "largest error of a known size (box, sphere, cylinder)", "mm", "< 0.6 mm", 0.6,
      [](const PaperReproduction& r) { return r.exact.multiview_size_err_max_mm; },
      [](const PaperReproduction& r) { return r.calibrated.multiview_size_err_max_mm; });
  const double paper_mating[3] = {0.241, 0.365, 0.39};
  for (int k = 0; k < 3; ++k) {
    char text[16];
    std::snprintf(text, sizeof text, "%.3g %%", paper_mating[k]);
    add("Table 2 part mating", "plane distance error at " + std::to_string(static_cast<int>(std::lround(1000 * paper::kMatingDistances_m[k]))) + " mm", "%",
        text, paper_mating[k], [k](const PaperReproduction& r) { return r.exact.mating_err_pct[k]; },
        [k](const PaperReproduction& r) { return r.calibrated.mating_err_pct[k]; });
    PaperRow& row = rows.back();
    row.go_exact = row.go_calibrated = 0;
    for (const PaperReproduction& r : runs) {
      row.go_exact += r.exact.mating_go[k];
      row.go_calibrated += r.calibrated.mating_go[k];
    }
  }
  return rows;
}

}  // namespace vgrasp::stereo

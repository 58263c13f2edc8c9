#include "vgrasp/experiments/paper_experiments.hpp"

#include <cmath>
#include <random>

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


}  // namespace

PaperReproduction reproduce_paper(unsigned seed) {
  PaperReproduction out;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0, out.sigma_px);

  // §4.1: calibrate from noisy plate points, measure a second noisy set.
  const auto plate = paper::calibration_plate_points_m();
  auto noisy = [&](const Mat34& P) {
    std::vector<Vec2> uv;
    for (const Vec3& p : plate) uv.push_back(project(P, p) + Vec2(N(rng), N(rng)));
    return uv;
  };
  for (int m = 0; m < 2; ++m) {
    const auto cal = calibrate_stereo_linear(plate, noisy(paper::H_L_m()), plate, noisy(paper::H_R_m()), 640, 480,
                                             m ? LinearMethod::kH34 : LinearMethod::kNormalisedDlt);
    const auto uvL = noisy(paper::H_L_m()), uvR = noisy(paper::H_R_m());
    double sum = 0, worst = 0;
    for (size_t i = 0; i < plate.size(); ++i) {
      const double e = (*triangulate(cal.rig.left.P, cal.rig.right.P, uvL[i], uvR[i]) - plate[i]).norm();
      sum += e;
      worst = std::max(worst, e);
    }
    out.calib_mean_mm[m] = 1e3 * sum / plate.size();
    out.calib_max_mm[m] = 1e3 * worst;
  }

  // Table 1: the sphere, rendered, through an operator script.
  {
    const auto [L8, R8] = paper::rig_8mm_m();
    const StereoRig rig = rig_of(L8, R8);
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
      const Scene sc = build_scene(s, {vi}, rig);
      for (const auto& e : sc.errors) out.errors.push_back("sphere: " + e);
      if (!sc.objects.at(0).ok) continue;
      const ObjectResult& o = sc.objects[0];
      const double r = paper::kSphereRadius_m;
      out.sphere_err_pct[pos][0] = 100 * (std::get<Sphere>(o.primitives[0].geometry).radius_m - r) / r;
      if (o.sphere_radius_paper_corrected_m) out.sphere_err_pct[pos][1] = 100 * (*o.sphere_radius_paper_corrected_m - r) / r;
      // The formulas as printed, on the same fitted outlines.
      std::pair<Vec2, Vec2> ends[2];
      for (int i = 0; i < 2; ++i)
        for (const auto& t : o.features)
          if (t.image == i && t.ellipse) ends[i] = {t.ellipse->major_end_1, t.ellipse->major_end_2};
      const Sphere pr = sphere_paper_printed(L8, R8, ends[0].first, ends[0].second, ends[1].first, ends[1].second);
      out.sphere_err_pct[pos][2] = 100 * (pr.radius_m - r) / r;
    }
  }

  // §4.2.2: the two-view example.
  {
    ExampleOptions eo;
    eo.seed = seed;
    const ExampleScene ex = make_example_scene(eo);
    const Scene sc = build_scene(ex.script, ex.images, ex.rig);
    for (const auto& e : sc.errors) out.errors.push_back("multi-view: " + e);
    if (sc.views.size() > 1 && sc.views[1].registration) {
      out.multiview_rms_mm = 1e3 * sc.views[1].registration->rms_m;
      out.multiview_max_mm = 1e3 * sc.views[1].registration->max_m;
    }
    for (const auto& c : sc.size_checks)
      if (c.ok) out.multiview_size_err_max_mm = std::max(out.multiview_size_err_max_mm, 1e3 * std::abs(c.error_m));
  }

  // Table 2: part mating, both parts rendered as bright faces.
  {
    const CameraDecomposition L = decompose(paper::H_L_m()), R = decompose(paper::H_R_m());
    const Mat34 P[2] = {compose(L.K, L.R_CW, L.p_WC - 0.25 * L.optical_axis_W()),
                        compose(R.K, R.R_CW, R.p_WC - 0.25 * R.optical_axis_W())};
    const StereoRig rig = rig_of(P[0], P[1]);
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
      const Scene sc = build_scene(s, {vi}, rig);
      for (const auto& e : sc.errors) out.errors.push_back("mating at " + std::to_string(d) + " m: " + e);
      if (sc.mating.empty() || !sc.mating[0].ok) continue;
      out.mating_err_pct[k] = 100 * std::abs(sc.mating[0].result.distance_m - d) / d;
      out.mating_go[k] = sc.mating[0].result.can_insert;
    }
  }
  return out;
}

}  // namespace vgrasp::stereo

#include "vgrasp/vision/wild_scenes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <Eigen/Geometry>

#include "vgrasp/vision/marker_types.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::vision {
namespace {

constexpr double kD2R = M_PI / 180;

// Uniform numbers from the raw engine (the standard distributions differ between
// libraries; a scene must be the same everywhere).
struct Rng {
  std::mt19937_64 e;
  double u() { return static_cast<double>(e() >> 11) * 0x1.0p-53; }
  double u(double lo, double hi) { return lo + (hi - lo) * u(); }
  int i(int lo, int hi) { return lo + static_cast<int>(e() % static_cast<std::uint64_t>(hi - lo + 1)); }
  bool chance(double p) { return u() < p; }
  Vec3 jitter(const Vec3& c, double amount) {
    return Vec3(std::clamp(c.x() + u(-amount, amount), 0.0, 255.0), std::clamp(c.y() + u(-amount, amount), 0.0, 255.0),
                std::clamp(c.z() + u(-amount, amount), 0.0, 255.0));
  }
};

SceneQuad quad(const Vec3& p0, const Vec3& ea, const Vec3& eb, const Vec3& bgr) { return scene_quad(p0, ea, eb, bgr); }

// Wood: light and dark tones of one species, grain along the texture's columns. Most
// are red-brown, i.e. inside the default red HSV range (hue ≤ 10, saturation ≥ 120).
void make_wood(Rng& rng, SceneQuad& q) {
  struct Tone {
    Vec3 light, dark;
  };
  static const Tone tones[] = {
      {{50, 70, 140}, {25, 35, 80}},    // mahogany
      {{45, 60, 150}, {20, 28, 90}},    // cherry
      {{40, 55, 105}, {20, 28, 60}},    // dark walnut, red cast
      {{60, 90, 150}, {35, 55, 105}},   // teak
      {{90, 140, 190}, {60, 100, 150}}, // oak (not red)
  };
  const Tone& t = tones[rng.i(0, 4)];
  q.bgr = rng.jitter(t.light, 10);
  q.dark_bgr = rng.jitter(t.dark, 8);
  const int cols = 256, rows = 64;
  q.texture.create(rows, cols, CV_8UC1);
  const double f1 = rng.u(0.05, 0.2), f2 = rng.u(0.3, 0.7), ph = rng.u(0, 6.28);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double w = 0.5 + 0.3 * std::sin(f1 * c + 2.0 * std::sin(0.05 * r + ph)) + 0.2 * std::sin(f2 * c + 0.3 * r);
      q.texture.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::clamp(w, 0.0, 1.0) * 255);
    }
}

// A disc of colour `bgr` on a square of `background`.
void make_disc(SceneQuad& q, const Vec3& bgr, const Vec3& background) {
  q.bgr = bgr;
  q.dark_bgr = background;
  const int n = 64;
  q.texture.create(n, n, CV_8UC1);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double x = (c + 0.5) / n - 0.5, y = (r + 0.5) / n - 0.5;
      q.texture.at<std::uint8_t>(r, c) = x * x + y * y < 0.2 ? 255 : 0;
    }
}

int corners_inside(const CameraIntrinsics& cam, const Pose& X_CO, double side, double margin, double* min_side) {
  const auto c = marker_corners_O(side);
  int inside = 0;
  std::array<Vec2, 4> px;
  for (int k = 0; k < 4; ++k) {
    const Vec3 p = X_CO * c[k];
    px[k] = p.z() > 0 ? project_point_px(cam, p) : Vec2(-1e9, -1e9);
    if (px[k].x() >= margin && px[k].y() >= margin && px[k].x() <= cam.width - 1 - margin &&
        px[k].y() <= cam.height - 1 - margin)
      ++inside;
  }
  if (min_side) {
    *min_side = 1e9;
    for (int k = 0; k < 4; ++k) *min_side = std::min(*min_side, (px[(k + 1) % 4] - px[k]).norm());
  }
  return inside;
}

}  // namespace

const char* to_string(WildKind kind) {
  switch (kind) {
    case WildKind::kVisible: return "visible";
    case WildKind::kPartlyOutside: return "partly_outside";
    case WildKind::kHalfOccluded: return "half_occluded";
    case WildKind::kAbsent: return "absent";
  }
  return "?";
}

std::string WildScene::describe() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "seed %llu %s: side %.0f cm, %.2f m, tilt %.0f deg, cast (%.2f %.2f %.2f) x%.2f, noise %.1f, blur %.1f, "
                "motion %.1f px, %d wooden, %d decoys",
                static_cast<unsigned long long>(seed), to_string(kind), scene.marker_side_m * 100, distance_m, tilt_deg,
                render.white_balance_bgr.x(), render.white_balance_bgr.y(), render.white_balance_bgr.z(),
                render.exposure_gain, render.noise_sigma, render.blur_sigma_px, render.motion_blur_px, wooden_surfaces,
                decoys);
  return buf;
}

WildScene sample_wild_scene(std::uint64_t seed, WildKind kind, const CameraIntrinsics& cam) {
  const std::string err = cam.validate();
  if (!err.empty()) throw std::invalid_argument("sample_wild_scene: invalid camera: " + err);
  Rng rng{std::mt19937_64(seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(kind) * 0x632BE59BD9B4E5ULL + 17)};
  WildScene w;
  w.seed = seed;
  w.kind = kind;
  MarkerScene& sc = w.scene;
  sc.environment = false;  // the room below replaces the renderer's table, floor and wall
  sc.clutter = false;
  sc.red_clutter = false;
  const double side = rng.chance(0.5) ? 0.10 : 0.05;
  sc.marker_side_m = side;
  sc.marker_bgr = Vec3(rng.u(25, 60), rng.u(20, 55), rng.u(150, 225));
  static const Vec3 boxes[] = {{225, 225, 222}, {190, 190, 190}, {95, 145, 185}, {210, 190, 160}, {235, 235, 235}};
  const Vec3 box_bgr = boxes[rng.i(0, 4)];
  const double bw = std::max(0.2, side * 2 + rng.u(0.02, 0.15)), bh = std::max(0.2, side * 2 + rng.u(0.02, 0.15));
  sc.box_size_m = Vec3(bw, bh, rng.u(0.15, 0.35));
  if (kind == WildKind::kAbsent) sc.marker_bgr = box_bgr;  // a bare face
  // The renderer draws the box in white; a coloured box is a face between it and the marker.
  sc.extra_quads_O.push_back(quad(Vec3(-bw / 2, -bh / 2, -5e-5), Vec3(bw, 0, 0), Vec3(0, bh, 0), box_bgr));
  std::vector<SceneQuad>& q = sc.extra_quads_O;

  // The room, in O: table top at the box's bottom, floor, back wall, wooden furniture.
  const double y0 = -bh / 2, table_h = rng.u(0.65, 0.8), floor_y = y0 - table_h;
  const double wall_z = -rng.u(0.9, 2.5), table_front = rng.u(0.03, 0.4);
  SceneQuad table = quad(Vec3(-rng.u(0.5, 1.0), y0, -rng.u(0.5, 0.9)), Vec3::Zero(), Vec3::Zero(), {200, 200, 200});
  table.ea = Vec3(0, 0, table_front - table.p0.z());
  table.eb = Vec3(rng.u(1.0, 2.0), 0, 0);
  table.one_sided = true;
  if (rng.chance(0.7)) make_wood(rng, table), ++w.wooden_surfaces;
  else table.bgr = rng.chance(0.5) ? Vec3(235, 235, 235) : Vec3(70, 70, 75);
  q.push_back(table);
  // The table's front edge band (its thickness), facing the viewer.
  SceneQuad edge = quad(Vec3(table.p0.x(), y0 - 0.04, table_front), table.eb, Vec3(0, 0.04, 0), table.bgr * 0.8);
  edge.dark_bgr = table.dark_bgr * 0.8;
  edge.texture = table.texture;
  q.push_back(edge);
  SceneQuad floor = quad(Vec3(-6, floor_y, wall_z), Vec3(0, 0, 8), Vec3(12, 0, 0), {105, 108, 115});
  floor.one_sided = true;
  if (rng.chance(0.6)) make_wood(rng, floor), ++w.wooden_surfaces;
  q.push_back(floor);
  static const Vec3 walls[] = {{235, 238, 240}, {180, 205, 225}, {215, 200, 175}, {200, 200, 235}, {150, 160, 165}};
  q.push_back(quad(Vec3(-6, floor_y, wall_z), Vec3(12, 0, 0), Vec3(0, 4, 0), walls[rng.i(0, 4)]));
  const int panels = rng.i(1, 3);
  for (int k = 0; k < panels; ++k) {
    const double pw = rng.u(0.3, 1.2), ph = rng.u(0.4, 1.6), x = rng.u(-1.8, 1.8) - pw / 2;
    const double z = rng.u(wall_z + 0.01, std::min(-0.35, wall_z + 0.8));
    SceneQuad p = quad(Vec3(x, floor_y, z), Vec3(pw, 0, 0), Vec3(0, ph, 0), Vec3::Zero());
    make_wood(rng, p);
    q.push_back(p);
    ++w.wooden_surfaces;
  }
  // Decoys: smaller than the marker, some of its very red, some square.
  static const Vec3 decoy_colours[] = {{40, 35, 190}, {30, 120, 240}, {180, 140, 250}, {200, 50, 200},
                                       {30, 30, 140}, {20, 70, 220},  {90, 60, 230}};
  w.decoys = rng.i(2, 7);
  for (int k = 0; k < w.decoys; ++k) {
    const Vec3 c = rng.jitter(decoy_colours[rng.i(0, 6)], 12);
    const double a = side * rng.u(0.3, 0.9), b = a * rng.u(0.3, 0.75);  // not square: a square is a marker
    const int where = rng.i(0, 2);
    if (where == 0) {  // a small box on the table, behind the face plane, beside the box
      const double x = (rng.chance(0.5) ? -1 : 1) * rng.u(bw / 2 + 0.02, 0.6), z = -rng.u(0.03, 0.6);
      q.push_back(quad(Vec3(x, y0, z), Vec3(a, 0, 0), Vec3(0, b, 0), c));
      q.push_back(quad(Vec3(x, y0 + b, z), Vec3(a, 0, 0), Vec3(0, 0, -a), c * 0.9));
    } else if (where == 1) {  // on the wall or a panel: a sticker or a disc on paper
      const double x = rng.u(-1.5, 1.5), y = floor_y + rng.u(0.5, 1.8);
      SceneQuad s = quad(Vec3(x, y, wall_z + 0.005), Vec3(a, 0, 0), Vec3(0, b, 0), c);
      if (rng.chance(0.4)) make_disc(s, c, {230, 230, 230});
      q.push_back(s);
    } else {  // lying on the table in front of the box
      const double x = rng.u(-0.5, 0.5), z = rng.u(0.01, std::max(0.011, table_front - a));
      SceneQuad s = quad(Vec3(x, y0 + 0.001, z + a), Vec3(0, 0, -a), Vec3(b, 0, 0), c);
      s.one_sided = true;
      q.push_back(s);
    }
  }

  // The view.
  const double d_max = side > 0.07 ? 3.0 : 2.0;  // a 5 cm square at 3 m is 10 px wide
  for (int attempt = 0; attempt < 200; ++attempt) {
    const double dist = rng.u(0.4, d_max), tilt = 60 * std::sqrt(rng.u()), az = rng.u(0, 360), roll = rng.u(-180, 180);
    double u, v;
    if (kind == WildKind::kPartlyOutside) {
      const int border = rng.i(0, 3);
      const double off = rng.u(-0.4, 0.4) * cam.fx * side / dist;
      u = border == 0 ? off : border == 1 ? cam.width - 1 + off : rng.u(0, cam.width - 1);
      v = border == 2 ? off : border == 3 ? cam.height - 1 + off : rng.u(0, cam.height - 1);
    } else {
      u = rng.u(0, cam.width - 1);
      v = rng.u(0, cam.height - 1);
    }
    const Pose X = marker_view_pose(cam, dist, tilt, az, roll, u, v);
    double min_side = 0;
    const int inside = corners_inside(cam, X, side, 4, &min_side);
    const int inside0 = corners_inside(cam, X, side, 0, nullptr);
    const bool ok = kind == WildKind::kPartlyOutside ? (inside0 >= 1 && inside0 <= 3) : inside == 4;
    // A camera above the table top (else the table's edge can hide the marker) and in the
    // room (in front of the wall).
    const Vec3 cam_O = X.inverse().translation();
    if (!ok || !(min_side > 3) || cam_O.y() < y0 + 0.05 || cam_O.z() < wall_z + 0.2) continue;
    sc.X_CO = X;
    w.distance_m = X.translation().norm();
    w.tilt_deg = tilt;
    break;
  }
  if (kind == WildKind::kHalfOccluded) {
    static const Vec3 occluders[] = {{140, 170, 220}, {120, 120, 120}, {160, 90, 40}, {30, 30, 30}, {90, 60, 50}, {60, 140, 60}};
    const double f = rng.u(0.35, 0.65), m = side * 0.6, z = rng.u(0.002, 0.01);
    const int from = rng.i(0, 3);  // the side it comes from
    const Vec3 c = occluders[rng.i(0, 5)];
    const double h = side / 2;
    SceneQuad o;
    if (from == 0) o = quad(Vec3(-h - m, -h - m, z), Vec3(f * side + m, 0, 0), Vec3(0, side + 2 * m, 0), c);       // from the left
    else if (from == 1) o = quad(Vec3(h - f * side, -h - m, z), Vec3(f * side + m, 0, 0), Vec3(0, side + 2 * m, 0), c);  // right
    else if (from == 2) o = quad(Vec3(-h - m, -h - m, z), Vec3(side + 2 * m, 0, 0), Vec3(0, f * side + m, 0), c);  // below
    else o = quad(Vec3(-h - m, h - f * side, z), Vec3(side + 2 * m, 0, 0), Vec3(0, f * side + m, 0), c);           // above
    q.push_back(o);
    w.occluded_fraction = f;
  }

  RenderOptions& r = w.render;
  const int cast = rng.i(0, 4);
  static const Vec3 casts[] = {{1, 1, 1}, {0.75, 0.95, 1.2}, {1.25, 1.0, 0.8}, {0.9, 1.15, 0.9}, {1.1, 0.85, 1.1}};
  r.white_balance_bgr = Vec3(casts[cast].x() * rng.u(0.93, 1.07), casts[cast].y() * rng.u(0.93, 1.07),
                             casts[cast].z() * rng.u(0.93, 1.07));
  r.exposure_gain = rng.u(0.55, 1.35);
  r.noise_sigma = rng.u(0, 8);
  r.blur_sigma_px = rng.chance(0.5) ? rng.u(0.3, 1.2) : 0.0;
  if (rng.chance(0.3)) {
    r.motion_blur_px = rng.u(1, 6);
    r.motion_blur_angle_deg = rng.u(0, 180);
  }
  r.seed = seed * 7 + 3;
  return w;
}

WildRender render_wild_scene(const CameraIntrinsics& cam, const WildScene& scene, RenderWorkspace& ws) {
  WildRender out;
  out.truth = render_marker_scene(cam, scene.scene, scene.render, ws);
  out.image = out.truth.image;
  corners_inside(cam, scene.scene.X_CO, scene.scene.marker_side_m, 0, &out.min_side_px);
  out.click_px = out.truth.centre_px;
  return out;
}

Pose truth_in_detection_labels(const std::array<Vec2, 4>& truth_corners_px, const Pose& truth_X_CO,
                               const std::array<Vec2, 4>& corners_px, double* corner_px) {
  int best_s = 0;
  double best = 1e300;
  for (int s = 0; s < 4; ++s) {
    double e = 0;
    for (int k = 0; k < 4; ++k) e += (corners_px[k] - truth_corners_px[(k + s) % 4]).norm();
    if (e < best) best = e, best_s = s;
  }
  if (corner_px) *corner_px = best / 4;
  // Labels shifted by s: the marker frame turned about z by -s·90°.
  Pose X_gt = truth_X_CO;
  X_gt.linear() = truth_X_CO.linear() * Eigen::AngleAxisd(-best_s * M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  return X_gt;
}

TruthError compare_to_truth(const std::array<Vec2, 4>& truth_corners_px, const Pose& truth_X_CO,
                            const std::array<Vec2, 4>& corners_px, const Pose& X_CO) {
  TruthError e;
  const Pose X_gt = truth_in_detection_labels(truth_corners_px, truth_X_CO, corners_px, &e.corner_px);
  e.translation_m = (X_CO.translation() - X_gt.translation()).norm();
  e.translation_frac = e.translation_m / std::max(1e-9, X_gt.translation().norm());
  e.rotation_deg = rotation_angle_between(X_CO, X_gt) / kD2R;
  return e;
}

}  // namespace vgrasp::vision

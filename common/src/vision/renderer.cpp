#include "vgrasp/vision/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/marker_types.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::vision {
namespace {

// A quad's ray test in single precision, laid out for SIMD: a ray r = (x, y, 1) meets the
// plane at t = np0 / (n · r), at coordinates a = t (ea_s · r) - ca, b = t (eb_s · r) - cb.
// Single precision is ample: t is a depth (relative error ~1e-7, i.e. < 1 µm at 2.5 m;
// coplanar layers such as the marker on its face are 0.1 mm apart), a and b place a hit
// to ~1e-5 px.
struct QuadF {
  float nx, ny, nz, np0, ax, ay, az, ca, bx, by, bz, cb;
};

struct Quad {
  Vec3 p0, ea, eb, n;
  double n_p0 = 0;
  QuadF f{};  ///< the ray test (built from the above)
  cv::Vec3f bright, dark;
  const cv::Mat* texture = nullptr;
  int checker_a = 0, checker_b = 0;
  int id = 0;
  bool one_sided = false;
  int u0 = 0, u1 = 0, v0 = 0, v1 = 0;  // pixel-corner-grid bbox (inclusive)
};

struct Hit {
  int id;  // -1 = background
  cv::Vec3f colour;
};

cv::Vec3f to_vec3f(const Vec3& v, double s) {
  return {static_cast<float>(v.x() * s), static_cast<float>(v.y() * s), static_cast<float>(v.z() * s)};
}

bool same_camera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx &&
         a.cy == b.cy && a.skew == b.skew && a.distortion == b.distortion;
}

void prepare_rays(const CameraIntrinsics& cam, RenderWorkspace& ws) {
  if (ws.ready && same_camera(ws.cam, cam)) return;
  const std::string err = cam.validate();
  if (!err.empty()) throw std::invalid_argument("render: invalid camera: " + err);
  const int gw = cam.width + 1, gh = cam.height + 1;
  ws.ray_x.resize(static_cast<size_t>(gw) * gh);
  ws.ray_y.resize(ws.ray_x.size());
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) {
      const size_t g = static_cast<size_t>(j) * gw + i;
      const Vec2 ray = undistort_pixel(cam, Vec2(i - 0.5, j - 0.5));  // undistorted in double, kept in float
      ws.ray_x[g] = static_cast<float>(ray.x());
      ws.ray_y[g] = static_cast<float>(ray.y());
    }
  ws.cam = cam;
  ws.ready = true;
}

// Surface id and colour of quad q at its coordinates (a, b).
inline Hit shade(const Quad& q, double a, double b) {
  if (q.texture) {
    const int cols = q.texture->cols, rows = q.texture->rows;
    const int ia = std::min(cols - 1, static_cast<int>(a * cols));
    const int ib = std::min(rows - 1, static_cast<int>(b * rows));
    const float v = q.texture->at<std::uint8_t>(ib, ia) / 255.0f;
    return {q.id * 65536 + 1 + ib * cols + ia, q.dark + (q.bright - q.dark) * v};
  }
  if (q.checker_a > 0 && q.checker_b > 0) {
    const int ia = std::min(q.checker_a - 1, static_cast<int>(a * q.checker_a));
    const int ib = std::min(q.checker_b - 1, static_cast<int>(b * q.checker_b));
    const bool dark = ((ia + ib) % 2) == 0;
    return {q.id * 65536 + (dark ? 1 : 2), dark ? q.dark : q.bright};
  }
  return {q.id * 65536, q.bright};
}

// Nearest hit of quad k along n rays (x[i], y[i]) against the best so far (t, q, a, b).
// Branch-free; 4 rays per SIMD step, then the rest one by one with the same arithmetic.
void nearest_hits(const QuadF& q, int k, const float* x, const float* y, int n, float* best_t, int* best_q,
                  float* best_a, float* best_b) {
  int i = 0;
#if CV_SIMD128
  const cv::v_float32x4 nx = cv::v_setall_f32(q.nx), ny = cv::v_setall_f32(q.ny), nz = cv::v_setall_f32(q.nz),
                        np0 = cv::v_setall_f32(q.np0), ax = cv::v_setall_f32(q.ax), ay = cv::v_setall_f32(q.ay),
                        az = cv::v_setall_f32(q.az), ca = cv::v_setall_f32(q.ca), bx = cv::v_setall_f32(q.bx),
                        by = cv::v_setall_f32(q.by), bz = cv::v_setall_f32(q.bz), cb = cv::v_setall_f32(q.cb);
  const cv::v_float32x4 zero = cv::v_setzero_f32(), one = cv::v_setall_f32(1.0f), tmin = cv::v_setall_f32(1e-6f);
  const cv::v_int32x4 kk = cv::v_setall_s32(k);
  for (; i + 4 <= n; i += 4) {
    const cv::v_float32x4 rx = cv::v_load(x + i), ry = cv::v_load(y + i);
    const cv::v_float32x4 t = np0 / (nx * rx + ny * ry + nz);
    const cv::v_float32x4 a = t * (ax * rx + ay * ry + az) - ca;
    const cv::v_float32x4 b = t * (bx * rx + by * ry + bz) - cb;
    const cv::v_float32x4 bt = cv::v_load(best_t + i);
    const cv::v_float32x4 hit = (t > tmin) & (t < bt) & (a >= zero) & (a <= one) & (b >= zero) & (b <= one);
    cv::v_store(best_t + i, cv::v_select(hit, t, bt));
    cv::v_store(best_a + i, cv::v_select(hit, a, cv::v_load(best_a + i)));
    cv::v_store(best_b + i, cv::v_select(hit, b, cv::v_load(best_b + i)));
    cv::v_store(best_q + i, cv::v_select(cv::v_reinterpret_as_s32(hit), kk, cv::v_load(best_q + i)));
  }
#endif
  for (; i < n; ++i) {
    const float rx = x[i], ry = y[i];
    const float t = q.np0 / (q.nx * rx + q.ny * ry + q.nz);  // ±inf or NaN when parallel: no hit below
    const float a = t * (q.ax * rx + q.ay * ry + q.az) - q.ca;
    const float b = t * (q.bx * rx + q.by * ry + q.bz) - q.cb;
    if (t > 1e-6f && t < best_t[i] && a >= 0.0f && a <= 1.0f && b >= 0.0f && b <= 1.0f) {
      best_t[i] = t;
      best_q[i] = k;
      best_a[i] = a;
      best_b[i] = b;
    }
  }
}

void compute_bbox(const CameraIntrinsics& cam, Quad& q) {
  const int W = cam.width, H = cam.height;
  if (q.one_sided && q.n_p0 >= 0) {  // camera behind a one-sided quad: invisible
    q.u0 = q.v0 = 0;
    q.u1 = q.v1 = -1;
    return;
  }
  q.u0 = 0;
  q.v0 = 0;
  q.u1 = W;
  q.v1 = H;
  double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30, rmax = 0;
  const Vec3 c[4] = {q.p0, q.p0 + q.ea, q.p0 + q.ea + q.eb, q.p0 + q.eb};
  constexpr int kSteps = 24;
  for (int e = 0; e < 4; ++e) {
    for (int s = 0; s < kSteps; ++s) {
      const Vec3 p = c[e] + (c[(e + 1) % 4] - c[e]) * (static_cast<double>(s) / kSteps);
      if (p.z() < 1e-3) return;  // crosses behind the camera: no culling
      const Vec2 xn(p.x() / p.z(), p.y() / p.z());
      rmax = std::max(rmax, xn.norm());
      const Vec2 uv = normalized_to_pixel(cam, xn);
      umin = std::min(umin, uv.x());
      umax = std::max(umax, uv.x());
      vmin = std::min(vmin, uv.y());
      vmax = std::max(vmax, uv.y());
    }
  }
  if (rmax > 3.0 || !distortion_monotonic_up_to(cam, rmax * 1.05)) return;
  // Pixel-corner grid index g covers position g - 0.5; margin for edge curvature between samples.
  const double m = 3.0 + 0.02 * std::max(umax - umin, vmax - vmin);
  q.u0 = std::clamp(static_cast<int>(std::floor(umin - m + 0.5)), 0, W);
  q.u1 = std::clamp(static_cast<int>(std::ceil(umax + m + 0.5)), -1, W);
  q.v0 = std::clamp(static_cast<int>(std::floor(vmin - m + 0.5)), 0, H);
  q.v1 = std::clamp(static_cast<int>(std::ceil(vmax + m + 0.5)), -1, H);
  if (umax < -m - 1 || vmax < -m - 1 || umin > W + m || vmin > H + m) {
    q.u1 = -1;  // entirely outside
    q.v1 = -1;
  }
}

Quad make_quad(const SceneQuad& s, const Pose& X_CS, const Vec3& light_S, int id) {
  Quad q;
  q.p0 = X_CS * s.p0;
  q.ea = X_CS.linear() * s.ea;
  q.eb = X_CS.linear() * s.eb;
  q.n = q.ea.cross(q.eb).normalized();
  q.n_p0 = q.n.dot(q.p0);
  {
    const Vec3 ea_s = q.ea * (1.0 / q.ea.squaredNorm()), eb_s = q.eb * (1.0 / q.eb.squaredNorm());
    auto f = [](double v) { return static_cast<float>(v); };
    q.f = {f(q.n.x()),  f(q.n.y()),  f(q.n.z()),  f(q.n_p0),        f(ea_s.x()), f(ea_s.y()),
           f(ea_s.z()), f(q.p0.dot(ea_s)), f(eb_s.x()), f(eb_s.y()), f(eb_s.z()), f(q.p0.dot(eb_s))};
  }
  double shade = 1.0;
  if (s.shaded) {
    const Vec3 n_S = s.ea.cross(s.eb).normalized();
    shade = 0.6 + 0.4 * std::abs(n_S.dot(light_S));
  }
  q.bright = to_vec3f(s.bgr, shade);
  q.dark = to_vec3f(s.dark_bgr, shade);
  if (!s.texture.empty()) {
    if (s.texture.type() != CV_8UC1)
      throw std::invalid_argument("render: SceneQuad.texture must be CV_8UC1, got type " + std::to_string(s.texture.type()));
    q.texture = &s.texture;
  }
  q.one_sided = s.one_sided;
  q.checker_a = s.checker_a;
  q.checker_b = s.checker_b;
  q.id = id;
  return q;
}

cv::Mat render_quads(const CameraIntrinsics& cam, std::vector<Quad>& quads, const cv::Vec3f& bg_bgr,
                     const RenderOptions& opt, RenderWorkspace& ws) {
  if (opt.supersample < 1 || opt.supersample > 16)
    throw std::invalid_argument("render: supersample must be 1..16, got " + std::to_string(opt.supersample));
  if (!(opt.noise_sigma >= 0) || !(opt.blur_sigma_px >= 0) || !(opt.exposure_gain >= 0) || !(opt.motion_blur_px >= 0) ||
      opt.motion_blur_px > 64)
    throw std::invalid_argument("render: noise_sigma, blur_sigma_px, exposure_gain must be >= 0 and motion_blur_px in "
                                "[0, 64], got " + std::to_string(opt.noise_sigma) + ", " + std::to_string(opt.blur_sigma_px) +
                                ", " + std::to_string(opt.exposure_gain) + ", " + std::to_string(opt.motion_blur_px));
  prepare_rays(cam, ws);
  const int W = cam.width, H = cam.height, gw = W + 1;
  // Exposure and white balance scale every colour (before blur and noise, which are linear).
  const cv::Vec3f gain(static_cast<float>(opt.exposure_gain * opt.white_balance_bgr.x()),
                       static_cast<float>(opt.exposure_gain * opt.white_balance_bgr.y()),
                       static_cast<float>(opt.exposure_gain * opt.white_balance_bgr.z()));
  for (auto& q : quads) {
    q.bright = q.bright.mul(gain);
    q.dark = q.dark.mul(gain);
  }
  const cv::Vec3f bg = bg_bgr.mul(gain);
  for (auto& q : quads) compute_bbox(cam, q);

  // Pass 1 (quad-major within each grid row, like a rasteriser): nearest hit per
  // pixel-corner ray within each quad's bbox. Rows are independent (parallel, and the
  // result does not depend on the split).
  const size_t ng = ws.ray_x.size();
  ws.best_t.resize(ng);
  ws.best_q.resize(ng);
  ws.best_a.resize(ng);
  ws.best_b.resize(ng);
  cv::parallel_for_(cv::Range(0, H + 1), [&](const cv::Range& rows) {
    for (int j = rows.start; j < rows.end; ++j) {
      const size_t row = static_cast<size_t>(j) * gw;
      std::fill_n(&ws.best_t[row], gw, 1e30f);
      std::fill_n(&ws.best_q[row], gw, -1);
      for (size_t k = 0; k < quads.size(); ++k) {
        const Quad& q = quads[k];
        if (j < q.v0 || j > q.v1 || q.u1 < q.u0) continue;
        const size_t g = static_cast<size_t>(j) * gw + q.u0;
        nearest_hits(q.f, static_cast<int>(k), &ws.ray_x[g], &ws.ray_y[g], q.u1 - q.u0 + 1, &ws.best_t[g],
                     &ws.best_q[g], &ws.best_a[g], &ws.best_b[g]);
      }
    }
  });
  // Untextured quads have one id and colour: looked up, not shaded, per corner ray (empty
  // for textured and checkered quads, which are shaded at each hit).
  std::vector<std::optional<Hit>> plain(quads.size());
  for (size_t k = 0; k < quads.size(); ++k)
    if (!quads[k].texture && !(quads[k].checker_a > 0 && quads[k].checker_b > 0)) plain[k] = shade(quads[k], 0.0, 0.0);
  ws.accum.create(H, W, CV_32FC3);
  // N² samples on a rank-1 lattice: every sample has a distinct x and a distinct y offset,
  // so even axis-aligned edges are quantised to 1/N² of a pixel (not 1/N).
  const int ns = opt.supersample * opt.supersample;
  const double inv_ns = 1.0 / ns;
  int lattice = std::max(1, static_cast<int>(std::lround(0.618034 * ns)));
  while (std::gcd(lattice, ns) != 1) ++lattice;
  std::vector<float> lattice_x(static_cast<size_t>(ns)), lattice_y(static_cast<size_t>(ns));
  for (int k = 0; k < ns; ++k) {
    lattice_x[static_cast<size_t>(k)] = static_cast<float>((k + 0.5) * inv_ns);
    lattice_y[static_cast<size_t>(k)] = static_cast<float>((((k * lattice) % ns) + 0.5) * inv_ns);
  }
  // Pass 2, row by row: the surface id and colour of each corner ray from the winner's
  // (a, b); a pixel whose four corners see one surface (or texel) takes its colour, the
  // others are sampled.
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    std::vector<int> active;
    active.reserve(quads.size());
    std::vector<float> sx(static_cast<size_t>(ns)), sy(sx), st(sx), sa(sx), sb(sx);
    std::vector<int> sq(static_cast<size_t>(ns));
    std::vector<int> ids_top(static_cast<size_t>(gw)), ids_bottom(ids_top);
    std::vector<cv::Vec3f> colours_top(static_cast<size_t>(gw)), colours_bottom(colours_top);
    auto corner_row = [&](int j, std::vector<int>& ids, std::vector<cv::Vec3f>& colours) {
      for (int i = 0; i < gw; ++i) {
        const size_t g = static_cast<size_t>(j) * gw + i;
        const int k = ws.best_q[g];
        const Hit h = k < 0                                ? Hit{-1, bg}
                      : plain[static_cast<size_t>(k)].has_value() ? *plain[static_cast<size_t>(k)]
                                                                 : shade(quads[static_cast<size_t>(k)], ws.best_a[g], ws.best_b[g]);
        ids[static_cast<size_t>(i)] = h.id;
        colours[static_cast<size_t>(i)] = h.colour;
      }
    };
    corner_row(rows.start, ids_top, colours_top);
    for (int y = rows.start; y < rows.end; ++y) {
      corner_row(y + 1, ids_bottom, colours_bottom);
      auto* out = ws.accum.ptr<cv::Vec3f>(y);
      for (int x = 0; x < W; ++x) {
        const size_t g00 = static_cast<size_t>(y) * gw + x, g10 = g00 + 1, g01 = g00 + gw, g11 = g01 + 1;
        const size_t xi = static_cast<size_t>(x);
        const int id = ids_top[xi];
        if (ids_top[xi + 1] == id && ids_bottom[xi] == id && ids_bottom[xi + 1] == id) {
          out[x] = colours_top[xi];
          continue;
        }
        // Edge pixel: area sampling, rays interpolated bilinearly across the pixel.
        active.clear();
        for (size_t k = 0; k < quads.size(); ++k) {
          const Quad& q = quads[k];
          if (q.u1 >= q.u0 && x >= q.u0 - 1 && x <= q.u1 + 1 && y >= q.v0 - 1 && y <= q.v1 + 1)
            active.push_back(static_cast<int>(k));
        }
        const float x00 = ws.ray_x[g00], y00 = ws.ray_y[g00], x10 = ws.ray_x[g10], y10 = ws.ray_y[g10];
        const float x01 = ws.ray_x[g01], y01 = ws.ray_y[g01], x11 = ws.ray_x[g11], y11 = ws.ray_y[g11];
        for (int k = 0; k < ns; ++k) {
          const float fx = lattice_x[static_cast<size_t>(k)], fy = lattice_y[static_cast<size_t>(k)];
          const float lx = x00 + (x01 - x00) * fy, ly = y00 + (y01 - y00) * fy;
          const float rx = x10 + (x11 - x10) * fy, ry = y10 + (y11 - y10) * fy;
          sx[static_cast<size_t>(k)] = lx + (rx - lx) * fx;
          sy[static_cast<size_t>(k)] = ly + (ry - ly) * fx;
        }
        std::fill(st.begin(), st.end(), 1e30f);
        std::fill(sq.begin(), sq.end(), -1);
        for (const int k : active)
          nearest_hits(quads[static_cast<size_t>(k)].f, k, sx.data(), sy.data(), ns, st.data(), sq.data(), sa.data(), sb.data());
        cv::Vec3f sum(0, 0, 0);
        for (int k = 0; k < ns; ++k) {
          const int qk = sq[static_cast<size_t>(k)];
          sum += qk >= 0 ? shade(quads[static_cast<size_t>(qk)], sa[static_cast<size_t>(k)], sb[static_cast<size_t>(k)]).colour : bg;
        }
        out[x] = sum * static_cast<float>(inv_ns);
      }
      ids_top.swap(ids_bottom);
      colours_top.swap(colours_bottom);
    }
  });

  if (opt.blur_sigma_px > 0) cv::GaussianBlur(ws.accum, ws.accum, cv::Size(0, 0), opt.blur_sigma_px);
  if (opt.motion_blur_px > 0) {
    // Linear motion blur: a box kernel of that length (pixels) along the motion direction.
    const int n = 2 * static_cast<int>(std::ceil(opt.motion_blur_px / 2)) + 1;
    cv::Mat k = cv::Mat::zeros(n, n, CV_32F);
    const double a = opt.motion_blur_angle_deg * M_PI / 180, c = (n - 1) / 2.0;
    const int samples = 8 * n;
    for (int i = 0; i < samples; ++i) {
      const double t = (static_cast<double>(i) / (samples - 1) - 0.5) * opt.motion_blur_px;
      const int x = static_cast<int>(std::lround(c + t * std::cos(a))), y = static_cast<int>(std::lround(c + t * std::sin(a)));
      k.at<float>(y, x) += 1.0f;
    }
    k /= cv::sum(k)[0];
    cv::filter2D(ws.accum, ws.accum, -1, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  }
  if (opt.noise_sigma > 0 && opt.fast_noise) {
    // One N(0, 1) field per workspace, read at a seeded offset and scaled.
    constexpr int kMargin = 64;
    if (ws.noise_field.rows != H + kMargin || ws.noise_field.cols != W + kMargin) {
      ws.noise_field.create(H + kMargin, W + kMargin, CV_32FC3);
      cv::RNG field_rng(0x5eed);
      field_rng.fill(ws.noise_field, cv::RNG::NORMAL, 0.0, 1.0);
    }
    std::mt19937_64 offset_rng(opt.seed * 2654435761ULL + 12345);
    const int dx = static_cast<int>(offset_rng() % kMargin), dy = static_cast<int>(offset_rng() % kMargin);
    cv::scaleAdd(ws.noise_field(cv::Rect(dx, dy, W, H)), opt.noise_sigma, ws.accum, ws.accum);
  } else if (opt.noise_sigma > 0) {
    ws.noise.create(H, W, CV_32FC3);
    cv::RNG rng(opt.seed * 2654435761ULL + 12345);
    rng.fill(ws.noise, cv::RNG::NORMAL, 0.0, opt.noise_sigma);
    ws.accum += ws.noise;
  }
  cv::Mat img;
  ws.accum.convertTo(img, CV_8UC3);
  return img;
}

SceneQuad box_face(const Vec3& p0, const Vec3& ea, const Vec3& eb, const Vec3& bgr) { return scene_quad(p0, ea, eb, bgr); }

}  // namespace

RenderResult render_marker_scene(const CameraIntrinsics& cam, const MarkerScene& scene, const RenderOptions& opt,
                                 RenderWorkspace& ws) {
  if (!(scene.marker_side_m > 0) || !(scene.box_size_m.minCoeff() > 0) ||
      scene.box_size_m.x() < scene.marker_side_m || scene.box_size_m.y() < scene.marker_side_m)
    throw std::invalid_argument("render_marker_scene: need marker_side_m > 0 and a box at least as large, got side " +
                                std::to_string(scene.marker_side_m) + " m, box " + std::to_string(scene.box_size_m.x()) +
                                " x " + std::to_string(scene.box_size_m.y()) + " m");
  if (!is_valid_pose(scene.X_CO) || !is_valid_pose(scene.X_OE))
    throw std::invalid_argument("render_marker_scene: X_CO or X_OE is not a valid rigid transform");
  const double s = scene.marker_side_m, bw = scene.box_size_m.x(), bh = scene.box_size_m.y(), bd = scene.box_size_m.z();
  const Vec3 white{225, 225, 222};
  std::vector<SceneQuad> sq;
  sq.reserve(32);
  // Marker (at z = 0 exactly, as the GT corners) and the box (front face 0.1 mm behind it).
  if (!scene.texture.empty()) {
    if (!(scene.texture_side_m >= s))
      throw std::invalid_argument("render_marker_scene: texture_side_m must be >= marker_side_m, got " +
                                  std::to_string(scene.texture_side_m));
    const double h = scene.texture_side_m / 2;
    SceneQuad m = box_face(Vec3(-h, h, 0), Vec3(2 * h, 0, 0), Vec3(0, -2 * h, 0), white);
    m.texture = scene.texture;
    sq.push_back(m);
  } else {
    sq.push_back(box_face(Vec3(-s / 2, s / 2, 0), Vec3(s, 0, 0), Vec3(0, -s, 0), scene.marker_bgr));
  }
  const double x0 = -bw / 2, x1 = bw / 2, y0 = -bh / 2, y1 = bh / 2, zf = -1e-4, zb = -bd;
  sq.push_back(box_face(Vec3(x0, y0, zf), Vec3(bw, 0, 0), Vec3(0, bh, 0), white));              // front
  sq.push_back(box_face(Vec3(x0, y1, zf), Vec3(bw, 0, 0), Vec3(0, 0, zb - zf), white * 0.97));  // top
  sq.push_back(box_face(Vec3(x0, y0, zf), Vec3(0, bh, 0), Vec3(0, 0, zb - zf), white * 0.95));  // left
  sq.push_back(box_face(Vec3(x1, y0, zf), Vec3(0, bh, 0), Vec3(0, 0, zb - zf), white * 0.95));  // right
  const std::size_t first_environment_quad = sq.size();
  if (scene.environment) {
    // Table top at the box's bottom, extending behind and beside the box (front edge flush with the face).
    // Table and floor are one-sided (seen from above only): views from below see no floor.
    sq.push_back(box_face(Vec3(-0.7, y0, -0.9), Vec3(0, 0, 0.9), Vec3(1.4, 0, 0), Vec3(70, 110, 150)));
    sq.back().one_sided = true;
    sq.push_back(box_face(Vec3(-6, y0 - scene.table_height_m, -1.5), Vec3(0, 0, 12), Vec3(12, 0, 0), Vec3(105, 108, 115)));  // floor
    sq.back().one_sided = true;
    sq.push_back(box_face(Vec3(-6, y0 - scene.table_height_m, -1.5), Vec3(12, 0, 0), Vec3(0, 5, 0), Vec3(175, 182, 186)));   // wall
  }
  std::mt19937_64 rng(scene.clutter_seed);
  std::uniform_real_distribution<double> U(0, 1);
  auto add_object = [&](double x, double z_front, double w, double h, const Vec3& bgr, bool on_wall) {
    const double yb = on_wall ? y0 - scene.table_height_m + 0.6 + U(rng) * 1.2 : y0;
    sq.push_back(box_face(Vec3(x, yb, z_front), Vec3(w, 0, 0), Vec3(0, h, 0), bgr));
    if (!on_wall) sq.push_back(box_face(Vec3(x, yb + h, z_front), Vec3(w, 0, 0), Vec3(0, 0, -w), bgr * 0.9));
  };
  if (scene.clutter && scene.environment) {
    const Vec3 colours[] = {{160, 80, 40}, {60, 150, 60}, {40, 190, 215}, {120, 60, 120}, {30, 30, 30}, {200, 160, 90}};
    for (int k = 0; k < 6; ++k) {
      const bool wall = k >= 4;
      const double x = -0.65 + U(rng) * 1.1, z = wall ? -1.499 : -(0.3 + U(rng) * 0.5);
      add_object(x, z, 0.05 + U(rng) * 0.15, 0.05 + U(rng) * 0.2, colours[k], wall);
    }
  }
  if (scene.red_clutter && scene.environment) {
    for (int k = 0; k < 4; ++k) {
      const bool wall = k >= 2;
      const double sz = s * (0.25 + 0.4 * U(rng));  // smaller than the target
      const double x = (U(rng) < 0.5 ? -0.6 : 0.2) + U(rng) * 0.35, z = wall ? -1.498 : -(0.25 + U(rng) * 0.5);
      add_object(x, z, sz, sz, scene.marker_bgr, wall);
    }
  }
  if (!scene.X_OE.isApprox(Pose::Identity())) {  // the box was moved off its place (e.g. lifted)
    for (std::size_t k = first_environment_quad; k < sq.size(); ++k) {
      sq[k].p0 = scene.X_OE * sq[k].p0;
      sq[k].ea = scene.X_OE.linear() * sq[k].ea;
      sq[k].eb = scene.X_OE.linear() * sq[k].eb;
    }
  }
  for (const auto& q : scene.extra_quads_O) sq.push_back(q);

  const Vec3 light_O = Vec3(-0.3, 0.6, 0.75).normalized();
  std::vector<Quad> quads;
  quads.reserve(sq.size());
  for (size_t k = 0; k < sq.size(); ++k) quads.push_back(make_quad(sq[k], scene.X_CO, light_O, static_cast<int>(k)));

  RenderResult r;
  r.image = render_quads(cam, quads, cv::Vec3f(150, 150, 150), opt, ws);
  const auto corners_O = marker_corners_O(s);
  r.corners_in_image = true;
  for (int k = 0; k < 4; ++k) {
    const Vec3 p_C = scene.X_CO * corners_O[k];
    r.corners_px[k] = p_C.z() > 0 ? project_point_px(cam, p_C) : Vec2(-1e9, -1e9);
    if (!(r.corners_px[k].x() >= 0 && r.corners_px[k].x() <= cam.width - 1 && r.corners_px[k].y() >= 0 &&
          r.corners_px[k].y() <= cam.height - 1))
      r.corners_in_image = false;
  }
  r.centre_px = project_point_px(cam, scene.X_CO.translation());
  r.X_CO = scene.X_CO;
  return r;
}

ChessboardRender render_chessboard(const CameraIntrinsics& cam, const ChessboardScene& scene, const RenderOptions& opt,
                                   RenderWorkspace& ws) {
  if (scene.inner_cols < 2 || scene.inner_rows < 2 || !(scene.square_m > 0) || !(scene.margin_squares >= 0))
    throw std::invalid_argument("render_chessboard: need inner_cols, inner_rows >= 2, square_m > 0, got " +
                                std::to_string(scene.inner_cols) + ", " + std::to_string(scene.inner_rows) + ", " +
                                std::to_string(scene.square_m));
  const double sq = scene.square_m, m = scene.margin_squares * sq;
  const int nc = scene.inner_cols + 1, nr = scene.inner_rows + 1;
  std::vector<SceneQuad> quads;
  SceneQuad board;
  board.p0 = Vec3(-sq, -sq, 0);
  board.ea = Vec3(nc * sq, 0, 0);
  board.eb = Vec3(0, nr * sq, 0);
  board.checker_a = nc;
  board.checker_b = nr;
  board.bgr = Vec3(235, 235, 235);
  board.dark_bgr = Vec3(20, 20, 20);
  board.shaded = false;
  quads.push_back(board);
  SceneQuad margin;
  margin.p0 = Vec3(-sq - m, -sq - m, 1e-4);  // 0.1 mm behind the board
  margin.ea = Vec3(nc * sq + 2 * m, 0, 0);
  margin.eb = Vec3(0, nr * sq + 2 * m, 0);
  margin.bgr = Vec3(235, 235, 235);
  margin.shaded = false;
  quads.push_back(margin);
  SceneQuad wall;
  wall.p0 = Vec3(-5, -5, 0.5);
  wall.ea = Vec3(10, 0, 0);
  wall.eb = Vec3(0, 10, 0);
  wall.bgr = Vec3(120, 125, 130);
  wall.shaded = false;
  quads.push_back(wall);
  std::vector<Quad> q;
  for (size_t k = 0; k < quads.size(); ++k) q.push_back(make_quad(quads[k], scene.X_CB, Vec3::UnitZ(), static_cast<int>(k)));
  ChessboardRender r;
  r.image = render_quads(cam, q, cv::Vec3f(120, 125, 130), opt, ws);
  r.all_corners_in_image = true;
  for (int j = 0; j < scene.inner_rows; ++j)
    for (int i = 0; i < scene.inner_cols; ++i) {
      const Vec3 p_C = scene.X_CB * Vec3(i * sq, j * sq, 0);
      const Vec2 uv = p_C.z() > 0 ? project_point_px(cam, p_C) : Vec2(-1e9, -1e9);
      r.corners_px.push_back(uv);
      if (!(uv.x() >= 0 && uv.x() <= cam.width - 1 && uv.y() >= 0 && uv.y() <= cam.height - 1))
        r.all_corners_in_image = false;
    }
  return r;
}

std::vector<cv::Mat> render_chessboard_views(const CameraIntrinsics& cam, int n, std::uint64_t seed, RenderOptions opt) {
  RenderWorkspace ws;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  ChessboardScene board;
  std::vector<cv::Mat> out;
  for (int attempt = 0; static_cast<int>(out.size()) < n; ++attempt) {
    if (attempt > 50 * n) throw std::runtime_error("render_chessboard_views: no board pose fits the image");
    const double z = 0.6 + 0.15 * U(rng);
    Pose X_CB = Pose::Identity();
    const Vec3 axis = Vec3(U(rng), U(rng), 0).normalized();
    X_CB.linear() = Eigen::AngleAxisd(0.25 * U(rng), Vec3::UnitZ()).toRotationMatrix() *
                    Eigen::AngleAxisd(0.75 * std::abs(U(rng)), axis).toRotationMatrix();
    const Vec3 centre_B(4 * board.square_m, 2.5 * board.square_m, 0);
    const Vec3 target_C(0.12 * U(rng) * z, 0.1 * U(rng) * z, z);
    X_CB.translation() = target_C - X_CB.linear() * centre_B;
    opt.seed = rng();
    board.X_CB = X_CB;
    const ChessboardRender r = render_chessboard(cam, board, opt, ws);
    if (r.all_corners_in_image) out.push_back(r.image.clone());
  }
  return out;
}

cv::Mat render_quads_C(const CameraIntrinsics& cam, const std::vector<SceneQuad>& quads_C, const Vec3& bg_bgr,
                       const RenderOptions& opt, RenderWorkspace& ws) {
  std::vector<Quad> q;
  const Vec3 light_C = Vec3(0.2, -0.5, -0.85).normalized();
  for (size_t k = 0; k < quads_C.size(); ++k)
    q.push_back(make_quad(quads_C[k], Pose::Identity(), light_C, static_cast<int>(k)));
  return render_quads(cam, q, to_vec3f(bg_bgr, 1.0), opt, ws);
}

SceneQuad scene_quad(const Vec3& p0, const Vec3& ea, const Vec3& eb, const Vec3& bgr) {
  SceneQuad q;
  q.p0 = p0;
  q.ea = ea;
  q.eb = eb;
  q.bgr = bgr;
  return q;
}

Pose marker_view_pose(const CameraIntrinsics& cam, double dist_m, double tilt_deg, double azimuth_deg,
                      double roll_deg, double u_px, double v_px) {
  const double d2r = M_PI / 180;
  const Vec3 axis(std::cos(azimuth_deg * d2r), std::sin(azimuth_deg * d2r), 0);
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(roll_deg * d2r, Vec3::UnitZ()).toRotationMatrix() *
               Eigen::Vector3d(1, -1, -1).asDiagonal() * Eigen::AngleAxisd(tilt_deg * d2r, axis).toRotationMatrix();
  X.translation() = Vec3((u_px - cam.cx) / cam.fx * dist_m, (v_px - cam.cy) / cam.fy * dist_m, dist_m);
  return X;
}

}  // namespace vgrasp::vision

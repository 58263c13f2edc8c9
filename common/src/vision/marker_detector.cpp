#include "vgrasp/vision/marker_detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/projection.hpp"
#include "vgrasp/vision/quad_fit.hpp"

namespace vgrasp::vision {
namespace {

using Clock = std::chrono::steady_clock;

struct HsvTest {
  int hlo = 0, hhi = 0;  // 2h-1, 2h+1 (rounding bounds, in units of diff)
  bool wrap = false, zero_hue_ok = false;
  int slo = 0, shi = 0;  // 2s-1, 2s+1 (in units of max)
  int vmin = 0, vmax = 255, smin = 0;
};

HsvTest make_test(const HsvRange& r) {
  HsvTest t;
  t.hlo = 2 * r.hue_min - 1;
  t.hhi = 2 * r.hue_max + 1;
  t.wrap = r.wraps();
  t.zero_hue_ok = t.wrap ? true : (r.hue_min == 0);
  t.slo = 2 * r.sat_min - 1;
  t.shi = 2 * r.sat_max + 1;
  t.vmin = r.val_min;
  t.vmax = r.val_max;
  t.smin = r.sat_min;
  return t;
}

// OpenCV's 8-bit HSV: V = max, S = round(255·diff/V), H = round(30·(sector numerator)/diff) mod 180,
// evaluated without divisions and (mostly) without branches.
inline bool pass(const std::uint8_t* p, const HsvTest& t) {
  const int b = p[0], g = p[1], r = p[2];
  const int mx = std::max(r, std::max(g, b));
  const int mn = std::min(r, std::min(g, b));
  const int diff = mx - mn;
  const bool v_ok = (mx >= t.vmin) & (mx <= t.vmax);
  const int s2 = 510 * diff;
  const bool s_ok = mx == 0 ? (t.smin == 0) : ((s2 >= t.slo * mx) & (s2 < t.shi * mx));
  int hn = mx == r ? 60 * (g - b) : (mx == g ? 60 * (b - r) + 120 * diff : 60 * (r - g) + 240 * diff);  // 2·h·diff
  hn += hn < 0 ? 360 * diff : 0;
  hn -= hn >= 359 * diff ? 360 * diff : 0;
  const bool lo = hn >= t.hlo * diff, hi = hn < t.hhi * diff;
  const bool h_ok = diff == 0 ? t.zero_hue_ok : (t.wrap ? (lo | hi) : (lo & hi));
  return v_ok & s_ok & h_ok;
}

struct Window {
  int x0, y0, x1, y1;  // [x0, x1) × [y0, y1)
};

struct Blob {
  int count = 0;
  int i0 = 0, j0 = 0, i1 = 0, j1 = 0;  // sample bbox, inclusive
  int seed = -1;
  double sb = 0, sg = 0, sr = 0;
};

// Another same-colour blob of comparable size right next to the largest: the square is
// probably cut in parts by an occluder.
bool split_blob(const Blob& blob, const Blob& other, double max_ratio) {
  // A larger neighbour is checked as a candidate of its own; this blob, if a strip cut
  // off a marker, fails the square checks (its cut edge borders the occluder).
  if (other.count < max_ratio * blob.count || other.count > blob.count) return false;
  // The parts of one marker share its colour; a neighbour of another colour (darker wood,
  // another object) is not a part of it.
  const Vec3 a(blob.sb / blob.count, blob.sg / blob.count, blob.sr / blob.count);
  const Vec3 b(other.sb / other.count, other.sg / other.count, other.sr / other.count);
  if ((a - b).norm() > 0.25 * std::max(a.norm(), 1.0)) return false;
  const double gap_i = std::max({0, other.i0 - blob.i1, blob.i0 - other.i1});
  const double gap_j = std::max({0, other.j0 - blob.j1, blob.j0 - other.j1});
  const double size = std::max(blob.i1 - blob.i0, blob.j1 - blob.j0) + 1;
  return std::max(gap_i, gap_j) < 0.25 * size;
}

struct Grid {
  Window win;
  int step = 1, off = 0, gw = 0, gh = 0;
  int px(int i) const { return win.x0 + off + i * step; }
  int py(int j) const { return win.y0 + off + j * step; }
};

// Thresholds the window on a grid and labels 8-connected components; returns the largest
// blob and the second largest (anywhere in the window), by count, and (`all`) every blob
// of at least `all_min_count` samples.
void threshold_and_label(const cv::Mat& img, const Grid& g, const HsvTest& t, const std::uint8_t* lut, bool clean,
                         MarkerWorkspace& ws, Blob& best, Blob& second, std::vector<Blob>* all = nullptr,
                         int all_min_count = 1) {
  if (all) all->clear();
  const size_t n = static_cast<size_t>(g.gw) * g.gh;
  ws.mask.resize(n);
  ws.label.assign(n, -1);
  ws.stack.resize(n);
  for (int j = 0; j < g.gh; ++j) {
    const std::uint8_t* row = img.ptr<std::uint8_t>(g.py(j));
    std::uint8_t* m = &ws.mask[static_cast<size_t>(j) * g.gw];
    const int x = g.px(0);
    if (lut) {
      for (int i = 0; i < g.gw; ++i) {
        const std::uint8_t* p = row + 3 * (x + i * g.step);
        m[i] = lut[((p[0] >> 3) << 10) | ((p[1] >> 3) << 5) | (p[2] >> 3)];
      }
    } else {
      for (int i = 0; i < g.gw; ++i) m[i] = pass(row + 3 * (x + i * g.step), t) ? 1 : 0;
    }
  }
  if (clean) {
    // The thesis's cleaning (§6.1): opening then dilation with 3×3 elements, on the grid.
    auto morph = [&](bool dilate) {
      ws.mask2.assign(ws.mask.begin(), ws.mask.end());
      for (int j = 0; j < g.gh; ++j)
        for (int i = 0; i < g.gw; ++i) {
          std::uint8_t acc = dilate ? 0 : 1;
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const int nj = std::clamp(j + dj, 0, g.gh - 1), ni = std::clamp(i + di, 0, g.gw - 1);
              const std::uint8_t v = ws.mask2[static_cast<size_t>(nj) * g.gw + ni];
              acc = dilate ? (acc | v) : (acc & v);
            }
          ws.mask[static_cast<size_t>(j) * g.gw + i] = acc;
        }
    };
    morph(false);  // erode   } opening
    morph(true);   // dilate  }
    morph(true);   // dilation
  }
  best = Blob{};
  second = Blob{};
  int next = 0;
  for (int j = 0; j < g.gh; ++j)
    for (int i = 0; i < g.gw; ++i) {
      const size_t s = static_cast<size_t>(j) * g.gw + i;
      if (!ws.mask[s] || ws.label[s] >= 0) continue;
      Blob b;
      b.seed = static_cast<int>(s);
      b.i0 = b.i1 = i;
      b.j0 = b.j1 = j;
      int top = 0;
      ws.stack[top++] = static_cast<int>(s);
      ws.label[s] = next;
      while (top > 0) {
        const int q = ws.stack[--top];
        const int qi = q % g.gw, qj = q / g.gw;
        ++b.count;
        b.i0 = std::min(b.i0, qi);
        b.i1 = std::max(b.i1, qi);
        b.j0 = std::min(b.j0, qj);
        b.j1 = std::max(b.j1, qj);
        const std::uint8_t* p = img.ptr<std::uint8_t>(g.py(qj)) + 3 * g.px(qi);
        b.sb += p[0];
        b.sg += p[1];
        b.sr += p[2];
        for (int dj = -1; dj <= 1; ++dj) {
          const int nj = qj + dj;
          if (nj < 0 || nj >= g.gh) continue;
          for (int di = -1; di <= 1; ++di) {
            const int ni = qi + di;
            if (ni < 0 || ni >= g.gw) continue;
            const size_t ns = static_cast<size_t>(nj) * g.gw + ni;
            if (ws.mask[ns] && ws.label[ns] < 0) {
              ws.label[ns] = next;
              ws.stack[top++] = static_cast<int>(ns);
            }
          }
        }
      }
      ++next;
      if (all && b.count >= all_min_count) all->push_back(b);
      if (b.count > best.count) {
        second = best;
        best = b;
      } else if (b.count > second.count) {
        second = b;
      }
    }
}

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

double polygon_area(const std::array<Vec2, 4>& q) {
  double a = 0;
  for (int k = 0; k < 4; ++k) a += cross2(q[k], q[(k + 1) % 4]);
  return 0.5 * a;
}

// Four corners of a convex polygon (farthest-point rule), returned clockwise in the image.
bool quad_from_hull(const std::vector<cv::Point>& hull, std::array<Vec2, 4>& quad) {
  if (hull.size() < 4) return false;
  Vec2 c = Vec2::Zero();
  for (const auto& p : hull) c += Vec2(p.x, p.y);
  c /= static_cast<double>(hull.size());
  auto P = [&](size_t k) { return Vec2(hull[k].x, hull[k].y); };
  size_t a = 0, cc = 0;
  double best = -1;
  for (size_t k = 0; k < hull.size(); ++k)
    if ((P(k) - c).squaredNorm() > best) best = (P(k) - c).squaredNorm(), a = k;
  best = -1;
  for (size_t k = 0; k < hull.size(); ++k)
    if ((P(k) - P(a)).squaredNorm() > best) best = (P(k) - P(a)).squaredNorm(), cc = k;
  auto far_side = [&](const Vec2& u, const Vec2& v, double sign, size_t& out) {
    const Vec2 d = v - u;
    double bd = 0;
    bool found = false;
    for (size_t k = 0; k < hull.size(); ++k) {
      const double s = sign * cross2(d, P(k) - u);
      if (s > bd) bd = s, out = k, found = true;
    }
    return found;
  };
  size_t b = 0, d = 0;
  if (!far_side(P(a), P(cc), 1, b) || !far_side(P(a), P(cc), -1, d)) return false;
  // One more pass: A and C as the farthest from BD on their sides.
  const double sa = cross2(P(d) - P(b), P(a) - P(b)) > 0 ? 1 : -1;
  size_t a2 = a, c2 = cc;
  far_side(P(b), P(d), sa, a2);
  far_side(P(b), P(d), -sa, c2);
  quad = {P(a2), P(b), P(c2), P(d)};
  if (polygon_area(quad) < 0) std::swap(quad[1], quad[3]);
  return true;
}

double polygon_area(const std::vector<cv::Point>& h, double* perimeter) {
  double a = 0, per = 0;
  for (size_t k = 0; k < h.size(); ++k) {
    const cv::Point& p = h[k];
    const cv::Point& q = h[(k + 1) % h.size()];
    a += static_cast<double>(p.x) * q.y - static_cast<double>(q.x) * p.y;
    per += std::hypot(q.x - p.x, q.y - p.y);
  }
  if (perimeter) *perimeter = per;
  return 0.5 * std::abs(a);
}

struct Channel {
  float wb = 0, wg = 0, wr = 0;
  float operator()(const std::uint8_t* p) const { return wb * p[0] + wg * p[1] + wr * p[2]; }
};

// Harris response (Eqs. 4.1–4.5: M summed over a 3×3 block of Sobel gradients, R = det − k·tr²)
// in a (2R+1)² window around `c`; returns the strongest pixel.
bool harris_peak(const cv::Mat& img, const Channel& ch, const Vec2& c, int R, Vec2& out) {
  const int cx = static_cast<int>(std::lround(c.x())), cy = static_cast<int>(std::lround(c.y()));
  const int x0 = cx - R - 2, y0 = cy - R - 2, n = 2 * R + 5;
  if (x0 < 0 || y0 < 0 || x0 + n > img.cols || y0 + n > img.rows) return false;
  float I[64][64];
  if (n > 64) return false;
  for (int j = 0; j < n; ++j) {
    const std::uint8_t* row = img.ptr<std::uint8_t>(y0 + j) + 3 * x0;
    for (int i = 0; i < n; ++i) I[j][i] = ch(row + 3 * i);
  }
  float gx[64][64], gy[64][64];
  for (int j = 1; j < n - 1; ++j)
    for (int i = 1; i < n - 1; ++i) {
      gx[j][i] = (I[j - 1][i + 1] + 2 * I[j][i + 1] + I[j + 1][i + 1] - I[j - 1][i - 1] - 2 * I[j][i - 1] - I[j + 1][i - 1]) / 8;
      gy[j][i] = (I[j + 1][i - 1] + 2 * I[j + 1][i] + I[j + 1][i + 1] - I[j - 1][i - 1] - 2 * I[j - 1][i] - I[j - 1][i + 1]) / 8;
    }
  double best = 0;
  bool found = false;
  for (int j = 2; j < n - 2; ++j)
    for (int i = 2; i < n - 2; ++i) {
      double a = 0, b = 0, cc = 0;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const double ux = gx[j + dj][i + di], uy = gy[j + dj][i + di];
          a += ux * ux;
          b += ux * uy;
          cc += uy * uy;
        }
      const double r = a * cc - b * b - 0.04 * (a + cc) * (a + cc);
      if (r > best) best = r, out = Vec2(x0 + i, y0 + j), found = true;
    }
  return found;
}

struct Line {  // n·p = d in ideal pixel units (fx·x_n, fy·y_n)
  Vec2 n = Vec2::Zero();
  double d = 0;
};

struct EdgeFit {
  Line line;
  double rms_px = 0;
  double support = 0;
  int valid = 0;
  // For the corner covariance: the fitted points' weighted centroid and spread along the
  // line (ideal pixels), their effective number and count.
  Vec2 centroid = Vec2::Zero();
  double var_along = 0;
  double n_eff = 0;
  int points = 0;
  double saturated = 0;  ///< share of the scans whose profile has a clipped pixel (a channel >= 254)
};

// Gradient-weighted edge profile centroids across the segment P→Q (distorted pixels),
// undistorted and fitted by a weighted TLS line.
bool fit_edge(const cv::Mat& img, const CameraIntrinsics& cam, const Channel& ch, double contrast, const Vec2& P,
              const Vec2& Q, const Vec2& P_prev, const Vec2& Q_next, const Vec2& centre, int band, EdgeFit& fit,
              MarkerWorkspace& ws) {
  const Vec2 dir = Q - P;
  const double len = dir.norm();
  const bool major_x = std::abs(dir.x()) >= std::abs(dir.y());
  const int ax = major_x ? 0 : 1, bx = 1 - ax;
  // Scan between the corners (2 px / 5 % end margins); skip scans whose band would reach a
  // neighbouring edge (its minor coordinate within band + 2 px at this scan position).
  const double mE = std::max(2.0, 0.05 * len);
  const double aP = P[ax] + (dir[ax] > 0 ? 1 : -1) * mE * std::abs(dir[ax]) / len;
  const double aQ = Q[ax] - (dir[ax] > 0 ? 1 : -1) * mE * std::abs(dir[ax]) / len;
  const double a_lo = std::min(aP, aQ), a_hi = std::max(aP, aQ);
  if ((dir[ax] > 0) != (aQ > aP)) return false;  // edge too short
  auto near_neighbour = [&](const Vec2& corner, const Vec2& nb, double a, double b_line) {
    const double ea = nb[ax] - corner[ax];
    if (std::abs(ea) < 1e-9) return false;
    const double f = (a - corner[ax]) / ea;
    if (f < 0 || f > 1) return false;
    const double b_adj = corner[bx] + f * (nb[bx] - corner[bx]);
    return std::abs(b_adj - b_line) < band + 2.0;
  };
  const double slope = dir[bx] / dir[ax];
  // Which side of the line the square is on, judged at the centre's own scan position (at
  // this scan's, a steeply slanted square's centre can lie beyond the line's other side).
  const bool inside_at_larger_b = centre[bx] > P[bx] + (centre[ax] - P[ax]) * slope;
  const int W = img.cols, H = img.rows;
  const int nb = 2 * band + 3;
  ws.profile.resize(static_cast<size_t>(nb));
  int attempted = 0, valid = 0, saturated_scans = 0;
  // Bins of consecutive scans (mean position, summed weight) → undistorted points.
  const int n_scans = std::max(0, static_cast<int>(std::floor(a_hi) - std::ceil(a_lo)) + 1);
  const int n_pos = (n_scans + std::max(1, n_scans / 48) - 1) / std::max(1, n_scans / 48);
  const int bin_len = std::max(1, (n_pos + 11) / 12);  // ≤ 12 bins (+1 partial) of the 16 slots
  double sw = 0, sx = 0, sy = 0, bw = 0, ba = 0, bb = 0;
  int in_bin = 0;
  std::array<Vec3, 16> pts{};  // ideal x, ideal y, weight
  int npts = 0;
  auto flush = [&]() {
    if (bw > 0 && npts < 16) {
      Vec2 uv;
      uv[ax] = ba / bw;
      uv[bx] = bb / bw;
      const Vec2 xn = undistort_pixel(cam, uv);
      pts[npts++] = Vec3(cam.fx * xn.x(), cam.fy * xn.y(), bw);
    }
    bw = ba = bb = 0;
    in_bin = 0;
  };
  const int stride = std::max(1, n_scans / 48);  // long edges: ≤ ~48 scans are plenty
  for (int a = static_cast<int>(std::ceil(a_lo)); a <= static_cast<int>(std::floor(a_hi)); a += stride) {
    const double b_line = P[bx] + (a - P[ax]) * slope;
    if (near_neighbour(P, P_prev, a, b_line) || near_neighbour(Q, Q_next, a, b_line)) continue;
    const int bc = static_cast<int>(std::lround(b_line));
    const int lo = bc - band - 1, hi = bc + band + 1;
    const int amax = major_x ? W : H, bmax = major_x ? H : W;
    if (a < 0 || a >= amax || lo < 0 || hi >= bmax) continue;  // past the image: no evidence either way
    ++attempted;
    for (int k = 0; k < nb; ++k) {
      const int b = lo + k;
      const int x = major_x ? a : b, y = major_x ? b : a;
      ws.profile[static_cast<size_t>(k)] = ch(img.ptr<std::uint8_t>(y) + 3 * x);
    }
    const double s = inside_at_larger_b ? 1.0 : -1.0;  // inside at larger b → I rises with b
    double peak = 0;
    int ipeak = -1;
    float v[64];
    for (int k = 1; k < nb - 1; ++k) {
      v[k] = static_cast<float>(s * (ws.profile[static_cast<size_t>(k + 1)] - ws.profile[static_cast<size_t>(k - 1)]));
      if (v[k] > peak) peak = v[k], ipeak = k;
    }
    if (ipeak <= 1 || ipeak >= nb - 2 || peak < 0.25 * contrast) continue;
    const double thr = 0.25 * peak;
    double w = 0, wb_ = 0;
    for (int k = 1; k < nb - 1; ++k) {
      const double e = v[k] - thr;
      if (e > 0) w += e, wb_ += e * (lo + k);
    }
    if (w <= 0) continue;
    ++valid;
    const double bcen = wb_ / w;
    for (int k = 0; k < nb; ++k) {  // a clipped bright side pulls the edge towards the dark one
      const int b = lo + k;
      const std::uint8_t* p = img.ptr<std::uint8_t>(major_x ? b : a) + 3 * (major_x ? a : b);
      if (p[0] >= 254 || p[1] >= 254 || p[2] >= 254) {
        ++saturated_scans;
        break;
      }
    }
    bw += w;
    ba += w * a;
    bb += w * bcen;
    if (++in_bin >= bin_len) flush();
    sw += w;
    sx += a;
    sy += bcen;
  }
  flush();
  fit.valid = valid;
  fit.saturated = valid > 0 ? static_cast<double>(saturated_scans) / valid : 0.0;
  fit.support = attempted > 0 ? static_cast<double>(valid) / attempted : 0.0;
  if (npts < 2 || valid < 3) return false;
  // Weighted TLS: line through the weighted mean along the principal direction.
  double W0 = 0, mx = 0, my = 0;
  for (int k = 0; k < npts; ++k) W0 += pts[k].z(), mx += pts[k].z() * pts[k].x(), my += pts[k].z() * pts[k].y();
  mx /= W0;
  my /= W0;
  double cxx = 0, cxy = 0, cyy = 0;
  for (int k = 0; k < npts; ++k) {
    const double dx = pts[k].x() - mx, dy = pts[k].y() - my, w = pts[k].z();
    cxx += w * dx * dx;
    cxy += w * dx * dy;
    cyy += w * dy * dy;
  }
  const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
  const double lmin = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  Vec2 n(cxy, lmin - cxx);  // (A − λI)·n = 0 for the normal
  if (n.norm() < 1e-12) n = std::abs(cxx) < std::abs(cyy) ? Vec2(1, 0) : Vec2(0, 1);
  n.normalize();
  fit.line.n = n;
  fit.line.d = n.dot(Vec2(mx, my));
  fit.rms_px = std::sqrt(std::max(0.0, lmin) / W0);
  double W2 = 0;
  for (int k = 0; k < npts; ++k) W2 += pts[k].z() * pts[k].z();
  fit.centroid = Vec2(mx, my);
  fit.var_along = std::max(1e-9, (tr - lmin) / W0);
  fit.n_eff = W2 > 0 ? W0 * W0 / W2 : 0.0;
  fit.points = npts;
  (void)sx;
  (void)sy;
  (void)sw;
  return true;
}

// Covariance (ideal pixels², 8×8, corners in the order of `ideal`) of the corners as
// intersections of the four fitted edge lines. Each line's error: an offset at its centroid
// and an angle, independent, with variances σ²/n_eff and σ²/(n_eff·spread along it), σ² the
// line fit's residual variance (its points − 2 degrees of freedom) times `factor` (the
// correlation of neighbouring edge samples), floored, plus the bias clipped profiles may
// carry (`saturation_bias_px` × the share of clipped scans, as a variance). A
// corner moves with both its lines: n_aᵀδp = δd_a + s_a·δθ_a (s_a its position along line a
// from the centroid), the same for line b.
Eigen::Matrix<double, 8, 8> corner_covariance_from_edges(const std::array<EdgeFit, 4>& fits,
                                                         const std::array<Vec2, 4>& ideal, double factor,
                                                         double sigma_floor_px, double saturation_bias_px) {
  Eigen::Matrix<double, 8, 8> G = Eigen::Matrix<double, 8, 8>::Zero();  // corners ← (offset, angle) per line
  Eigen::Matrix<double, 8, 1> var_lines;
  for (int j = 0; j < 4; ++j) {
    const EdgeFit& f = fits[static_cast<std::size_t>(j)];
    const double dof = std::max(1, f.points - 2);
    const double s2 = std::max(factor * f.rms_px * f.rms_px * f.points / dof, sigma_floor_px * sigma_floor_px);
    const double n = std::max(f.n_eff, 1.0);
    var_lines(2 * j) = s2 / n;
    var_lines(2 * j + 1) = s2 / (n * f.var_along);
  }
  // Clipping is a bias shared by the clipped edges, not noise: each moves outwards (or each
  // inwards) by saturation_bias_px × its share of clipped scans. One common unknown shift:
  // its corner displacement g, variance bias², added as bias²·g·gᵀ.
  const Vec2 centre = (ideal[0] + ideal[1] + ideal[2] + ideal[3]) / 4;
  Eigen::Matrix<double, 8, 1> g = Eigen::Matrix<double, 8, 1>::Zero();
  bool clipped = false;
  auto outward_share = [&](const EdgeFit& f) {
    clipped = clipped || f.saturated > 0;
    return (f.line.n.dot(f.centroid - centre) >= 0 ? 1.0 : -1.0) * f.saturated;
  };
  for (int k = 0; k < 4; ++k) {
    const int a = (k + 3) % 4, b = k;  // corner k lies on edges k-1 and k
    const EdgeFit& fa = fits[static_cast<std::size_t>(a)];
    const EdgeFit& fb = fits[static_cast<std::size_t>(b)];
    Eigen::Matrix2d A;
    A.row(0) = fa.line.n.transpose();
    A.row(1) = fb.line.n.transpose();
    const Eigen::Matrix2d Ai = A.inverse();
    g.segment<2>(2 * k) = Ai * Vec2(outward_share(fa), outward_share(fb));
    const Vec2 ta(-fa.line.n.y(), fa.line.n.x()), tb(-fb.line.n.y(), fb.line.n.x());
    const double sa = (ideal[static_cast<std::size_t>(k)] - fa.centroid).dot(ta);
    const double sb = (ideal[static_cast<std::size_t>(k)] - fb.centroid).dot(tb);
    G.block<2, 1>(2 * k, 2 * a) += Ai.col(0);
    G.block<2, 1>(2 * k, 2 * a + 1) += sa * Ai.col(0);
    G.block<2, 1>(2 * k, 2 * b) += Ai.col(1);
    G.block<2, 1>(2 * k, 2 * b + 1) += sb * Ai.col(1);
  }
  Eigen::Matrix<double, 8, 8> S = G * var_lines.asDiagonal() * G.transpose();
  if (clipped) S += saturation_bias_px * saturation_bias_px * g * g.transpose();
  return S;
}

bool intersect(const Line& a, const Line& b, Vec2& p) {
  const double det = a.n.x() * b.n.y() - a.n.y() * b.n.x();
  if (std::abs(det) < 1e-9) return false;
  p = Vec2((a.d * b.n.y() - a.n.y() * b.d) / det, (a.n.x() * b.d - a.d * b.n.x()) / det);
  return true;
}

std::uint32_t us_since(Clock::time_point t0) {
  return static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0).count());
}

struct Attempt {
  std::uint32_t t_find = 0, t_segment = 0, t_corners = 0, t_refine = 0, t_pose = 0;
};

void set_reason(MarkerDetection& out, const char* fmt, double a = 0, double b = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  out.lost_reason = buf;
}

// Whether p lies inside the clockwise quadrilateral q (tol_px = 0) or within `tol_px` of it.
bool near_quad(const std::array<Vec2, 4>& q, const Vec2& p, double tol_px) {
  for (int k = 0; k < 4; ++k) {
    const Vec2 e = (q[(k + 1) % 4] - q[k]).normalized();
    if (cross2(e, p - q[k]) < -tol_px) return false;  // clockwise in y-down: inside = positive cross
  }
  return true;
}

// A square too small for edge scans: its corners from a model of its pixels (quad_fit.hpp),
// fitted in distorted pixels (over a few pixels the lens's bending is far below the noise),
// then undistorted with the covariance carried through the undistortion's local Jacobian.
// `sigma_px` becomes the corners' largest standard deviation, `model_sigma_px` included.
bool fit_pixels(const cv::Mat& img, const CameraIntrinsics& cam, const Channel& ch, const std::array<Vec2, 4>& hull,
                const MarkerDetectorConfig& cfg, std::array<Vec2, 4>& px, std::array<Vec2, 4>& ideal, double& sigma_px,
                std::optional<Eigen::Matrix<double, 8, 8>>& S, MarkerDetection& out) {
  const double model_sigma_px = cfg.pixel_fit_sigma_px, max_sigma_px = cfg.pixel_fit_max_sigma_px;
  const double min_width_px = cfg.pixel_fit_min_width_px;
  const QuadFitOptions opt;
  cv::Mat patch;
  const auto fit_from = [&](const std::array<Vec2, 4>& init) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& c : init) x0 = std::min(x0, c.x()), y0 = std::min(y0, c.y()), x1 = std::max(x1, c.x()), y1 = std::max(y1, c.y());
    const int m = static_cast<int>(std::ceil(opt.band_max_px)) + 4;  // room for the second pass
    const int bx0 = std::max(0, static_cast<int>(std::floor(x0)) - m), by0 = std::max(0, static_cast<int>(std::floor(y0)) - m);
    const int bx1 = std::min(img.cols - 1, static_cast<int>(std::ceil(x1)) + m);
    const int by1 = std::min(img.rows - 1, static_cast<int>(std::ceil(y1)) + m);
    patch.create(std::max(1, by1 - by0 + 1), std::max(1, bx1 - bx0 + 1), CV_32F);
    for (int y = by0; y <= by1; ++y) {
      const std::uint8_t* row = img.ptr<std::uint8_t>(y);
      float* o = patch.ptr<float>(y - by0);
      for (int x = bx0; x <= bx1; ++x) o[x - bx0] = ch(row + 3 * x);
    }
    return fit_quad_to_pixels(patch, Vec2(bx0, by0), init, opt);
  };
  // From the Harris / outline corners, or the outline's own when those fail (not convex).
  QuadFitResult fit = fit_from(px);
  if (!fit.ok) fit = fit_from(hull);
  if (!fit.ok) {
    out.lost_reason = std::string("small square: pixel fit failed (") + fit.failure + ")";
    return false;
  }
  {  // A sliver (a square seen nearly edge-on) has blurred tips that the fit cannot place.
    const std::array<Vec2, 4>& c = fit.corners;
    const double area = std::abs(polygon_area(c));
    const double width = std::min(area / (0.5 * ((c[1] - c[0]).norm() + (c[3] - c[2]).norm())),
                                  area / (0.5 * ((c[2] - c[1]).norm() + (c[0] - c[3]).norm())));
    if (width < min_width_px)
      return set_reason(out, "small square: too thin (%.1f px across < %.1f)", width, min_width_px), false;
  }
  Eigen::Matrix<double, 8, 8> D = Eigen::Matrix<double, 8, 8>::Zero();  // ideal ← distorted, per corner
  for (int k = 0; k < 4; ++k) {
    px[k] = fit.corners[k];
    const auto to_ideal = [&](const Vec2& p) {
      const Vec2 xn = undistort_pixel(cam, p);
      return Vec2(xn.x() * cam.fx, xn.y() * cam.fy);
    };
    ideal[k] = to_ideal(px[k]);
    const double h = 0.01;
    D.block<2, 1>(2 * k, 2 * k) = (to_ideal(px[k] + Vec2(h, 0)) - to_ideal(px[k] - Vec2(h, 0))) / (2 * h);
    D.block<2, 1>(2 * k, 2 * k + 1) = (to_ideal(px[k] + Vec2(0, h)) - to_ideal(px[k] - Vec2(0, h))) / (2 * h);
  }
  // Plus what the model leaves out (motion blur's box, aliasing, the corners' rounding),
  // independent per corner coordinate.
  const Eigen::Matrix<double, 8, 8> C =
      fit.covariance + model_sigma_px * model_sigma_px * Eigen::Matrix<double, 8, 8>::Identity();
  S = D * C * D.transpose();
  sigma_px = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C.block<2, 2>(2 * k, 2 * k));
    sigma_px = std::max(sigma_px, std::sqrt(std::max(0.0, es.eigenvalues()(1))));
  }
  if (sigma_px > max_sigma_px)
    return set_reason(out, "small square: corners too uncertain (sigma %.2f px > %.2f)", sigma_px, max_sigma_px), false;
  return true;
}

// From a first quadrilateral (hull corners, or the tracking prediction): the colour channel,
// Harris corners (when `run_harris`), edge-line refinement, checks, labels and pose.
bool finish(const cv::Mat& img, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg, MarkerWorkspace& ws,
            const std::array<Vec2, 4>& quad, const Vec3& c_in, bool run_harris, int step,
            const std::array<Vec2, 4>* pred, MarkerDetection& out, Attempt& tm, bool force_pixel_fit = false) {
  const int W = img.cols, H = img.rows;
  auto t0 = Clock::now();
  // 3. corners: colour channel, then Harris around each hull corner.
  Vec2 centre = (quad[0] + quad[1] + quad[2] + quad[3]) / 4;
  Vec3 c_out = Vec3::Zero();
  int n_out = 0;
  for (int k = 0; k < 4; ++k) {
    const Vec2 P = quad[k], Q = quad[(k + 1) % 4];
    const Vec2 e = (Q - P).normalized();
    const Vec2 n_out_dir(e.y(), -e.x());  // clockwise polygon in y-down image: outward normal
    for (double t : {0.3, 0.5, 0.7}) {
      const Vec2 p = P + t * (Q - P) + n_out_dir * (step + 4.0);
      const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
      if (x < 0 || y < 0 || x >= W || y >= H) continue;
      const std::uint8_t* px = img.ptr<std::uint8_t>(y) + 3 * x;
      c_out += Vec3(px[0], px[1], px[2]);
      ++n_out;
    }
  }
  if (n_out == 0) return set_reason(out, "no background around the square"), false;
  c_out /= n_out;
  const double contrast = (c_in - c_out).norm();
  if (contrast < 20) return set_reason(out, "square barely differs from its surround (contrast %.0f)", contrast), false;
  const Vec3 wdir = (c_in - c_out) / contrast;
  const Channel ch{static_cast<float>(wdir.x()), static_cast<float>(wdir.y()), static_cast<float>(wdir.z())};
  const int R = std::min(2 * step + 3, 20);
  std::array<Vec2, 4> hc = quad;
  for (int k = 0; k < 4 && run_harris; ++k) {
    const Vec2 outward = (quad[k] - centre).normalized() * (0.7 * step);
    bool own = harris_peak(img, ch, quad[k] + outward, R, hc[k]);
    for (int o = 0; o < 4 && own; ++o)  // nearer another corner of the outline: not this one
      if (o != k && (hc[k] - quad[o]).squaredNorm() < (hc[k] - quad[k]).squaredNorm()) own = false;
    if (!own) {
      // No positive response (blur, noise, a blunt corner), the window reaches past the
      // image, or the peak belongs to another corner: the outline's corner is the first
      // estimate; the edge lines decide.
      hc[k] = quad[k];
    }
  }
  tm.t_corners += us_since(t0);
  t0 = Clock::now();

  // 4. refine.
  std::array<Vec2, 4> ideal;  // undistorted corners in ideal pixel units (fx·x_n, fy·y_n)
  std::array<Vec2, 4> px = hc;
  double worst_rms = 0;
  std::array<EdgeFit, 4> edge_fits{};  // the final pass's lines, for the corner covariance
  bool have_edge_fits = false;
  // The corners' covariance in ideal pixels (order of `ideal`), when a refinement gives one.
  std::optional<Eigen::Matrix<double, 8, 8>> S_corners;
  bool pixel_fit = force_pixel_fit;  // edge scans have no room on this small square: fit the pixels instead
  if (cfg.refinement == CornerRefinement::kEdgeLines) {
    for (int pass_i = 0; pass_i < 2 && !pixel_fit; ++pass_i) {
      double min_len = 1e9;
      for (int k = 0; k < 4; ++k) min_len = std::min(min_len, (px[(k + 1) % 4] - px[k]).norm());
      const int band = std::clamp(static_cast<int>(0.2 * min_len), 3, pass_i == 0 ? 5 : 4);
      std::array<EdgeFit, 4> fits;
      const Vec2 cpx = (px[0] + px[1] + px[2] + px[3]) / 4;
      worst_rms = 0;
      for (int k = 0; k < 4; ++k) {
        if (!fit_edge(img, cam, ch, contrast, px[k], px[(k + 1) % 4], px[(k + 3) % 4], px[(k + 2) % 4], cpx, band,
                      fits[k], ws)) {
          if (min_len <= cfg.pixel_fit_max_side_px) {
            pixel_fit = true;
            break;
          }
          return set_reason(out, "edge %.0f: too few clean edge points (%.0f)", k + 1, fits[k].valid), false;
        }
        if (pass_i == 0) continue;  // first pass starts from Harris corners: checks on the second
        if (fits[k].support < cfg.min_edge_support && min_len <= cfg.pixel_fit_max_side_px) {
          pixel_fit = true;  // few scans on a small square: their share is no occlusion test
          break;
        }
        if (fits[k].support < cfg.min_edge_support)
          return set_reason(out, "edge %.0f: only %.0f%% of it has a clean contrast step (occluded?)", k + 1, 100 * fits[k].support), false;
        if (fits[k].rms_px > cfg.max_edge_rms_px)
          return set_reason(out, "edge %.0f not straight (line-fit rms %.2f px)", k + 1, fits[k].rms_px), false;
        worst_rms = std::max(worst_rms, fits[k].rms_px);
      }
      if (pixel_fit) break;
      for (int k = 0; k < 4; ++k) {
        // Corner k lies on edges k-1 (from corner k-1 to k) and k (from k to k+1).
        if (!intersect(fits[(k + 3) % 4].line, fits[k].line, ideal[k]))
          return set_reason(out, "corner %.0f: neighbouring edges are parallel", k + 1), false;
        px[k] = normalized_to_pixel(cam, Vec2(ideal[k].x() / cam.fx, ideal[k].y() / cam.fy));
      }
      if (pass_i == 1) edge_fits = fits, have_edge_fits = true;
    }
    if (pixel_fit) {
      // So small a square is weak evidence of a marker (any small red parallelogram is the
      // image of some tilted square): taken only where the operator clicked or the track
      // predicted it.
      const bool clicked = cfg.click_px && near_quad(quad, *cfg.click_px, 2.0 + step);
      if (!clicked && !pred)
        return set_reason(out, "small square (%.0f px): too small to tell from other objects without a click or a track",
                          std::floor(std::min((quad[1] - quad[0]).norm(), (quad[2] - quad[1]).norm()))),
               false;
      if (!fit_pixels(img, cam, ch, quad, cfg, px, ideal, worst_rms, S_corners, out)) return false;
    }
  } else {
    if (cfg.refinement == CornerRefinement::kCornerSubPix) {
      double min_len = 1e9;
      for (int k = 0; k < 4; ++k) min_len = std::min(min_len, (px[(k + 1) % 4] - px[k]).norm());
      const int win_half = std::clamp(static_cast<int>(0.15 * min_len), 2, 8);
      const int m = win_half + 3;
      int bx0 = W, by0 = H, bx1 = 0, by1 = 0;
      for (const auto& p : px) {
        bx0 = std::min(bx0, static_cast<int>(p.x()) - m);
        by0 = std::min(by0, static_cast<int>(p.y()) - m);
        bx1 = std::max(bx1, static_cast<int>(p.x()) + m + 1);
        by1 = std::max(by1, static_cast<int>(p.y()) + m + 1);
      }
      bx0 = std::max(0, bx0);
      by0 = std::max(0, by0);
      bx1 = std::min(W, bx1);
      by1 = std::min(H, by1);
      ws.grey_patch.create(by1 - by0, bx1 - bx0, CV_32F);
      for (int y = by0; y < by1; ++y) {
        const std::uint8_t* row = img.ptr<std::uint8_t>(y);
        float* o = ws.grey_patch.ptr<float>(y - by0);
        for (int x = bx0; x < bx1; ++x) o[x - bx0] = ch(row + 3 * x);
      }
      std::vector<cv::Point2f> c(4);
      for (int k = 0; k < 4; ++k) c[k] = cv::Point2f(static_cast<float>(px[k].x() - bx0), static_cast<float>(px[k].y() - by0));
      cv::cornerSubPix(ws.grey_patch, c, cv::Size(win_half, win_half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
      for (int k = 0; k < 4; ++k) px[k] = Vec2(c[k].x + bx0, c[k].y + by0);
    }
    for (int k = 0; k < 4; ++k) {
      const Vec2 xn = undistort_pixel(cam, px[k]);
      ideal[k] = Vec2(xn.x() * cam.fx, xn.y() * cam.fy);
    }
  }
  // Geometry checks on the refined quad.
  if (polygon_area(ideal) <= 0) return set_reason(out, "refined corners not clockwise/convex"), false;
  for (int k = 0; k < 4; ++k) {
    const Vec2 e0 = ideal[(k + 1) % 4] - ideal[k], e1 = ideal[(k + 2) % 4] - ideal[(k + 1) % 4];
    if (cross2(e0, e1) <= 0) return set_reason(out, "refined quadrilateral not convex"), false;
  }
  double min_side = 1e9;
  for (int k = 0; k < 4; ++k) min_side = std::min(min_side, (px[(k + 1) % 4] - px[k]).norm());
  if (min_side < cfg.min_side_px) return set_reason(out, "square too small (side %.1f px < %.1f)", min_side, cfg.min_side_px), false;
  for (int k = 0; k < 4; ++k) {
    const double m = cfg.border_margin_px;
    if (px[k].x() < m || px[k].y() < m || px[k].x() > W - 1 - m || px[k].y() > H - 1 - m)
      return set_reason(out, "square touches the image border"), false;
    // The pixel fit may move an acute corner further: a thin square's blob outline cuts its
    // tips, and the fit follows the two edges to where they meet.
    const double adj = std::max((px[(k + 1) % 4] - px[k]).norm(), (px[(k + 3) % 4] - px[k]).norm());
    const double adj_min = std::min((px[(k + 1) % 4] - px[k]).norm(), (px[(k + 3) % 4] - px[k]).norm());
    if ((px[k] - hc[k]).norm() > std::max(2.0 * step + 4.0, pixel_fit ? 0.5 * adj : 0.3 * adj_min))
      return set_reason(out, "corner %.0f moved %.1f px in refinement (not a clean corner)", k + 1, (px[k] - hc[k]).norm()), false;
  }
  // The surround: a marker lies on one surface, so just outside each edge the colour is
  // the same; an edge bordering something else (an occluder's edge, another object) is
  // not the marker's edge.
  if (cfg.max_surround_change > 0) {
    std::array<Vec3, 4> side_bgr;
    for (int k = 0; k < 4; ++k) {
      const Vec2 P = px[k], Q = px[(k + 1) % 4];
      const Vec2 e = (Q - P).normalized();
      const Vec2 n_out_dir(e.y(), -e.x());
      const double off = std::max(3.0, 0.08 * (Q - P).norm()) + cfg.pose.sigma_floor_px;
      Vec3 acc = Vec3::Zero();
      int n = 0;
      for (double t : {0.2, 0.35, 0.5, 0.65, 0.8}) {
        const Vec2 p = P + t * (Q - P) + n_out_dir * off;
        const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        const std::uint8_t* q = img.ptr<std::uint8_t>(y) + 3 * x;
        acc += Vec3(q[0], q[1], q[2]);
        ++n;
      }
      if (n == 0) return set_reason(out, "edge %.0f: no surround inside the image", k + 1), false;
      side_bgr[k] = acc / n;
    }
    for (int k = 0; k < 4; ++k) {
      const Vec3 others = (side_bgr[(k + 1) % 4] + side_bgr[(k + 2) % 4] + side_bgr[(k + 3) % 4]) / 3;
      const double d = (side_bgr[k] - others).norm() / contrast;
      if (d > cfg.max_surround_change)
        return set_reason(out, "edge %.0f borders another surface (surround differs by %.0f%% of the contrast: occluded?)",
                          k + 1, 100 * d),
               false;
    }
  }
  tm.t_refine += us_since(t0);
  t0 = Clock::now();

  // Labels: rotate the clockwise order so that index 0 is label 1.
  int s0 = 0;
  if (pred) {
    double best = 1e300;
    for (int s = 0; s < 4; ++s) {
      double e = 0;
      for (int k = 0; k < 4; ++k) e += (px[(k + s) % 4] - (*pred)[k]).squaredNorm();
      if (e < best) best = e, s0 = s;
    }
  } else {
    s0 = first_label_index(px);
  }
  std::array<Vec2, 4> corners_n;
  for (int k = 0; k < 4; ++k) {
    const int src = (k + s0) % 4;
    out.corners_px[k] = px[src];
    corners_n[k] = Vec2(ideal[src].x() / cam.fx, ideal[src].y() / cam.fy);
  }
  // 5. pose. The previous pose decides between the two branches only when this square is
  // where the track predicted it (else the prior belongs to another view).
  std::optional<Pose> prior;
  bool prior_verified = false;
  if (pred && ws.have_prev) {
    double e = 0, side = 0;
    for (int k = 0; k < 4; ++k) {
      e += (out.corners_px[k] - (*pred)[k]).norm() / 4;
      side = std::max(side, (out.corners_px[(k + 1) % 4] - out.corners_px[k]).norm());
    }
    if (e <= std::max(cfg.prior_max_corner_px, cfg.prior_max_corner_frac * side)) {
      prior = ws.prev_X_CO;
      prior_verified = !ws.prev_ambiguous;
    }
  }
  const PoseLmResult pr = estimate_square_pose(corners_n, cfg.marker_side_m, cam.fx, cam.fy, prior, cfg.pose);
  tm.t_pose += us_since(t0);
  if (!pr.ok) return set_reason(out, "pose estimation failed (degenerate corners)"), false;
  if (pr.reprojection_rms_px > cfg.max_reprojection_rms_px)
    return set_reason(out, "corners do not fit a square (reprojection rms %.2f px > %.2f)", pr.reprojection_rms_px,
                      cfg.max_reprojection_rms_px),
           false;
  Vec2 cn;
  {
    Line d0, d1;
    const Vec2 a0 = ideal[0], a2 = ideal[2], a1 = ideal[1], a3 = ideal[3];
    d0.n = Vec2(-(a2 - a0).y(), (a2 - a0).x()).normalized();
    d0.d = d0.n.dot(a0);
    d1.n = Vec2(-(a3 - a1).y(), (a3 - a1).x()).normalized();
    d1.d = d1.n.dot(a1);
    if (!intersect(d0, d1, cn)) cn = (a0 + a2) / 2;
  }
  out.centre_px = normalized_to_pixel(cam, Vec2(cn.x() / cam.fx, cn.y() / cam.fy));
  out.found = true;
  out.lost_reason.clear();
  out.X_CO = pr.X_CO;
  out.reprojection_rms_px = pr.reprojection_rms_px;
  out.covariance = pr.covariance;
  // A small square's edge lines have few scans, and what they miss (aliasing, blur at the
  // corners) is no longer small beside their residuals: the pose-ambiguity test below takes
  // at least the small-square sigma for its corners.
  const double ambiguity_sigma_floor =
      have_edge_fits && min_side <= cfg.pixel_fit_max_side_px ? cfg.small_square_sigma_px : 0.0;
  if (have_edge_fits)
    S_corners = corner_covariance_from_edges(edge_fits, ideal, cfg.corner_noise_factor, cfg.corner_sigma_floor_px,
                                             cfg.saturation_bias_px) +
                cfg.corner_sigma_px * cfg.corner_sigma_px * Eigen::Matrix<double, 8, 8>::Identity();
  if (S_corners) {
    // The pose's covariance from the corners' (the edge-line model), through the least
    // squares the pose solved: H·Jᵀ·Σ_c·J·H, H = (JᵀJ)⁻¹. Should the corners disagree with a
    // square by more than that model predicts (an unmodelled error), it is scaled up by the
    // ratio, once that ratio is beyond what noise alone gives 1 time in 20 (3 with 2 dof).
    const Eigen::Matrix<double, 8, 8>& S_src = *S_corners;
    Eigen::Matrix<double, 8, 8> S;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        S.block<2, 2>(2 * i, 2 * j) = S_src.block<2, 2>(2 * ((i + s0) % 4), 2 * ((j + s0) % 4));
    Eigen::Matrix<double, 8, 1> r;
    Eigen::Matrix<double, 8, 6> J;
    pose_residuals_jacobian(marker_corners_O(cfg.marker_side_m), corners_n, cam.fx, cam.fy, pr.X_CO, r, &J);
    Eigen::FullPivLU<Mat6> lu(J.transpose() * J);
    if (lu.isInvertible()) {
      const Mat6 H = lu.inverse();
      const Eigen::Matrix<double, 8, 8> P = Eigen::Matrix<double, 8, 8>::Identity() - J * H * J.transpose();
      const double expected = (P * S).trace();
      const double ratio = expected > 0 ? r.squaredNorm() / expected : 1.0;
      Mat6 cov = H * J.transpose() * S * J * H;
      if (ratio > 3.0) cov *= ratio;
      out.covariance = 0.5 * (cov + cov.transpose());
      out.square_fit_ratio = ratio;
    }
  }
  out.ambiguity_ratio = pr.ambiguity_ratio;

  out.edge_fit_rms_px = worst_rms;
  out.pixel_fit = pixel_fit;
  out.X_CO_alternative = pr.X_CO_other;
  out.alternative_rms_px = pr.other_rms_px;
  out.alternative_angle_deg = pr.has_other ? rotation_angle_between(pr.X_CO, pr.X_CO_other) * 180 / M_PI : 0.0;
  // The planar flip: the other branch explains the corners about as well and turns the
  // marker noticeably. A verified track decides; otherwise the pose is ambiguous.
  // "About as well": the other branch's squared residuals exceed the chosen one's by less
  // than ambiguity_sigmas² corner variances, the corner sigma taken as the largest of the
  // floor, the worst edge-line residual and what the pose residual itself implies (with
  // 2 degrees of freedom the pose residual alone is often far below the real noise).
  const double sigma =
      std::max({cfg.pose.sigma_floor_px, worst_rms, std::sqrt(2.0) * pr.reprojection_rms_px, ambiguity_sigma_floor});
  const double excess = 4.0 * (pr.other_rms_px * pr.other_rms_px - pr.reprojection_rms_px * pr.reprojection_rms_px);
  out.pose_ambiguous = pr.has_other && !prior_verified && out.alternative_angle_deg > cfg.ambiguity_min_angle_deg &&
                       excess < cfg.ambiguity_sigmas * cfg.ambiguity_sigmas * sigma * sigma;
  return true;
}


// Tracking fast path: the predicted corners are the first estimate (no segmentation, no
// Harris) if the colour inside the predicted quad still passes the HSV test.
bool track_fast(const cv::Mat& img, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg, MarkerWorkspace& ws,
                const HsvTest& test, const std::array<Vec2, 4>& pred, MarkerDetection& out, Attempt& tm) {
  const auto t0 = Clock::now();
  for (const auto& c : pred)
    if (c.x() < 3 || c.y() < 3 || c.x() > img.cols - 4 || c.y() > img.rows - 4)
      return set_reason(out, "prediction at the image border"), false;
  int n_in = 0, n_pass = 0;
  Vec3 c_in = Vec3::Zero();
  for (double fu : {0.25, 0.5, 0.75})
    for (double fv : {0.25, 0.5, 0.75}) {
      const Vec2 top = pred[0] + fu * (pred[1] - pred[0]), bot = pred[3] + fu * (pred[2] - pred[3]);
      const Vec2 p = top + fv * (bot - top);
      const std::uint8_t* px = img.ptr<std::uint8_t>(static_cast<int>(std::lround(p.y()))) + 3 * static_cast<int>(std::lround(p.x()));
      ++n_in;
      if (pass(px, test)) {
        ++n_pass;
        c_in += Vec3(px[0], px[1], px[2]);
      }
    }
  tm.t_segment += us_since(t0);
  if (n_pass < n_in - 1) return set_reason(out, "colour inside the predicted square changed"), false;
  c_in /= n_pass;
  return finish(img, cam, cfg, ws, pred, c_in, false, 2, &pred, out, tm);
}

// Blob lists reused between frames (one per thread, like the workspace's buffers).
std::vector<Blob>& frame_blobs() {
  thread_local std::vector<Blob> v;
  return v;
}
std::vector<Blob>& window_blobs() {
  thread_local std::vector<Blob> v;
  return v;
}

// The largest blob of `all` (other than `blob`) touching it or within half its size.
Blob largest_adjacent(const Blob& blob, const std::vector<Blob>& all) {
  Blob best;
  for (const Blob& o : all) {
    if (o.seed == blob.seed || o.count <= best.count) continue;
    const double gap_i = std::max({0, o.i0 - blob.i1, blob.i0 - o.i1});
    const double gap_j = std::max({0, o.j0 - blob.j1, blob.j0 - o.j1});
    const double size = std::max(blob.i1 - blob.i0, blob.j1 - blob.j0) + 1;
    if (std::max(gap_i, gap_j) < 0.5 * size) best = o;
  }
  return best;
}

// Samples inside the blob's box that are not the blob's and cannot reach the box's border
// through other such samples (4-connected): the blob's holes.
int count_holes(MarkerWorkspace& ws, const Grid& g, const Blob& blob, int lab) {
  const int bw = blob.i1 - blob.i0 + 1, bh = blob.j1 - blob.j0 + 1;
  auto own = [&](int i, int j) { return ws.label[static_cast<size_t>(blob.j0 + j) * g.gw + blob.i0 + i] == lab; };
  ws.mask2.assign(static_cast<size_t>(bw) * bh, 0);  // 1: outside the blob, reached from the border
  int top = 0, reached = 0;
  auto push = [&](int i, int j) {
    const size_t q = static_cast<size_t>(j) * bw + i;
    if (ws.mask2[q] || own(i, j)) return;
    ws.mask2[q] = 1;
    ws.stack[top++] = static_cast<int>(q);
    ++reached;
  };
  for (int i = 0; i < bw; ++i) push(i, 0), push(i, bh - 1);
  for (int j = 0; j < bh; ++j) push(0, j), push(bw - 1, j);
  while (top > 0) {
    const int q = ws.stack[--top];
    const int i = q % bw, j = q / bw;
    if (i > 0) push(i - 1, j);
    if (i + 1 < bw) push(i + 1, j);
    if (j > 0) push(i, j - 1);
    if (j + 1 < bh) push(i, j + 1);
  }
  return bw * bh - blob.count - reached;
}

// Segments `win` (a candidate's box, or the tracking window) and finishes the square.
// `candidate`: the full-frame search's window around one blob.
bool segment_in(const cv::Mat& img, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg, MarkerWorkspace& ws,
                const HsvTest& test, Window win, bool candidate, double expected_side_px,
                const std::array<Vec2, 4>* pred, MarkerDetection& out, Attempt& tm) {
  const int W = img.cols, H = img.rows;
  auto t0 = Clock::now();
  Blob blob, other;
  // 2. segment at a step fitted to the blob size.
  const int step = std::clamp(static_cast<int>(expected_side_px / 20), 1, 4);
  Grid g{win, step, step / 2, (win.x1 - win.x0) / step, (win.y1 - win.y0) / step};
  if (g.gw < 3 || g.gh < 3) return set_reason(out, "search window too small"), false;
  threshold_and_label(img, g, test, nullptr, cfg.thesis_morphology, ws, blob, other, &window_blobs(), 2);
  if (blob.count < 6) return set_reason(out, "no blob in the search window (%.0f samples)", blob.count), false;
  const bool touches = blob.i0 == 0 || blob.j0 == 0 || blob.i1 == g.gw - 1 || blob.j1 == g.gh - 1;
  if (touches) {
    const bool at_image_border = (blob.i0 == 0 && win.x0 == 0) || (blob.j0 == 0 && win.y0 == 0) ||
                                 (blob.i1 == g.gw - 1 && g.px(g.gw - 1) + step >= W) ||
                                 (blob.j1 == g.gh - 1 && g.py(g.gh - 1) + step >= H);
    if (at_image_border) return set_reason(out, "square touches the image border"), false;
    if (!candidate) return set_reason(out, "square leaves the tracking window"), false;
  }
  other = largest_adjacent(blob, window_blobs());
  if (split_blob(blob, other, cfg.max_split_ratio))
    return set_reason(out, "blob split in parts (occluded?): second part %.0f%% of the largest", 100.0 * other.count / blob.count), false;
  // Boundary samples → convex hull → quadrilateral.
  ws.pts.clear();
  const int lab = ws.label[static_cast<size_t>(blob.seed)];
  for (int j = blob.j0; j <= blob.j1; ++j)
    for (int i = blob.i0; i <= blob.i1; ++i) {
      const size_t s = static_cast<size_t>(j) * g.gw + i;
      if (ws.label[s] != lab) continue;
      const bool edge = i == 0 || j == 0 || i == g.gw - 1 || j == g.gh - 1 || ws.label[s - 1] != lab ||
                        ws.label[s + 1] != lab || ws.label[s - g.gw] != lab || ws.label[s + g.gw] != lab;
      if (edge) ws.pts.emplace_back(g.px(i), g.py(j));
    }
  cv::convexHull(ws.pts, ws.hull, false, true);
  double perim = 0;
  const double hull_area = polygon_area(ws.hull, &perim);
  // Lattice points of the hull (Pick: area + boundary/2 + 1), against the blob's samples
  // with its holes filled: sensor noise punches pixels out of the colour range inside a
  // marker, which is not a concavity.
  const double lattice = hull_area / (step * step) + perim / (2.0 * step) + 1.0;
  const double solidity = (blob.count + count_holes(ws, g, blob, lab)) / lattice;
  std::array<Vec2, 4> quad;
  const bool have_quad = quad_from_hull(ws.hull, quad);
  // A small blob under the operator's click: noise and blur ragged its outline, so the
  // outline's shape is no test of it; its pixels are (the pixel fit and the square fit).
  double quad_min_side = 1e9;
  for (int k = 0; have_quad && k < 4; ++k) quad_min_side = std::min(quad_min_side, (quad[(k + 1) % 4] - quad[k]).norm());
  const bool small_clicked = have_quad && cfg.refinement == CornerRefinement::kEdgeLines &&
                             cfg.pixel_fit_max_side_px > 0 && quad_min_side <= cfg.pixel_fit_max_side_px &&
                             cfg.click_px && near_quad(quad, *cfg.click_px, 2.0 + step);
  bool ragged = false;
  if (solidity < cfg.min_solidity) {
    if (!small_clicked) return set_reason(out, "blob not convex (solidity %.2f < %.2f)", solidity, cfg.min_solidity), false;
    ragged = true;
  }
  if (!have_quad) return set_reason(out, "blob has no quadrilateral outline"), false;
  // The sampling lattice may miss the last pixels before the border: a corner within a
  // step of it may be cut off.
  for (const Vec2& c : quad) {
    const double m = step + cfg.border_margin_px;
    if (c.x() < m || c.y() < m || c.x() > W - 1 - m || c.y() > H - 1 - m)
      return set_reason(out, "square touches the image border"), false;
  }
  const double quad_area = polygon_area(quad);
  // Hull vertices sit on the sampling lattice: corners are cut by up to ~step px, so the
  // 4-corner quad loses ~step/side of the hull's area even for a perfect square.
  const double min_ratio = cfg.min_quad_hull_ratio - 1.5 * step / std::sqrt(std::max(hull_area, 1.0));
  if (hull_area <= 0 || quad_area / hull_area < min_ratio) {
    if (!small_clicked)
      return set_reason(out, "blob not quadrilateral (4-corner area %.0f%% of its hull)", 100.0 * quad_area / std::max(hull_area, 1.0)), false;
    ragged = true;
  }
  tm.t_segment += us_since(t0);
  t0 = Clock::now();

  const Vec3 c_in(blob.sb / blob.count, blob.sg / blob.count, blob.sr / blob.count);
  return finish(img, cam, cfg, ws, quad, c_in, true, step, pred, out, tm, ragged);
}

double quad_area_px(const std::array<Vec2, 4>& q) { return std::abs(polygon_area(q)); }

// Full-frame search: every same-colour blob large enough is a candidate (largest first, at
// most cfg.max_candidates); each is segmented and checked on its own, and the square is
// chosen among those that pass: the one under the operator's click, else the one nearest
// the previous detection, else the only one, else the largest if it is clearly larger
// (cfg.min_candidate_area_ratio); otherwise LOST (ambiguous candidates).
bool detect_full(const cv::Mat& img, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg, MarkerWorkspace& ws,
                 const HsvTest& test, const std::array<Vec2, 4>* pred, MarkerDetection& out, Attempt& tm) {
  const int W = img.cols, H = img.rows;
  const auto t0 = Clock::now();
  const Window full{0, 0, W, H};
  Grid g{full, cfg.find_step_px, cfg.find_step_px / 2, W / cfg.find_step_px, H / cfg.find_step_px};
  Blob blob, other;
  threshold_and_label(img, g, test, ws.lut.data(), false, ws, blob, other, &frame_blobs(), 1);
  tm.t_find += us_since(t0);
  if (blob.count == 0) return set_reason(out, "no pixels in the HSV range"), false;
  if (blob.count < cfg.min_blob_samples)
    return set_reason(out, "largest blob too small (%.0f samples < %.0f)", blob.count, cfg.min_blob_samples), false;
  const std::vector<Blob>& all = frame_blobs();  // segment_in uses window_blobs()
  // Cheap filters first: a blob reaching the image border cannot be a whole square, and a
  // square fills at least a third of its bounding box at any rotation and tilt to 60°.
  std::vector<Blob> cands;
  int at_border = 0, sparse = 0;
  for (const Blob& b : all) {
    if (b.count < cfg.min_blob_samples) continue;
    if (b.i0 == 0 || b.j0 == 0 || b.i1 == g.gw - 1 || b.j1 == g.gh - 1) {
      ++at_border;
      continue;
    }
    if (b.count < 0.3 * (b.i1 - b.i0 + 1) * (b.j1 - b.j0 + 1)) {
      ++sparse;
      continue;
    }
    cands.push_back(b);
  }
  if (cands.empty()) {
    if (at_border > 0) return set_reason(out, "square touches the image border"), false;
    return set_reason(out, "no compact blob (%.0f sparse)", sparse), false;
  }
  // The blob under the operator's click is tried first, whatever its size; then the
  // others, largest first, up to cfg.max_candidates in all.
  auto under_click = [&](const Blob& b) {
    return cfg.click_px && cfg.click_px->x() >= g.px(b.i0) - g.step && cfg.click_px->x() <= g.px(b.i1) + g.step &&
           cfg.click_px->y() >= g.py(b.j0) - g.step && cfg.click_px->y() <= g.py(b.j1) + g.step;
  };
  std::sort(cands.begin(), cands.end(), [&](const Blob& a, const Blob& b) {
    const bool ca = under_click(a), cb = under_click(b);
    return ca != cb ? ca : a.count > b.count;
  });
  if (static_cast<int>(cands.size()) > cfg.max_candidates) cands.resize(static_cast<size_t>(cfg.max_candidates));
  struct Passed {
    MarkerDetection d;
    double area = 0;
  };
  std::vector<Passed> passed;
  std::string first_reason, click_reason;
  MarkerDetection trial;
  for (size_t c = 0; c < cands.size(); ++c) {
    const Blob& b = cands[c];
    const bool clicked = under_click(b);
    const Blob adj = largest_adjacent(b, all);
    if (split_blob(b, adj, cfg.max_split_ratio)) {
      set_reason(trial, "blob split in parts (occluded?): second part %.0f%% of the largest", 100.0 * adj.count / b.count);
    } else {
      const int m = cfg.find_step_px + 2;
      const Window win{std::max(0, g.px(b.i0) - m), std::max(0, g.py(b.j0) - m), std::min(W, g.px(b.i1) + m + 1),
                       std::min(H, g.py(b.j1) + m + 1)};
      const double expected = std::min(win.x1 - win.x0, win.y1 - win.y0);
      trial.lost_reason.clear();
      if (segment_in(img, cam, cfg, ws, test, win, true, expected, pred, trial, tm)) {
        passed.push_back({trial, quad_area_px(trial.corners_px)});
        continue;
      }
    }
    if (c == 0) first_reason = trial.lost_reason;
    if (clicked && click_reason.empty()) click_reason = trial.lost_reason;
  }
  if (passed.empty()) {
    out.lost_reason = !click_reason.empty() ? click_reason : first_reason.empty() ? trial.lost_reason : first_reason;
    if (cands.size() > 1) out.lost_reason += " (and " + std::to_string(cands.size() - 1) + " other candidates failed)";
    return false;
  }
  int chosen = -1;
  if (cfg.click_px) {
    for (size_t k = 0; k < passed.size(); ++k)
      if (near_quad(passed[k].d.corners_px, *cfg.click_px, 0.0)) chosen = static_cast<int>(k);
    if (chosen < 0) {
      out.lost_reason = "no square at the operator's click (" + std::to_string(passed.size()) + " elsewhere)";
      if (!click_reason.empty()) out.lost_reason += ": the clicked one: " + click_reason;
      return false;
    }
  } else if (pred) {
    double best = 1e300;
    for (size_t k = 0; k < passed.size(); ++k) {
      const Vec2 c = (passed[k].d.corners_px[0] + passed[k].d.corners_px[2]) / 2;
      const double e = (c - ((*pred)[0] + (*pred)[2]) / 2).norm();
      if (e < best) best = e, chosen = static_cast<int>(k);
    }
  } else {
    std::sort(passed.begin(), passed.end(), [](const Passed& a, const Passed& b) { return a.area > b.area; });
    if (passed.size() == 1 || passed[0].area >= cfg.min_candidate_area_ratio * passed[1].area) {
      chosen = 0;
    } else {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%zu candidate squares of similar size (areas %.0f and %.0f px): click one",
                    passed.size(), passed[0].area, passed[1].area);
      out.lost_reason = buf;
      return false;
    }
  }
  out = passed[static_cast<size_t>(chosen)].d;
  out.candidates = static_cast<int>(passed.size());
  return true;
}

}  // namespace

std::string MarkerDetectorConfig::validate() const {
  std::ostringstream err;
  const std::string h = hsv.validate();
  if (!h.empty()) err << "hsv: " << h << "; ";
  if (!(marker_side_m > 0)) err << "marker_side_m: expected > 0, got " << marker_side_m << "; ";
  if (find_step_px < 1 || find_step_px > 16) err << "find_step_px: expected 1..16, got " << find_step_px << "; ";
  if (!(min_side_px >= 4)) err << "min_side_px: expected >= 4, got " << min_side_px << "; ";
  if (!(pixel_fit_max_sigma_px > 0)) err << "pixel_fit_max_sigma_px: expected > 0, got " << pixel_fit_max_sigma_px << "; ";
  if (!(pixel_fit_min_width_px >= 0)) err << "pixel_fit_min_width_px: expected >= 0, got " << pixel_fit_min_width_px << "; ";
  if (!(small_square_sigma_px >= 0)) err << "small_square_sigma_px: expected >= 0, got " << small_square_sigma_px << "; ";
  if (!(pixel_fit_sigma_px >= 0)) err << "pixel_fit_sigma_px: expected >= 0, got " << pixel_fit_sigma_px << "; ";
  if (!(pixel_fit_max_side_px >= 0)) err << "pixel_fit_max_side_px: expected >= 0 (0 = off), got " << pixel_fit_max_side_px << "; ";
  if (!(roi_margin_frac >= 0) || !(roi_margin_min_px >= 0))
    err << "roi_margin_frac/roi_margin_min_px: expected >= 0, got " << roi_margin_frac << ", " << roi_margin_min_px << "; ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

bool hsv_in_range(std::uint8_t b, std::uint8_t g, std::uint8_t r, const HsvRange& range) {
  const std::uint8_t p[3] = {b, g, r};
  return pass(p, make_test(range));
}

int first_label_index(const std::array<Vec2, 4>& c) {
  const Vec2 centre = (c[0] + c[1] + c[2] + c[3]) / 4;
  int best = 0;
  double bs = -1e300;
  for (int k = 0; k < 4; ++k) {
    const Vec2 d = (c[k] - centre).normalized();
    const double s = -(d.x() + d.y());  // projection on the up-left diagonal (image y down)
    if (s > bs) bs = s, best = k;
  }
  return best;
}

void detect_marker(const cv::Mat& bgr, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg,
                   MarkerWorkspace& ws, MarkerDetection& out) {
  const auto t_start = Clock::now();
  if (bgr.type() != CV_8UC3 || bgr.empty())
    throw std::invalid_argument("detect_marker: expected a non-empty CV_8UC3 image, got type " + std::to_string(bgr.type()));
  if (bgr.cols != cam.width || bgr.rows != cam.height)
    throw std::invalid_argument("detect_marker: image is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                " but the calibration is " + std::to_string(cam.width) + "x" + std::to_string(cam.height));
  const std::string err = cfg.validate();
  if (!err.empty()) throw std::invalid_argument("detect_marker: invalid config: " + err);
  out.found = false;
  out.tracked = false;
  out.lost_reason.clear();
  out.stage_times.clear();
  out.reprojection_rms_px = 0;
  out.ambiguity_ratio = 0;
  out.edge_fit_rms_px = 0;
  out.pixel_fit = false;
  out.square_fit_ratio = 0;
  out.candidates = 0;
  out.pose_ambiguous = false;
  out.X_CO_alternative = Pose::Identity();
  out.alternative_rms_px = 0;
  out.alternative_angle_deg = 0;
  out.covariance.setZero();
  out.X_CO = Pose::Identity();
  out.corners_px.fill(Vec2::Zero());
  out.centre_px.setZero();
  const HsvTest test = make_test(cfg.hsv);
  const HsvRange& h = cfg.hsv;
  const HsvRange& l = ws.lut_range;
  if (ws.lut.size() != 32768 || h.hue_min != l.hue_min || h.hue_max != l.hue_max || h.sat_min != l.sat_min ||
      h.sat_max != l.sat_max || h.val_min != l.val_min || h.val_max != l.val_max) {
    // 32³ colour table for the decimated full-frame search (cell centres; the exact test is
    // used everywhere else). Rebuilt only when the range changes (~0.3 ms).
    ws.lut.resize(32768);
    for (int b = 0; b < 32; ++b)
      for (int g = 0; g < 32; ++g)
        for (int r = 0; r < 32; ++r) {
          const std::uint8_t p[3] = {static_cast<std::uint8_t>(b * 8 + 4), static_cast<std::uint8_t>(g * 8 + 4),
                                     static_cast<std::uint8_t>(r * 8 + 4)};
          ws.lut[static_cast<size_t>((b << 10) | (g << 5) | r)] = pass(p, test) ? 1 : 0;
        }
    ws.lut_range = h;
  }
  Attempt tm;
  bool ok = false;
  if (cfg.tracking && ws.have_prev) {
    std::array<Vec2, 4> pred = ws.prev_corners;
    if (ws.have_prev2)
      for (int k = 0; k < 4; ++k) pred[k] += ws.prev_corners[k] - ws.prev2_corners[k];
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9, side = 0;
    for (int k = 0; k < 4; ++k) {
      x0 = std::min({x0, pred[k].x(), ws.prev_corners[k].x()});
      y0 = std::min({y0, pred[k].y(), ws.prev_corners[k].y()});
      x1 = std::max({x1, pred[k].x(), ws.prev_corners[k].x()});
      y1 = std::max({y1, pred[k].y(), ws.prev_corners[k].y()});
      side = std::max(side, (pred[(k + 1) % 4] - pred[k]).norm());
    }
    const double m = std::max(cfg.roi_margin_min_px, cfg.roi_margin_frac * side);
    Window win{std::max(0, static_cast<int>(x0 - m)), std::max(0, static_cast<int>(y0 - m)),
               std::min(cam.width, static_cast<int>(x1 + m) + 1), std::min(cam.height, static_cast<int>(y1 + m) + 1)};
    ok = track_fast(bgr, cam, cfg, ws, test, pred, out, tm);
    out.tracked = ok;
    if (!ok && win.x1 - win.x0 > 8 && win.y1 - win.y0 > 8) {
      double min_side = 1e9;
      for (int k = 0; k < 4; ++k) min_side = std::min(min_side, (pred[(k + 1) % 4] - pred[k]).norm());
      ok = segment_in(bgr, cam, cfg, ws, test, win, false, min_side, &pred, out, tm);
      out.tracked = ok;
    }
  }
  if (!ok) {
    const bool had_prev = cfg.tracking && ws.have_prev;
    std::array<Vec2, 4> prev = ws.prev_corners;
    ok = detect_full(bgr, cam, cfg, ws, test, had_prev ? &prev : nullptr, out, tm);
  }
  if (ok) {
    ws.prev2_corners = ws.prev_corners;
    ws.have_prev2 = ws.have_prev;
    ws.prev_corners = out.corners_px;
    ws.prev_X_CO = out.X_CO;
    ws.prev_ambiguous = out.pose_ambiguous;
    ws.have_prev = true;
  } else {
    ws.reset_tracking();
  }
  out.stage_times.emplace_back("find", tm.t_find);
  out.stage_times.emplace_back("segment", tm.t_segment);
  out.stage_times.emplace_back("corners", tm.t_corners);
  out.stage_times.emplace_back("refine", tm.t_refine);
  out.stage_times.emplace_back("pose", tm.t_pose);
  out.stage_times.emplace_back("total", us_since(t_start));
}

MarkerDetection detect_marker(const cv::Mat& bgr, const CameraIntrinsics& cam, const MarkerDetectorConfig& cfg,
                              MarkerWorkspace& ws) {
  MarkerDetection d;
  detect_marker(bgr, cam, cfg, ws, d);
  return d;
}

}  // namespace vgrasp::vision

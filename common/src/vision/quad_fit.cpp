#include "vgrasp/vision/quad_fit.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace vgrasp::vision {
namespace {

using Vec2 = Eigen::Vector2d;
// Parameters: 4 corners (8), the surround's level, the contrast, and one blur per pair of
// opposite edges (motion blur widens the edges across its direction more than those along
// it; opposite edges of a small square's image are nearly parallel).
constexpr int kParams = 12;
using VecP = Eigen::Matrix<double, kParams, 1>;
using MatP = Eigen::Matrix<double, kParams, kParams>;

constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kInvSqrt2Pi = 0.39894228040143267794;

struct Sample {
  double x, y, v;
  double prior_w;  // 0 near a corner (the product model's bias lives there), else 1
};

// Signed distance of p from the edge c0 → c1 (positive inside a clockwise, y-down polygon)
// and its derivatives with respect to c0 and c1.
struct EdgeDistance {
  double s;
  Vec2 d_c0, d_c1;
};

EdgeDistance edge_distance(const Vec2& c0, const Vec2& c1, const Vec2& p) {
  const Vec2 e = c1 - c0, u = p - c0;
  const double L2 = e.squaredNorm(), L = std::sqrt(L2);
  const Vec2 n(-e.y() / L, e.x() / L);  // inward normal
  EdgeDistance r;
  r.s = n.dot(u);
  const Vec2 ds_de = Vec2(u.y(), -u.x()) / L - r.s * e / L2;
  r.d_c1 = ds_de;
  r.d_c0 = -ds_de - n;
  return r;
}

struct Params {
  std::array<Vec2, 4> c;
  double a = 0, b = 0;
  std::array<double, 2> sigma{1, 1};  ///< edges 0 and 2, edges 1 and 3
  VecP vec() const {
    VecP t;
    for (int k = 0; k < 4; ++k) t.segment<2>(2 * k) = c[static_cast<std::size_t>(k)];
    t(8) = a, t(9) = b, t(10) = sigma[0], t(11) = sigma[1];
    return t;
  }
  static Params from(const VecP& t) {
    Params p;
    for (int k = 0; k < 4; ++k) p.c[static_cast<std::size_t>(k)] = t.segment<2>(2 * k);
    p.a = t(8), p.b = t(9), p.sigma = {t(10), t(11)};
    return p;
  }
};

// Model value and (optionally) its gradient over the parameters at one pixel.
double model(const Params& P, const Vec2& p, VecP* grad) {
  std::array<EdgeDistance, 4> ed;
  std::array<double, 4> Phi{}, phi{};
  for (int k = 0; k < 4; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    ed[i] = edge_distance(P.c[i], P.c[(i + 1) % 4], p);
    const double z = ed[i].s / P.sigma[i % 2];
    if (z > 7) {  // far inside this edge: its profile is flat
      Phi[i] = 1, phi[i] = 0;
    } else {
      Phi[i] = 0.5 * std::erfc(-z * kInvSqrt2);
      phi[i] = kInvSqrt2Pi * std::exp(-0.5 * z * z);
    }
  }
  const double prod = Phi[0] * Phi[1] * Phi[2] * Phi[3];
  if (grad) {
    grad->setZero();
    for (int k = 0; k < 4; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      double others = 1;
      for (std::size_t j = 0; j < 4; ++j)
        if (j != i) others *= Phi[j];
      const double sg = P.sigma[i % 2];
      const double dm_ds = P.b * others * phi[i] / sg;  // ∂m/∂s_k
      grad->segment<2>(2 * k) += dm_ds * ed[i].d_c0;
      grad->segment<2>(2 * ((k + 1) % 4)) += dm_ds * ed[i].d_c1;
      (*grad)(10 + static_cast<int>(i % 2)) += -dm_ds * ed[i].s / sg;
    }
    (*grad)(8) = 1;
    (*grad)(9) = prod;
  }
  return P.a + P.b * prod;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

bool convex_clockwise(const std::array<Vec2, 4>& c) {
  for (std::size_t k = 0; k < 4; ++k) {
    const Vec2 e0 = c[(k + 1) % 4] - c[k], e1 = c[(k + 2) % 4] - c[(k + 1) % 4];
    if (e0.x() * e1.y() - e0.y() * e1.x() <= 0) return false;
  }
  return true;
}

}  // namespace

namespace {

QuadFitResult fit_once(const cv::Mat& channel, const Vec2& origin, const std::array<Vec2, 4>& init,
                       const QuadFitOptions& opt, double band_px, double exclusion_px, double sigma_init_px) {
  QuadFitResult res;
  res.corners = init;
  if (channel.type() != CV_32FC1) return res.failure = "channel is not one float channel", res;
  if (!convex_clockwise(init)) return res.failure = "initial quadrilateral not convex and clockwise", res;
  // Pixels within the band outside the initial quad (and all inside).
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& c : init) x0 = std::min(x0, c.x()), y0 = std::min(y0, c.y()), x1 = std::max(x1, c.x()), y1 = std::max(y1, c.y());
  const double m = band_px + 1;
  const int ix0 = static_cast<int>(std::floor(x0 - m - origin.x())), iy0 = static_cast<int>(std::floor(y0 - m - origin.y()));
  const int ix1 = static_cast<int>(std::ceil(x1 + m - origin.x())), iy1 = static_cast<int>(std::ceil(y1 + m - origin.y()));
  if (ix0 < 0 || iy0 < 0 || ix1 >= channel.cols || iy1 >= channel.rows) return res.failure = "window leaves the image", res;
  std::vector<Sample> px;
  std::vector<double> outside, inside;
  for (int y = iy0; y <= iy1; ++y) {
    const float* row = channel.ptr<float>(y);
    for (int x = ix0; x <= ix1; ++x) {
      const Vec2 p(x + origin.x(), y + origin.y());
      double smin = 1e300;
      for (std::size_t k = 0; k < 4; ++k) smin = std::min(smin, edge_distance(init[k], init[(k + 1) % 4], p).s);
      if (smin < -band_px) continue;
      double dc = 1e300;
      for (const auto& c : init) dc = std::min(dc, (p - c).norm());
      px.push_back({p.x(), p.y(), row[x], dc < exclusion_px ? 0.0 : 1.0});
      if (smin < -1.5) outside.push_back(row[x]);
      else if (smin > 1.0) inside.push_back(row[x]);
    }
  }
  res.pixels = static_cast<int>(px.size());
  if (px.size() < 40 || outside.size() < 10) return res.failure = "too few pixels around the quadrilateral", res;
  if (inside.size() < 3) {  // a thin quad: its brightest pixels are the best guess of the inside level
    inside.clear();
    std::vector<double> all;
    for (const auto& s : px) all.push_back(s.v);
    std::sort(all.begin(), all.end());
    inside.assign(all.end() - std::min<std::ptrdiff_t>(5, static_cast<std::ptrdiff_t>(all.size())), all.end());
  }
  Params P;
  P.c = init;
  P.a = median_of(outside);
  P.b = median_of(inside) - P.a;
  P.sigma = {sigma_init_px, sigma_init_px};
  if (P.b <= 0) return res.failure = "no contrast between the quadrilateral and its surround", res;

  const std::size_t N = px.size();
  std::vector<double> r(N), w(N);
  for (std::size_t i = 0; i < N; ++i) w[i] = px[i].prior_w;
  std::vector<VecP> J(N);
  auto evaluate = [&](const Params& Q, bool with_grad) {
    double cost = 0;
    for (std::size_t i = 0; i < N; ++i) {
      r[i] = px[i].v - model(Q, Vec2(px[i].x, px[i].y), with_grad ? &J[i] : nullptr);
      cost += w[i] * r[i] * r[i];
    }
    return cost;
  };
  auto reweight = [&]() {
    std::vector<double> ar;
    for (std::size_t i = 0; i < N; ++i)
      if (px[i].prior_w > 0) ar.push_back(std::abs(r[i]));
    std::vector<double> abs_r(N);
    for (std::size_t i = 0; i < N; ++i) abs_r[i] = std::abs(r[i]);
    const double scale = std::max(1.4826 * median_of(ar), 1e-3 * std::abs(P.b));
    for (std::size_t i = 0; i < N; ++i) {
      const double t = opt.huber_k * scale;
      w[i] = px[i].prior_w * (abs_r[i] <= t ? 1.0 : t / abs_r[i]);
    }
  };
  double lambda = 1e-3;
  int it = 0;
  double cost = 0;
  for (; it < opt.max_iterations; ++it) {
    evaluate(P, true);
    reweight();
    cost = 0;
    for (std::size_t i = 0; i < N; ++i) cost += w[i] * r[i] * r[i];
    MatP H = MatP::Zero();
    VecP g = VecP::Zero();
    for (std::size_t i = 0; i < N; ++i) {
      if (w[i] == 0) continue;
      H.selfadjointView<Eigen::Lower>().rankUpdate(J[i], w[i]);
      g += w[i] * r[i] * J[i];
    }
    H = H.selfadjointView<Eigen::Lower>();
    bool stepped = false;
    double max_move = 0;
    for (int tries = 0; tries < 8 && !stepped; ++tries) {
      MatP A = H;
      A.diagonal() += lambda * H.diagonal().cwiseMax(1e-9);
      const VecP delta = A.ldlt().solve(g);
      VecP t = P.vec() + delta;
      for (int j : {10, 11}) t(j) = std::clamp(t(j), opt.sigma_min_px, opt.sigma_max_px);
      Params Q = Params::from(t);
      if (!convex_clockwise(Q.c) || Q.b <= 0) {
        lambda *= 4;
        continue;
      }
      const double c_new = evaluate(Q, false);
      if (c_new < cost) {
        for (int k = 0; k < 4; ++k) max_move = std::max(max_move, delta.segment<2>(2 * k).norm());
        P = Q;
        lambda = std::max(lambda / 3, 1e-7);
        stepped = true;
      } else {
        lambda *= 4;
      }
    }
    if (!stepped || max_move < 1e-3) break;
  }
  // The final point's residuals, weights and Jacobian for the covariance.
  evaluate(P, true);
  reweight();
  cost = 0;
  for (std::size_t i = 0; i < N; ++i) cost += w[i] * r[i] * r[i];
  res.iterations = it + 1;
  res.corners = P.c;
  res.level_out = P.a;
  res.contrast = P.b;
  res.sigma_px = {P.sigma[0], P.sigma[1]};
  MatP H = MatP::Zero();
  double W = 0;
  for (std::size_t i = 0; i < N; ++i) {
    H.selfadjointView<Eigen::Lower>().rankUpdate(J[i], w[i]);
    W += w[i];
  }
  H = H.selfadjointView<Eigen::Lower>();
  const double dof = std::max(1.0, W - kParams);
  const double s2 = cost / dof;
  res.residual_rms = std::sqrt(cost / std::max(W, 1.0));
  Eigen::FullPivLU<MatP> lu(H);
  if (!lu.isInvertible()) return res.failure = "corners not determined by the pixels", res;
  res.covariance = s2 * lu.inverse().topLeftCorner<8, 8>();
  res.ok = true;
  return res;
}

}  // namespace

QuadFitResult fit_quad_to_pixels(const cv::Mat& channel, const Vec2& origin, const std::array<Vec2, 4>& init,
                                 const QuadFitOptions& opt) {
  QuadFitResult res = fit_once(channel, origin, init, opt, opt.band_px, opt.corner_exclusion_px, opt.sigma_init_px);
  for (int pass = 1; pass < opt.passes && res.ok; ++pass) {
    // The band and the corners' exclusion grow with the blur the previous pass found.
    const double blur = std::max(res.sigma_px[0], res.sigma_px[1]);
    const int iterations = res.iterations;
    res = fit_once(channel, origin, res.corners, opt, std::clamp(opt.band_sigmas * blur, opt.band_px, opt.band_max_px),
                   std::max(opt.corner_exclusion_px, opt.corner_exclusion_sigmas * blur), blur);
    res.iterations += iterations;
  }
  return res;
}

}  // namespace vgrasp::vision

#include "vgrasp/control/walking.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace vgrasp::control {
namespace {

void require(bool ok, const char* key, double value, const char* what, std::string& errors) {
  if (ok) return;
  std::ostringstream s;
  s << "\n  walking." << key << ": " << what << ", got " << value;
  errors += s.str();
}

Pose foot_pose(const PathMap& path, double s, double l, double z) {
  Pose X = Pose::Identity();
  const double psi = path.heading(s);
  X.linear() = Eigen::AngleAxisd(psi, Vec3::UnitZ()).toRotationMatrix();
  const Vec2 p = path.position(s, l);
  X.translation() = Vec3(p.x(), p.y(), z);
  return X;
}

double yaw_of(const Pose& X) { return std::atan2(X.linear()(1, 0), X.linear()(0, 0)); }

// Bounded solution of c - c_dd / w^2 = d on a uniform grid (d linear between samples,
// constant beyond both ends): c = (w/2) int e^{-w|t-s|} d(s) ds = (w/2)(F + G), with the
// causal part F and the anti-causal part G computed by exact recursive passes.
void lipm_bounded_response(const std::vector<Vec2>& d, double w, double dt, std::vector<Vec2>& c,
                           std::vector<Vec2>& cd, std::vector<Vec2>& cdd) {
  const std::size_t n = d.size();
  std::vector<Vec2> F(n), G(n);
  const double E = std::exp(-w * dt);
  const double I0 = (1 - E) / w, I1 = dt / w - (1 - E) / (w * w), J1 = (1 - E * (1 + w * dt)) / (w * w);
  F[0] = d[0] / w;
  for (std::size_t k = 0; k + 1 < n; ++k) F[k + 1] = E * F[k] + I0 * d[k] + I1 * ((d[k + 1] - d[k]) / dt);
  G[n - 1] = d[n - 1] / w;
  for (std::size_t k = n - 1; k-- > 0;) G[k] = E * G[k + 1] + I0 * d[k] + J1 * ((d[k + 1] - d[k]) / dt);
  c.resize(n);
  cd.resize(n);
  cdd.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    c[k] = 0.5 * w * (F[k] + G[k]);
    cd[k] = 0.5 * w * w * (G[k] - F[k]);
    cdd[k] = w * w * (c[k] - d[k]);
  }
}

}  // namespace

void WalkingParams::validate() const {
  std::string e;
  require(com_height_m > 0, "com_height_m", com_height_m, "must be > 0", e);
  require(gravity_m_s2 > 0, "gravity_m_s2", gravity_m_s2, "must be > 0", e);
  require(step_length_m >= 0, "step_length_m", step_length_m, "must be >= 0", e);
  require(foot_lateral_m > 0, "foot_lateral_m", foot_lateral_m, "must be > 0", e);
  require(step_period_s > 0, "step_period_s", step_period_s, "must be > 0", e);
  require(double_support_s >= 0 && double_support_s < step_period_s, "double_support_s", double_support_s,
          "must be in [0, step_period_s)", e);
  require(zmp_forward_m >= 0, "zmp_forward_m", zmp_forward_m, "must be >= 0", e);
  require(step_height_m >= 0, "step_height_m", step_height_m, "must be >= 0", e);
  require(start_time_s > 0, "start_time_s", start_time_s, "must be > 0", e);
  require(stop_time_s > 0, "stop_time_s", stop_time_s, "must be > 0", e);
  require(standing_before_s >= 0, "standing_before_s", standing_before_s, "must be >= 0", e);
  require(standing_after_s >= 0, "standing_after_s", standing_after_s, "must be >= 0", e);
  require(dt_s > 0 && dt_s <= 0.05, "dt_s", dt_s, "must be in (0, 0.05]", e);
  if (!e.empty()) throw std::invalid_argument("invalid walking parameters:" + e);
}

double arc_path_length(int swings, double step_length_m) { return (swings - 1) * step_length_m; }

double arc_total_turn(int swings, double step_length_m, double turn_radius_m) {
  return arc_path_length(swings, step_length_m) / turn_radius_m;
}

double turn_radius_through(const Vec2& p) {
  if (std::abs(p.y()) < 1e-12) return std::numeric_limits<double>::infinity();
  return -p.squaredNorm() / (2.0 * p.y());
}

double arc_length_to(const Vec2& p) {
  if (std::abs(p.y()) < 1e-12) return p.x();
  const double central = 2.0 * std::atan2(std::abs(p.y()), p.x());  // twice the tangent-chord angle
  return std::abs(turn_radius_through(p)) * central;
}

// ---------------------------------------------------------------------------------------
// PathMap

PathMap::PathMap() : PathMap(std::vector<PathSegment>{}) {}

PathMap::PathMap(std::vector<PathSegment> segments) {
  double s0 = 0.0, psi = 0.0;
  Vec2 p = Vec2::Zero();
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const PathSegment& g = segments[i];
    if (!(g.length_m > 0) || g.turn_radius_m == 0.0 || std::isnan(g.turn_radius_m)) {
      throw std::invalid_argument("path segment " + std::to_string(i) + ": need length_m > 0 and turn_radius_m != 0, got " +
                                  std::to_string(g.length_m) + " and " + std::to_string(g.turn_radius_m));
    }
    const double kappa = std::isinf(g.turn_radius_m) ? 0.0 : -1.0 / g.turn_radius_m;  // r_c > 0: right turn
    segs_.push_back(Seg{s0, g.length_m, kappa, psi, p});
    if (std::isinf(g.length_m)) return;
    const double L = g.length_m;
    if (kappa == 0.0) {
      p += L * Vec2(std::cos(psi), std::sin(psi));
    } else {
      p += Vec2(std::sin(psi + kappa * L) - std::sin(psi), std::cos(psi) - std::cos(psi + kappa * L)) / kappa;
    }
    psi += kappa * L;
    s0 += L;
  }
  segs_.push_back(Seg{s0, std::numeric_limits<double>::infinity(), 0.0, psi, p});  // straight on
}

PathMap PathMap::arc(double turn_radius_m) { return PathMap({PathSegment{std::numeric_limits<double>::infinity(), turn_radius_m}}); }

const PathMap::Seg& PathMap::find(double s) const {
  std::size_t i = 0;
  while (i + 1 < segs_.size() && s >= segs_[i + 1].s0) ++i;
  return segs_[i];
}

double PathMap::heading(double s) const {
  const Seg& g = find(s);
  return g.psi0 + g.kappa * (s - g.s0);
}

Vec2 PathMap::position(double s, double l) const {
  Vec2 p, v, a;
  map(s, l, 0, 0, 0, 0, p, v, a);
  return p;
}

void PathMap::map(double s, double l, double s_d, double l_d, double s_dd, double l_dd, Vec2& p, Vec2& v,
                  Vec2& a) const {
  const Seg& g = find(s);
  const double sig = s - g.s0, k = g.kappa;
  const double psi = g.psi0 + k * sig;
  const double c = std::cos(psi), sn = std::sin(psi);
  Vec2 P;
  if (k == 0.0) {
    P = g.p0 + sig * Vec2(std::cos(g.psi0), std::sin(g.psi0));
  } else {
    P = g.p0 + Vec2(sn - std::sin(g.psi0), std::cos(g.psi0) - c) / k;
  }
  const Vec2 T(c, sn), N(-sn, c);
  p = P + l * N;
  v = s_d * (1 - k * l) * T + l_d * N;
  a = (s_dd * (1 - k * l) - 2 * k * s_d * l_d) * T + (l_dd + k * s_d * s_d * (1 - k * l)) * N;
}

// ---------------------------------------------------------------------------------------
// Piecewise-linear keyframes

Vec2 PiecewiseLinear2::eval(double time, std::size_t& hint, Vec2* slope) const {
  const std::size_t n = t.size();
  if (n == 0) return Vec2::Zero();
  if (hint >= n) hint = 0;
  if (time < t[hint]) hint = 0;
  while (hint + 1 < n && time >= t[hint + 1]) ++hint;
  if (time <= t[0] || hint + 1 >= n) {
    if (slope) slope->setZero();
    return time <= t[0] ? v[0] : v[n - 1];
  }
  const double h = t[hint + 1] - t[hint];
  const Vec2 m = h > 0 ? Vec2((v[hint + 1] - v[hint]) / h) : Vec2(Vec2::Zero());
  if (slope) *slope = m;
  return v[hint] + m * (time - t[hint]);
}

// ---------------------------------------------------------------------------------------
// Plan

FootstepPlan make_footstep_plan(const WalkingParams& P, int swings, const PathMap& path) {
  P.validate();
  if (swings < 2) throw std::invalid_argument("footstep plan: need at least 2 swings, got " + std::to_string(swings));
  FootstepPlan plan;
  plan.params = P;
  plan.path = path;
  plan.swings = swings;
  const double T = P.step_period_s, tau = P.double_support_s, b = P.zmp_forward_m, A = P.foot_lateral_m,
               B = P.step_length_m;
  auto& kt = plan.zmp_path.t;
  auto& kv = plan.zmp_path.v;
  auto key = [&](double t, double s, double l) {
    kt.push_back(t);
    kv.push_back(Vec2(s, l));
  };
  key(0.0, 0.0, 0.0);
  const double ts = P.standing_before_s;
  key(ts, 0.0, 0.0);
  // Step 1: start double support (centre -> rear of the left sole), then single support on the left.
  key(ts + P.start_time_s, -0.5 * b, A);
  key(ts + P.start_time_s + (T - tau), 0.5 * b, A);
  plan.steps.push_back(Swing{Foot::kRight, 0.0, B, -A, ts + P.start_time_s, ts + P.start_time_s + (T - tau), -A});
  plan.t_first_steady_s = ts + P.start_time_s + (T - tau);
  for (int j = 2; j <= swings; ++j) {
    const double tj = plan.t_first_steady_s + (j - 2) * T;
    const Swing& prev = plan.steps.back();
    const double s_sup = prev.s_to_m, l_sup = prev.l_m;
    key(tj + tau, s_sup - 0.5 * b, l_sup);  // tau = 0: a jump (two keys at one time)
    key(tj + T, s_sup + 0.5 * b, l_sup);
    Swing w;
    w.foot = prev.foot == Foot::kRight ? Foot::kLeft : Foot::kRight;
    w.l_m = w.l_from_m = -l_sup;
    w.s_from_m = j >= 3 ? plan.steps[static_cast<std::size_t>(j - 3)].s_to_m : 0.0;
    w.s_to_m = j < swings ? j * B : (swings - 1) * B;
    w.t_liftoff_s = tj + tau;
    w.t_touchdown_s = tj + T;
    plan.steps.push_back(w);
  }
  const double t_end = plan.steps.back().t_touchdown_s;
  key(t_end + P.stop_time_s, (swings - 1) * B, 0.0);
  key(t_end + P.stop_time_s + P.standing_after_s, (swings - 1) * B, 0.0);
  plan.duration_s = kt.back();
  return plan;
}

FootstepPlan make_side_step_plan(const WalkingParams& P, double lateral_m) {
  P.validate();
  const double A = P.foot_lateral_m, d = lateral_m;
  if (!std::isfinite(d) || std::abs(d) >= 2.0 * A)
    throw std::invalid_argument("side step plan: lateral_m must be finite and below 2 A = " + std::to_string(2.0 * A) +
                                " m, got " + std::to_string(d));
  FootstepPlan plan;
  plan.params = P;
  plan.swings = 2;
  const double T = P.step_period_s, tau = P.double_support_s, ts = P.standing_before_s;
  // The leading foot (on the side of the motion) swings first, from the trailing one.
  const Foot lead = d >= 0 ? Foot::kLeft : Foot::kRight, trail = d >= 0 ? Foot::kRight : Foot::kLeft;
  const double l_lead = d >= 0 ? A : -A, l_trail = -l_lead;
  auto& kt = plan.zmp_path.t;
  auto& kv = plan.zmp_path.v;
  auto key = [&](double t, double l) {
    kt.push_back(t);
    kv.push_back(Vec2(0.0, l));
  };
  key(0.0, 0.0);
  key(ts, 0.0);
  const double t1 = ts + P.start_time_s;
  key(t1, l_trail);  // onto the trailing sole
  key(t1 + (T - tau), l_trail);
  plan.steps.push_back(Swing{lead, 0.0, 0.0, l_lead + d, t1, t1 + (T - tau), l_lead});
  const double t2 = t1 + (T - tau);
  key(t2 + tau, l_lead + d);  // onto the leading sole where it landed
  key(t2 + T, l_lead + d);
  plan.steps.push_back(Swing{trail, 0.0, 0.0, l_trail + d, t2 + tau, t2 + T, l_trail});
  plan.t_first_steady_s = t2;
  const double t_end = t2 + T;
  key(t_end + P.stop_time_s, d);
  key(t_end + P.stop_time_s + P.standing_after_s, d);
  plan.duration_s = kt.back();
  return plan;
}

void foot_poses(const FootstepPlan& plan, double t, std::size_t& hint, Pose& X_WF_right, Pose& X_WF_left,
                SupportPhase& phase) {
  const auto& st = plan.steps;
  const std::size_t n = st.size();
  if (hint > n || (hint > 0 && t <= st[hint - 1].t_touchdown_s)) hint = 0;
  while (hint < n && t > st[hint].t_touchdown_s) ++hint;
  const double A = plan.params.foot_lateral_m;
  double z_r = 0, z_l = 0;
  phase = SupportPhase::kDouble;
  // Where a foot last landed (path coordinates s, l): standing at (0, -+A) before its first swing.
  auto last_pos = [&](std::size_t before, Foot f) {
    for (std::size_t k = before; k-- > 0;) {
      if (st[k].foot == f) return Vec2(st[k].s_to_m, st[k].l_m);
    }
    return Vec2(0.0, f == Foot::kRight ? -A : A);
  };
  Vec2 right = last_pos(hint, Foot::kRight), left = last_pos(hint, Foot::kLeft);
  if (hint < n) {
    const Swing& w = st[hint];
    Vec2 sw(w.s_from_m, w.l_from_m);
    double z_sw = 0.0;
    if (t > w.t_liftoff_s) {
      const double u = std::clamp((t - w.t_liftoff_s) / (w.t_touchdown_s - w.t_liftoff_s), 0.0, 1.0);
      const double two_pi_u = 2.0 * M_PI * u;
      const double c = u - std::sin(two_pi_u) / (2.0 * M_PI);  // cycloid
      sw = Vec2(w.s_from_m + (w.s_to_m - w.s_from_m) * c, w.l_from_m + (w.l_m - w.l_from_m) * c);
      z_sw = 0.5 * plan.params.step_height_m * (1.0 - std::cos(two_pi_u));
      phase = w.foot == Foot::kRight ? SupportPhase::kLeftSupport : SupportPhase::kRightSupport;
    }
    (w.foot == Foot::kRight ? right : left) = sw;
    (w.foot == Foot::kRight ? z_r : z_l) = z_sw;
  }
  X_WF_right = foot_pose(plan.path, right.x(), right.y(), z_r);
  X_WF_left = foot_pose(plan.path, left.x(), left.y(), z_l);
}

// ---------------------------------------------------------------------------------------
// Fourier series

FourierSeries fourier_of_piecewise_linear(const std::vector<double>& t, const std::vector<double>& v, int K) {
  if (t.size() < 2 || t.size() != v.size() || K < 0) {
    throw std::invalid_argument("fourier_of_piecewise_linear: need >= 2 keyframes of equal size and K >= 0, got " +
                                std::to_string(t.size()) + " times, " + std::to_string(v.size()) + " values, K = " +
                                std::to_string(K));
  }
  FourierSeries f;
  f.t0_s = t.front();
  f.period_s = t.back() - t.front();
  const double P = f.period_s;
  f.a.assign(static_cast<std::size_t>(K), 0.0);
  f.b.assign(static_cast<std::size_t>(K), 0.0);
  double area = 0.0;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) area += 0.5 * (v[i] + v[i + 1]) * (t[i + 1] - t[i]);
  f.a0 = 2.0 * area / P;
  for (int k = 1; k <= K; ++k) {
    const double W = 2.0 * M_PI * k / P;
    double ca = 0.0, sb = 0.0;
    for (std::size_t i = 0; i + 1 < t.size(); ++i) {
      const double h = t[i + 1] - t[i];
      if (h <= 0) continue;
      const double m = (v[i + 1] - v[i]) / h;
      auto Fc = [&](double tt, double p) { return p * std::sin(W * tt) / W + m * std::cos(W * tt) / (W * W); };
      auto Fs = [&](double tt, double p) { return -p * std::cos(W * tt) / W + m * std::sin(W * tt) / (W * W); };
      const double ta = t[i] - f.t0_s, tb = t[i + 1] - f.t0_s;
      ca += Fc(tb, v[i + 1]) - Fc(ta, v[i]);
      sb += Fs(tb, v[i + 1]) - Fs(ta, v[i]);
    }
    f.a[static_cast<std::size_t>(k - 1)] = 2.0 * ca / P;
    f.b[static_cast<std::size_t>(k - 1)] = 2.0 * sb / P;
  }
  return f;
}

void FourierSeries::eval(double t, double& f, double& f_d, double& f_dd) const {
  const double W1 = 2.0 * M_PI / period_s;
  const double th = W1 * (t - t0_s);
  const double c1 = std::cos(th), s1 = std::sin(th);
  double ck = c1, sk = s1;
  f = 0.5 * a0;
  f_d = 0.0;
  f_dd = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const double W = W1 * static_cast<double>(k + 1);
    const double val = a[k] * ck + b[k] * sk;
    f += val;
    f_d += W * (b[k] * ck - a[k] * sk);
    f_dd -= W * W * val;
    const double cn = ck * c1 - sk * s1;  // angle addition: (k+2) theta
    sk = sk * c1 + ck * s1;
    ck = cn;
  }
}

double thesis_lateral_coefficient(int k, double A, double T, double tau, double w) {
  if (k % 2 == 0) return 0.0;
  const double pk = M_PI * k;
  const double gain = (w * w * T * T) / (pk * pk + w * w * T * T);
  const double c = std::cos(pk * tau / T), s = std::sin(pk * tau / T);
  return gain * 2.0 * A / pk * ((2.0 / tau) * (-tau * c + T / pk * s) + (c - std::cos(pk * (T - tau) / T)));
}

// ---------------------------------------------------------------------------------------
// Fourier generator

FourierWalkingGenerator::FourierWalkingGenerator(int harmonics, bool correct_turn)
    : harmonics_(harmonics), correct_turn_(correct_turn) {
  if (harmonics < 1) throw std::invalid_argument("FourierWalkingGenerator: harmonics must be >= 1, got " + std::to_string(harmonics));
}

Vec2 FourierWalkingGenerator::periodic_zmp(double t) const {
  const WalkingParams& P = plan_.params;
  const double T = P.step_period_s, tau = P.double_support_s, b = P.zmp_forward_m, A = P.foot_lateral_m,
               B = P.step_length_m;
  const double x = (t - plan_.t_first_steady_s) / T;
  const long j = static_cast<long>(std::floor(x)) + 2;
  const double u = t - (plan_.t_first_steady_s + static_cast<double>(j - 2) * T);
  const double s_j = static_cast<double>(j - 1) * B, s_prev = static_cast<double>(j - 2) * B;
  const double l_j = (j % 2 != 0) ? A : -A;  // odd steps stand on the left foot
  if (tau > 0 && u < tau) {
    const double f = u / tau;
    return Vec2(s_prev + 0.5 * b + f * ((s_j - 0.5 * b) - (s_prev + 0.5 * b)), -l_j + f * (2.0 * l_j));
  }
  return Vec2(s_j - 0.5 * b + b * (u - tau) / (T - tau), l_j);
}

void FourierWalkingGenerator::steady_com(double t, Vec2& c, Vec2& c_d, Vec2& c_dd) const {
  fx_.eval(t, c.x(), c_d.x(), c_dd.x());
  fy_.eval(t, c.y(), c_d.y(), c_dd.y());
  c.x() += trend_slope_ * (t - plan_.t_first_steady_s);
  c_d.x() += trend_slope_;
}

void FourierWalkingGenerator::reset(const FootstepPlan& plan) {
  plan_ = plan;
  const WalkingParams& P = plan_.params;
  omega_ = std::sqrt(P.gravity_m_s2 / P.com_height_m);
  trend_slope_ = P.step_length_m / P.step_period_s;
  const double T = P.step_period_s, tau = P.double_support_s, t2 = plan_.t_first_steady_s;

  // One period of the periodic ZMP (x detrended: period T; y: period 2T), then Eqs. (3.3)-(3.6):
  // each harmonic of the CoM is the ZMP harmonic times w^2 / (w^2 + W_k^2).
  std::vector<double> tx, vx, ty, vy;
  auto add = [&](std::vector<double>& tt, std::vector<double>& vv, double time, double val) {
    tt.push_back(time);
    vv.push_back(val);
  };
  // Step 2 stands on the right foot (s = B, l = -A) after standing on the left (s = 0, l = +A).
  const double B = P.step_length_m, bz = P.zmp_forward_m, A = P.foot_lateral_m;
  add(tx, vx, t2, 0.5 * bz);
  add(tx, vx, t2 + tau, (B - 0.5 * bz) - trend_slope_ * tau);
  add(tx, vx, t2 + T, (B + 0.5 * bz) - trend_slope_ * T);
  add(ty, vy, t2, A);
  add(ty, vy, t2 + tau, -A);
  add(ty, vy, t2 + T, -A);
  add(ty, vy, t2 + T + tau, A);
  add(ty, vy, t2 + 2 * T, A);
  fx_ = fourier_of_piecewise_linear(tx, vx, harmonics_);
  fy_ = fourier_of_piecewise_linear(ty, vy, harmonics_);
  for (FourierSeries* f : {&fx_, &fy_}) {
    for (std::size_t k = 0; k < f->a.size(); ++k) {
      const double W = 2.0 * M_PI * static_cast<double>(k + 1) / f->period_s;
      const double g = omega_ * omega_ / (omega_ * omega_ + W * W);
      f->a[k] *= g;
      f->b[k] *= g;
    }
  }

  // Transient: bounded LIPM response to d = p_plan - p_periodic, c_d = (w/2) int e^{-w|t-s|} d(s) ds,
  // evaluated on the tick grid extended by `ext` on both sides (exact for d linear between ticks).
  const double dt = P.dt_s;
  n_ticks_ = static_cast<std::size_t>(std::floor(plan_.duration_s / dt + 1e-9)) + 1;
  const long ext = static_cast<long>(std::ceil(14.0 / omega_ / dt));
  const long n = static_cast<long>(n_ticks_) + 2 * ext;
  std::vector<Vec2> d(static_cast<std::size_t>(n));
  std::size_t hint = 0;
  for (long i = 0; i < n; ++i) {
    const double t = static_cast<double>(i - ext) * dt;
    d[static_cast<std::size_t>(i)] = plan_.zmp_path.eval(t, hint) - periodic_zmp(t);
  }
  std::vector<Vec2> c, cd, cdd;
  lipm_bounded_response(d, omega_, dt, c, cd, cdd);
  const auto off = static_cast<std::ptrdiff_t>(ext);
  trans_c_.assign(c.begin() + off, c.begin() + off + static_cast<std::ptrdiff_t>(n_ticks_));
  trans_cd_.assign(cd.begin() + off, cd.begin() + off + static_cast<std::ptrdiff_t>(n_ticks_));
  trans_cdd_.assign(cdd.begin() + off, cdd.begin() + off + static_cast<std::ptrdiff_t>(n_ticks_));

  // Turn correction: mapping a straight-walk CoM onto an arc adds centripetal and Coriolis
  // accelerations the LIPM did not plan for. Their ZMP effect, the difference between the
  // mapped path-coordinate ZMP and the ZMP of the mapped CoM, is cancelled by the LIPM's
  // bounded response to it, in W (zero on straight paths).
  corr_c_.assign(n_ticks_, Vec2::Zero());
  corr_cd_.assign(n_ticks_, Vec2::Zero());
  corr_cdd_.assign(n_ticks_, Vec2::Zero());
  if (correct_turn_) {
    std::vector<Vec2> delta(n_ticks_);
    bool any = false;
    for (std::size_t i = 0; i < n_ticks_; ++i) {
      const double t = static_cast<double>(i) * dt;
      Vec2 cs, cds, cdds;
      steady_com(t, cs, cds, cdds);
      cs += trans_c_[i];
      cds += trans_cd_[i];
      cdds += trans_cdd_[i];
      Vec2 p, v, a;
      plan_.path.map(cs.x(), cs.y(), cds.x(), cds.y(), cdds.x(), cdds.y(), p, v, a);
      const Vec2 z_path = cs - cdds / (omega_ * omega_);
      delta[i] = plan_.path.position(z_path.x(), z_path.y()) - (p - a / (omega_ * omega_));
      any |= delta[i].norm() > 1e-12;
    }
    if (any) lipm_bounded_response(delta, omega_, dt, corr_c_, corr_cd_, corr_cdd_);
  }
  tick_ = 0;
  zmp_hint_ = 0;
  foot_hint_ = 0;
}

bool FourierWalkingGenerator::next(WalkingReference& out) {
  if (tick_ >= n_ticks_) return false;
  const WalkingParams& P = plan_.params;
  const double t = static_cast<double>(tick_) * P.dt_s;
  Vec2 c, cd, cdd;
  steady_com(t, c, cd, cdd);
  c += trans_c_[tick_];
  cd += trans_cd_[tick_];
  cdd += trans_cdd_[tick_];
  Vec2 p, v, a;
  plan_.path.map(c.x(), c.y(), cd.x(), cd.y(), cdd.x(), cdd.y(), p, v, a);
  p += corr_c_[tick_];
  v += corr_cd_[tick_];
  a += corr_cdd_[tick_];
  out.t_s = t;
  out.p_W_com = Vec3(p.x(), p.y(), P.com_height_m);
  out.v_W_com = Vec3(v.x(), v.y(), 0.0);
  out.a_W_com = Vec3(a.x(), a.y(), 0.0);
  const Vec2 z = plan_.zmp_path.eval(t, zmp_hint_);
  out.p_W_zmp_ref = plan_.path.position(z.x(), z.y());
  out.p_W_zmp_lipm = p - a / (omega_ * omega_);
  out.pelvis_yaw_rad = plan_.path.heading(c.x());
  foot_poses(plan_, t, foot_hint_, out.X_WF_right, out.X_WF_left, out.phase);
  ++tick_;
  return true;
}

// ---------------------------------------------------------------------------------------
// Preview control (Kajita et al. 2003)

PreviewWalkingGenerator::PreviewWalkingGenerator(PreviewOptions options) : opt_(options) {
  if (!(opt_.preview_s > 0) || !(opt_.q_error > 0) || !(opt_.r_input > 0)) {
    throw std::invalid_argument("preview options: preview_s, q_error and r_input must be > 0, got " +
                                std::to_string(opt_.preview_s) + ", " + std::to_string(opt_.q_error) + ", " +
                                std::to_string(opt_.r_input));
  }
}

void PreviewWalkingGenerator::reset(const FootstepPlan& plan) {
  plan_ = plan;
  const WalkingParams& P = plan_.params;
  const double dt = P.dt_s, zg = P.com_height_m / P.gravity_m_s2;
  A_ << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  B_ << dt * dt * dt / 6, dt * dt / 2, dt;
  C_ << 1, 0, -zg;
  // Augmented system (integral of the ZMP error + state increment) and its Riccati equation.
  Eigen::Matrix4d At = Eigen::Matrix4d::Zero();
  At(0, 0) = 1;
  At.block<1, 3>(0, 1) = C_ * A_;
  At.block<3, 3>(1, 1) = A_;
  Eigen::Vector4d Bt;
  Bt(0) = C_ * B_;
  Bt.tail<3>() = B_;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q(0, 0) = opt_.q_error;
  const double R = opt_.r_input;
  Eigen::Matrix4d Pm = Q;
  for (int it = 0; it < 200000; ++it) {
    const double s = R + Bt.dot(Pm * Bt);
    const Eigen::RowVector4d K = (Bt.transpose() * Pm * At) / s;
    const Eigen::Matrix4d Pn = Q + At.transpose() * Pm * At - At.transpose() * Pm * Bt * K;
    const double diff = (Pn - Pm).cwiseAbs().maxCoeff();
    Pm = Pn;
    if (diff < 1e-13 * std::max(1.0, Pm.cwiseAbs().maxCoeff())) break;
  }
  const double s = R + Bt.dot(Pm * Bt);
  const Eigen::RowVector4d K = (Bt.transpose() * Pm * At) / s;
  g_i_ = K(0);
  g_x_ = K.tail<3>();
  const Eigen::Matrix4d Ac = At - Bt * K;
  const auto n_prev = static_cast<std::size_t>(std::lround(opt_.preview_s / dt));
  g_p_.assign(n_prev, 0.0);
  Eigen::Vector4d I = Eigen::Vector4d::Zero();
  I(0) = 1;
  Eigen::Vector4d X = -Ac.transpose() * Pm * I;
  g_p_[0] = -g_i_;
  for (std::size_t j = 1; j < n_prev; ++j) {
    g_p_[j] = Bt.dot(X) / s;
    X = Ac.transpose() * X;
  }

  n_ticks_ = static_cast<std::size_t>(std::floor(plan_.duration_s / dt + 1e-9)) + 1;
  zmp_ref_.resize(n_ticks_ + n_prev + 1);
  std::size_t hint = 0;
  for (std::size_t i = 0; i < zmp_ref_.size(); ++i) {
    const Vec2 z = plan_.zmp_path.eval(static_cast<double>(i) * dt, hint);
    zmp_ref_[i] = plan_.path.position(z.x(), z.y());
  }
  x_state_ = Vec3(zmp_ref_[0].x(), 0, 0);
  y_state_ = Vec3(zmp_ref_[0].y(), 0, 0);
  err_sum_.setZero();
  tick_ = 0;
  foot_hint_ = 0;
}

bool PreviewWalkingGenerator::next(WalkingReference& out) {
  if (tick_ >= n_ticks_) return false;
  const WalkingParams& P = plan_.params;
  const double t = static_cast<double>(tick_) * P.dt_s;
  const double omega2 = P.gravity_m_s2 / P.com_height_m;
  out.t_s = t;
  out.p_W_com = Vec3(x_state_(0), y_state_(0), P.com_height_m);
  out.v_W_com = Vec3(x_state_(1), y_state_(1), 0.0);
  out.a_W_com = Vec3(x_state_(2), y_state_(2), 0.0);
  out.p_W_zmp_ref = zmp_ref_[tick_];
  out.p_W_zmp_lipm = Vec2(x_state_(0) - x_state_(2) / omega2, y_state_(0) - y_state_(2) / omega2);
  foot_poses(plan_, t, foot_hint_, out.X_WF_right, out.X_WF_left, out.phase);
  const double yr = yaw_of(out.X_WF_right), yl = yaw_of(out.X_WF_left);
  out.pelvis_yaw_rad = std::atan2(std::sin(yr) + std::sin(yl), std::cos(yr) + std::cos(yl));

  // u(k) = -G_I sum e - G_x x(k) - sum_j G_p(j) p_ref(k + j)
  err_sum_ += Vec2(C_ * x_state_, C_ * y_state_) - zmp_ref_[tick_];
  double px = 0.0, py = 0.0;
  const std::size_t n_prev = g_p_.size();
  const Vec2* ref = zmp_ref_.data() + tick_ + 1;
  for (std::size_t j = 0; j < n_prev; ++j) {
    px += g_p_[j] * ref[j].x();
    py += g_p_[j] * ref[j].y();
  }
  const double ux = -g_i_ * err_sum_.x() - g_x_ * x_state_ - px;
  const double uy = -g_i_ * err_sum_.y() - g_x_ * y_state_ - py;
  x_state_ = A_ * x_state_ + B_ * ux;
  y_state_ = A_ * y_state_ + B_ * uy;
  ++tick_;
  return true;
}

}  // namespace vgrasp::control

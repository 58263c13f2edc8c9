// Balance stabiliser (see balance.hpp).
#include "vgrasp/control/balance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vgrasp::control {

namespace {

Vec2 clamp_norm(const Vec2& v, double max) {
  const double n = v.norm();
  return n > max ? Vec2(v * (max / n)) : v;
}

}  // namespace

void BalanceOptions::validate() const {
  auto need = [](bool ok, const char* field, double v, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("BalanceOptions.") + field + " = " + std::to_string(v) + ": expected " + what);
  };
  need(dcm_gain_per_s >= 0, "dcm_gain_per_s", dcm_gain_per_s, ">= 0");
  need(recovery_time_s > 0, "recovery_time_s", recovery_time_s, "> 0");
  need(max_foot_tilt_rad >= 0 && max_foot_tilt_rad < 0.5, "max_foot_tilt_rad", max_foot_tilt_rad, "in [0, 0.5)");
  need(rate_filter_s >= 0, "rate_filter_s", rate_filter_s, ">= 0");
  need(max_zmp_offset_m >= 0, "max_zmp_offset_m", max_zmp_offset_m, ">= 0");
  need(min_foot_force_n >= 0, "min_foot_force_n", min_foot_force_n, ">= 0");
  need(sole_margin_m >= 0, "sole_margin_m", sole_margin_m, ">= 0");
  need(max_foot_height_m >= 0, "max_foot_height_m", max_foot_height_m, ">= 0");
}

BalanceStabiliser::BalanceStabiliser(double com_height_m, double gravity_m_s2, double sole_length_m, double sole_width_m,
                                     BalanceOptions options)
    : o_(options) {
  o_.validate();
  if (!(com_height_m > 0 && gravity_m_s2 > 0 && sole_length_m > 0 && sole_width_m > 0))
    throw std::invalid_argument("BalanceStabiliser: CoM height, gravity and sole size must be > 0");
  omega_ = std::sqrt(gravity_m_s2 / com_height_m);
  half_length_ = std::max(0.0, 0.5 * sole_length_m - o_.sole_margin_m);
  half_width_ = std::max(0.0, 0.5 * sole_width_m - o_.sole_margin_m);
}

void BalanceStabiliser::reset() {
  last_error_ = error_rate_ = Vec2::Zero();
  dz_ = 0.0;
  first_ = true;
  out_ = BalanceOutput{};
}

Pose BalanceStabiliser::adjusted(const Pose& X_WF, const Vec2& tilt_rad, double dz_m) {
  Pose X = X_WF * Pose(Eigen::AngleAxisd(tilt_rad.x(), Vec3::UnitX()) * Eigen::AngleAxisd(tilt_rad.y(), Vec3::UnitY()));
  X.translation().z() += dz_m;
  return X;
}

const BalanceOutput& BalanceStabiliser::update(const BalanceInput& in, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("BalanceStabiliser::update: dt must be > 0");
  // 1. The DCM's error from the pelvis's, its rate low-passed.
  const Vec2 e = in.pelvis_error_m;
  if (first_) {
    last_error_ = e;
    first_ = false;
  }
  const Vec2 rate = (e - last_error_) / dt;
  last_error_ = e;
  const double a = o_.rate_filter_s > 0 ? dt / (o_.rate_filter_s + dt) : 1.0;
  error_rate_ += a * (rate - error_rate_);
  out_.dcm_error_m = e + error_rate_ / omega_;
  out_.zmp_desired = in.zmp_ref;
  if (o_.dcm_gain_per_s > 0)
    out_.zmp_desired += clamp_norm((1.0 + o_.dcm_gain_per_s / omega_) * out_.dcm_error_m, o_.max_zmp_offset_m);

  // The measured ZMP, and which soles carry load.
  std::array<bool, 2> loaded{};
  Vec2 cop = Vec2::Zero();
  double fz = 0;
  for (int k = 0; k < 2; ++k) {
    const SoleMeasurement& s = in.soles[static_cast<std::size_t>(k)];
    loaded[static_cast<std::size_t>(k)] = s.fz_n > o_.min_foot_force_n;
    if (s.fz_n > 0) {
      cop += s.fz_n * (s.X_WF * Vec3(s.cop_F.x(), s.cop_F.y(), 0.0)).head<2>();
      fz += s.fz_n;
    }
  }
  out_.loaded = fz > o_.min_foot_force_n;
  if (out_.loaded) out_.zmp_measured = cop / fz;
  // Single support where one sole alone is loaded; with both loaded, double support whatever
  // the gait's phase (a swing foot that lands early is given the share p_d leaves it); with
  // neither, the gait's phase.
  int single = -1;
  if (loaded[0] != loaded[1]) single = loaded[0] ? 0 : 1;
  else if (!loaded[0] && in.phase == SupportPhase::kRightSupport) single = 0;
  else if (!loaded[0] && in.phase == SupportPhase::kLeftSupport) single = 1;

  // 2. The desired centre of pressure of each sole, in its frame.
  auto local = [&](int k, const Vec2& p_W) {
    const Vec3 p = in.soles[static_cast<std::size_t>(k)].X_WF.inverse() * Vec3(p_W.x(), p_W.y(), 0.0);
    return Vec2(std::clamp(p.x(), -half_length_, half_length_), std::clamp(p.y(), -half_width_, half_width_));
  };
  if (single >= 0) {
    out_.cop_desired_F[static_cast<std::size_t>(single)] = local(single, out_.zmp_desired);
    out_.cop_desired_F[static_cast<std::size_t>(1 - single)] = Vec2::Zero();
  } else {
    const Vec2 c0 = in.soles[0].X_WF.translation().head<2>(), c1 = in.soles[1].X_WF.translation().head<2>();
    const Vec2 d = c1 - c0;
    const double alpha = d.squaredNorm() > 1e-9 ? std::clamp((out_.zmp_desired - c0).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.5;
    const Vec2 off = out_.zmp_desired - (c0 + alpha * d);
    out_.cop_desired_F[0] = local(0, c0 + off);
    out_.cop_desired_F[1] = local(1, c1 + off);
    // 4. The force split: alpha of the total on the left sole.
    if (o_.force_gain_m_per_n_s > 0 && (loaded[0] || loaded[1])) {
      const double total = std::max(0.0, in.soles[0].fz_n) + std::max(0.0, in.soles[1].fz_n);
      const double wanted = (2.0 * alpha - 1.0) * total;  // f_L,d - f_R,d
      const double is = std::max(0.0, in.soles[1].fz_n) - std::max(0.0, in.soles[0].fz_n);
      dz_ += o_.force_gain_m_per_n_s * (wanted - is) * dt;
    }
  }
  dz_ -= dz_ / o_.recovery_time_s * dt;
  dz_ = std::clamp(dz_, -o_.max_foot_height_m, o_.max_foot_height_m);
  out_.foot_dz_m = {0.5 * dz_, -0.5 * dz_};

  // 3. Foot damping: roll yields to the moment error about x, pitch about y.
  for (std::size_t k = 0; k < 2; ++k) {
    Vec2& tilt = out_.foot_tilt_rad[k];
    Vec2 rate_k = -tilt / o_.recovery_time_s;
    if (loaded[k] && o_.damping_n_m_s > 0) {
      const SoleMeasurement& s = in.soles[k];
      const Vec2 dcop = s.cop_F - out_.cop_desired_F[k];
      // The centre of pressure too far towards +y: raise the sole's +y edge (positive roll);
      // too far forward: raise the toes (negative pitch).
      rate_k += Vec2(s.fz_n * dcop.y(), -s.fz_n * dcop.x()) / o_.damping_n_m_s;
    }
    tilt += rate_k * dt;
    tilt = tilt.cwiseMax(-o_.max_foot_tilt_rad).cwiseMin(o_.max_foot_tilt_rad);
  }
  return out_;
}

}  // namespace vgrasp::control

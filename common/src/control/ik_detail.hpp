#pragma once
// Internal helpers shared by the analytic arm and leg solvers (not a public header).

#include <algorithm>
#include <cmath>

#include "vgrasp/control/ik.hpp"

namespace vgrasp::control::detail {

/// Structure checks of the analytic solvers: a DH length that must be zero, and a twist of +-90 deg.
inline bool zero(double v) { return std::abs(v) < 1e-12; }
inline bool right_angle(double alpha) { return std::abs(std::abs(std::sin(alpha)) - 1.0) < 1e-12; }

/// For a link with alpha = +-90 deg and a = 0, the DH x axis is sign(sin alpha) z_{i-1} x z_i.
inline Vec3 x_axis_between(const DhLink& link, const Vec3& z_prev, const Vec3& z) {
  return (std::sin(link.alpha_rad) > 0.0 ? 1.0 : -1.0) * z_prev.cross(z);
}

/// Joint angles from the DH axes of frames 0..n (x[i], z[i] in any common frame):
/// theta_i is the angle from x_{i-1} to x_i about z_{i-1}.
inline void angles_from_axes(const DhChain& c, const Vec3* x, const Vec3* z, JointVector& q) {
  const int n = c.size();
  q.resize(n);
  for (int i = 0; i < n; ++i) {
    const double th = std::atan2(x[i].cross(x[i + 1]).dot(z[i]), x[i].dot(x[i + 1]));
    q[i] = wrap_angle(th - c.links[static_cast<std::size_t>(i)].theta_offset_rad);
  }
}

/// Unit vector perpendicular to `n` (unit) closest to `hint`; any perpendicular when
/// the hint is (anti)parallel.
inline Vec3 perpendicular_towards(const Vec3& n, const Vec3& hint) {
  Vec3 v = hint - hint.dot(n) * n;
  if (v.norm() < 1e-9) v = n.unitOrthogonal();
  return v.normalized();
}

inline double seed_distance(const JointVector& q, const Eigen::Ref<const Eigen::VectorXd>& seed) {
  double s = 0.0;
  for (int i = 0; i < q.size(); ++i) {
    const double d = wrap_angle(q[i] - seed[i]);
    s += d * d;
  }
  return s;
}

inline constexpr int kMaxCandidates = 8;

/// Picks, among analytic candidates, the one inside the limits (with margin) closest to
/// the seed whose FK reaches the target; fills `out` (status kSolved or kOutsideLimits).
/// Returns false when candidates exist but none passed the FK check (numerics): the
/// caller then refines with LM.
bool select_candidate(const DhChain& chain, const Pose& X_BT, const JointVector* cand, int count,
                      const Eigen::Ref<const Eigen::VectorXd>& seed, const IkOptions& opt, IkResult& out);

}  // namespace vgrasp::control::detail

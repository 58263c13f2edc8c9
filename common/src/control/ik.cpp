#include "vgrasp/control/ik.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "ik_detail.hpp"

namespace vgrasp::control {

const char* to_string(IkStatus s) {
  switch (s) {
    case IkStatus::kSolved: return "solved";
    case IkStatus::kUnreachable: return "unreachable";
    case IkStatus::kOutsideLimits: return "outside_limits";
  }
  return "?";
}

namespace {

void clamp_to_limits(const DhChain& c, double margin, JointVector& q) {
  for (int i = 0; i < c.size(); ++i) {
    const JointSpec& j = c.joints[static_cast<std::size_t>(i)];
    const double lo = j.min_rad + margin, hi = j.max_rad - margin;
    q[i] = lo <= hi ? std::clamp(q[i], lo, hi) : 0.5 * (j.min_rad + j.max_rad);
  }
}

void fill_errors(const DhChain& c, const Pose& X_target, IkResult& r) {
  const Pose X = forward_kinematics(c, r.q);
  r.position_error_m = (X.translation() - X_target.translation()).norm();
  r.rotation_error_rad = rotation_angle_between(X, X_target);
  r.limit_margin_rad = limit_margin(c, r.q);
}

}  // namespace

IkResult solve_ik_dls(const DhChain& chain, const Pose& X_target, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& opt) {
  if (q_seed.size() != chain.size()) {
    throw std::invalid_argument(chain.name + ": expected " + std::to_string(chain.size()) + " seed angles, got " +
                                std::to_string(q_seed.size()));
  }
  using SmallMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxChainJoints, kMaxChainJoints>;
  const int n = chain.size();
  IkResult r;
  r.used_dls = true;
  r.q = q_seed;
  for (int i = 0; i < n; ++i) r.q[i] = wrap_angle(r.q[i]);
  clamp_to_limits(chain, opt.limit_margin_rad, r.q);

  ChainFrames frames;
  ChainJacobian J;
  // Weight rotation by a typical lever arm so both parts of the error count alike.
  constexpr double kRotWeight = 0.3;
  auto weighted_error = [&](const Pose& X, Vec6& e) {
    e = pose_error(X_target, X);
    e.tail<3>() *= kRotWeight;
    return e.squaredNorm();
  };
  Vec6 e;
  chain_frames(chain, r.q, frames);
  double cost = weighted_error(frames.X_BT, e);
  double lambda = 1e-3;
  for (int it = 0; it < opt.dls_max_iterations; ++it) {
    const Vec6 e_raw = pose_error(X_target, frames.X_BT);
    if (e_raw.head<3>().norm() <= opt.position_tol_m && e_raw.tail<3>().norm() <= opt.rotation_tol_rad) break;
    geometric_jacobian(chain, r.q, J, frames);
    J.bottomRows<3>() *= kRotWeight;
    SmallMat A = J.transpose() * J;
    const JointVector g = J.transpose() * e;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      SmallMat H = A;
      H.diagonal().array() += lambda * (1.0 + A.diagonal().array());
      JointVector q_new = r.q + H.ldlt().solve(g);
      for (int i = 0; i < n; ++i) q_new[i] = wrap_angle(q_new[i]);
      clamp_to_limits(chain, opt.limit_margin_rad, q_new);
      Vec6 e_new;
      const double cost_new = weighted_error(forward_kinematics(chain, q_new), e_new);
      if (cost_new < cost) {
        r.q = q_new;
        e = e_new;
        cost = cost_new;
        lambda = std::max(lambda * 0.3, 1e-9);
        improved = true;
      } else {
        lambda *= 5.0;
      }
    }
    if (!improved) break;  // stuck (at a limit or a local minimum)
    chain_frames(chain, r.q, frames);
  }
  fill_errors(chain, X_target, r);
  const bool reached = r.position_error_m <= opt.position_tol_m && r.rotation_error_rad <= opt.rotation_tol_rad;
  r.status = reached && within_limits(chain, r.q, opt.limit_margin_rad - 1e-12) ? IkStatus::kSolved
                                                                                 : IkStatus::kOutsideLimits;
  return r;
}

namespace detail {

bool select_candidate(const DhChain& chain, const Pose& X_BT, const JointVector* cand, int count,
                      const Eigen::Ref<const Eigen::VectorXd>& seed, const IkOptions& opt, IkResult& out) {
  int order[kMaxCandidates];
  double dist[kMaxCandidates];
  int m = 0;
  int best_margin_index = -1;
  double best_margin = -1e300;
  for (int i = 0; i < count; ++i) {
    const double margin = limit_margin(chain, cand[i]);
    if (margin > best_margin) {
      best_margin = margin;
      best_margin_index = i;
    }
    if (margin >= opt.limit_margin_rad) {
      dist[m] = seed_distance(cand[i], seed);
      order[m++] = i;
    }
  }
  // insertion sort by distance to the seed (at most 8 entries)
  for (int i = 1; i < m; ++i) {
    for (int j = i; j > 0 && dist[j] < dist[j - 1]; --j) {
      std::swap(dist[j], dist[j - 1]);
      std::swap(order[j], order[j - 1]);
    }
  }
  out.geometric_solutions = count;
  for (int k = 0; k < m; ++k) {
    out.q = cand[order[k]];
    fill_errors(chain, X_BT, out);
    if (out.position_error_m <= opt.position_tol_m && out.rotation_error_rad <= opt.rotation_tol_rad) {
      out.status = IkStatus::kSolved;
      return true;
    }
  }
  out.status = IkStatus::kOutsideLimits;
  if (best_margin_index >= 0) {
    out.q = cand[best_margin_index];
    fill_errors(chain, X_BT, out);
    if (m == 0 && out.position_error_m <= opt.position_tol_m && out.rotation_error_rad <= opt.rotation_tol_rad) {
      return true;  // exact solutions, none inside the limits
    }
  }
  return false;
}

}  // namespace detail
}  // namespace vgrasp::control

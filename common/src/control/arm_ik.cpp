#include "vgrasp/control/arm_ik.hpp"

#include <cmath>
#include <stdexcept>

#include "ik_detail.hpp"

namespace vgrasp::control {
namespace {

using detail::right_angle;
using detail::zero;

void throw_if_bad(const std::vector<std::string>& problems, const char* what) {
  if (problems.empty()) return;
  std::string msg = std::string(what) + ": chain unsuitable for the analytic solver:";
  for (const std::string& p : problems) msg += "\n  " + p;
  throw std::invalid_argument(msg);
}

}  // namespace

std::vector<std::string> arm_structure_problems(const DhChain& arm) {
  std::vector<std::string> p;
  if (arm.size() != 6 || arm.joints.size() != 6) {
    p.push_back(arm.name + ".links: the analytic arm solver needs 6 links and joints");
    return p;
  }
  auto key = [&](int i, const char* f) { return arm.name + ".links[" + std::to_string(i) + "]." + f; };
  for (int i = 0; i < 5; ++i) {
    const DhLink& l = arm.links[static_cast<std::size_t>(i)];
    if (!zero(l.a_m)) p.push_back(key(i, "a_m") + ": must be 0 (spherical shoulder / intersecting wrist axes)");
    if (!right_angle(l.alpha_rad)) p.push_back(key(i, "alpha_deg") + ": must be +-90");
  }
  for (int i : {0, 1, 3, 5}) {
    if (!zero(arm.links[static_cast<std::size_t>(i)].d_m)) p.push_back(key(i, "d_m") + ": must be 0");
  }
  if (!(arm.links[2].d_m > 0)) p.push_back(key(2, "d_m") + ": upper arm length must be > 0");
  if (!(arm.links[4].d_m > 0)) p.push_back(key(4, "d_m") + ": forearm length must be > 0");
  if (!zero(arm.links[5].alpha_rad)) p.push_back(key(5, "alpha_deg") + ": must be 0");
  if (arm.links[5].a_m < 0) p.push_back(key(5, "a_m") + ": gripper length must be >= 0");
  return p;
}

IkResult solve_arm_ik(const DhChain& arm, const Pose& X_BG, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& opt) {
  throw_if_bad(arm_structure_problems(arm), arm.name.c_str());
  if (q_seed.size() != 6) {
    throw std::invalid_argument(arm.name + ": expected 6 seed angles, got " + std::to_string(q_seed.size()));
  }
  const double L1 = arm.links[2].d_m, L2 = arm.links[4].d_m, L3 = arm.links[5].a_m;
  const Pose X_B6 = X_BG * arm.X_nT.inverse();
  const Vec3 x6 = X_B6.linear().col(0);
  const Vec3 z6 = X_B6.linear().col(2);  // wrist pitch axis (z5 = z6, alpha6 = 0)
  const Vec3 S = arm.X_B0.translation();
  const Vec3 x0 = arm.X_B0.linear().col(0);
  const Vec3 z0 = arm.X_B0.linear().col(2);
  const Vec3 W = X_B6.translation() - L3 * x6;
  const Vec3 r = W - S;

  // Forearm direction d = cos(phi) u + sin(phi) v in the plane normal to the pitch axis,
  // with r.d = k so that the elbow E = W - L2 d lies at L1 from S.
  const Vec3 u = x6, v = x6.cross(z6);
  const double k = (r.squaredNorm() + L2 * L2 - L1 * L1) / (2.0 * L2);
  const double ru = r.dot(u), rv = r.dot(v);
  const double rho = std::hypot(ru, rv);
  IkResult result;
  result.q = JointVector::Zero(6);
  if (rho < 1e-12 || std::abs(k) > rho * (1.0 + 1e-12)) {
    result.status = IkStatus::kUnreachable;
    return result;
  }
  const double phi0 = std::atan2(rv, ru);
  const double dphi = std::acos(std::clamp(k / rho, -1.0, 1.0));

  ChainFrames seed_frames;  // only consulted at singular branches
  bool have_seed_frames = false;
  bool singular = false;
  auto seed_axis = [&](int frame) -> Vec3 {
    if (!have_seed_frames) {
      chain_frames(arm, q_seed, seed_frames);
      have_seed_frames = true;
    }
    return seed_frames.X_Bi[frame].linear().col(2);
  };

  JointVector cand[detail::kMaxCandidates];
  int count = 0;
  Vec3 x[7], z[7];
  x[0] = x0;
  z[0] = z0;
  x[6] = x6;
  z[5] = z6;
  for (int s6 = 0; s6 < (dphi > 0 ? 2 : 1); ++s6) {
    const double phi = phi0 + (s6 == 0 ? dphi : -dphi);
    const Vec3 d = std::cos(phi) * u + std::sin(phi) * v;
    const Vec3 E = W - L2 * d;
    const Vec3 z2 = (E - S) / L1;
    z[2] = z2;
    z[4] = d;
    Vec3 n3 = z2.cross(d);
    const bool straight = n3.norm() < 1e-9;
    if (straight) {
      singular = true;
      n3 = detail::perpendicular_towards(z2, seed_axis(3));
    } else {
      n3.normalize();
    }
    Vec3 n1 = z0.cross(z2);
    const bool shoulder_singular = n1.norm() < 1e-9;
    if (shoulder_singular) {
      singular = true;
      n1 = detail::perpendicular_towards(z0, seed_axis(1));
    } else {
      n1.normalize();
    }
    for (int s3 = 0; s3 < 2; ++s3) {
      z[3] = s3 == 0 ? n3 : Vec3(-n3);
      for (int s1 = 0; s1 < 2; ++s1) {
        z[1] = s1 == 0 ? n1 : Vec3(-n1);
        for (int i = 1; i <= 5; ++i) x[i] = detail::x_axis_between(arm.links[static_cast<std::size_t>(i - 1)], z[i - 1], z[i]);
        detail::angles_from_axes(arm, x, z, cand[count++]);
      }
    }
  }
  const bool ok = detail::select_candidate(arm, X_BG, cand, count, q_seed, opt, result);
  if (ok && (result.status == IkStatus::kSolved || !singular)) return result;
  if (!opt.dls_fallback) return result;
  // Singular branch or numerical trouble: LM with limits from the best candidate, then the seed.
  const JointVector start = result.q;
  for (int attempt = 0; attempt < 2; ++attempt) {
    IkResult r2 = solve_ik_dls(arm, X_BG, attempt == 0 ? start : JointVector(q_seed), opt);
    r2.geometric_solutions = count;
    if (r2.status == IkStatus::kSolved) return r2;
  }
  return result;
}

GraspTarget grasp_target_from_box(const Pose& X_BO, const BoxDimensions& box, GraspApproach approach,
                                  double pregrasp_distance_m, double finger_clearance_m, bool flip) {
  if (!(box.width_m > 0 && box.height_m > 0 && box.depth_m > 0)) {
    throw std::invalid_argument("box dimensions must be > 0, got width " + std::to_string(box.width_m) +
                                ", height " + std::to_string(box.height_m) + ", depth " +
                                std::to_string(box.depth_m));
  }
  if (!(pregrasp_distance_m >= 0) || !(finger_clearance_m >= 0)) {
    throw std::invalid_argument("pregrasp_distance_m and finger_clearance_m must be >= 0, got " +
                                std::to_string(pregrasp_distance_m) + " and " + std::to_string(finger_clearance_m));
  }
  const Mat3& R_BO = X_BO.linear();
  const Vec3 xO = R_BO.col(0), yO = R_BO.col(1), zO = R_BO.col(2);
  Vec3 zG = approach == GraspApproach::kFront ? Vec3(-zO) : Vec3(-yO);
  Vec3 yG = flip ? Vec3(-xO) : xO;
  const Vec3 xG = yG.cross(zG);
  GraspTarget t;
  t.X_BG = Pose::Identity();
  t.X_BG.linear().col(0) = xG;
  t.X_BG.linear().col(1) = yG;
  t.X_BG.linear().col(2) = zG;
  t.X_BG.translation() = X_BO * Vec3(0.0, 0.0, -0.5 * box.depth_m);  // box centre
  t.X_BG_pregrasp = t.X_BG;
  t.X_BG_pregrasp.translation() -= pregrasp_distance_m * zG;
  t.opening_m = box.width_m + finger_clearance_m;
  return t;
}

GraspDecision decide_grasp(const RobotDescription& robot, const Pose& X_BO, const BoxDimensions& box,
                           const Vec6d& q_seed, const GraspOptions& options) {
  GraspDecision best;
  IkOptions ik;
  ik.limit_margin_rad = options.limit_margin_rad;
  best.reason = "unreachable: the grasp pose is outside the right arm's workspace";
  int best_rank = -1;
  double best_margin = -1e300;
  for (int flip = 0; flip < 2; ++flip) {
    const GraspTarget t = grasp_target_from_box(X_BO, box, options.approach, options.pregrasp_distance_m,
                                                options.finger_clearance_m, flip == 1);
    if (t.opening_m > robot.gripper.max_rad) {
      best.target = t;
      best.status = IkStatus::kUnreachable;
      best.reason = "box wider than the gripper: needs " + std::to_string(t.opening_m) + " m, max " +
                    std::to_string(robot.gripper.max_rad) + " m";
      return best;
    }
    const IkResult g = solve_arm_ik(robot.right_arm, t.X_BG, q_seed, ik);
    IkResult p = g;
    if (g.status == IkStatus::kSolved) p = solve_arm_ik(robot.right_arm, t.X_BG_pregrasp, g.q, ik);
    const IkStatus worst = g.status != IkStatus::kSolved ? g.status : p.status;
    const int rank = worst == IkStatus::kSolved ? 2 : (worst == IkStatus::kOutsideLimits ? 1 : 0);
    const double margin = std::min(g.limit_margin_rad, p.limit_margin_rad);
    const bool better = rank > best_rank || (rank == best_rank && margin > best_margin);
    if (!better) continue;
    best_rank = rank;
    best_margin = margin;
    best.target = t;
    best.status = worst;
    best.q_grasp = g.q;
    best.q_pregrasp = p.q;
    best.graspable = worst == IkStatus::kSolved;
    if (best.graspable) {
      best.reason.clear();
    } else if (worst == IkStatus::kOutsideLimits) {
      best.reason = g.status != IkStatus::kSolved
                        ? "outside limits: the grasp pose needs joints beyond the limits (margin " +
                              std::to_string(rad2deg(options.limit_margin_rad)) + " deg)"
                        : "outside limits: the pre-grasp pose needs joints beyond the limits";
    } else {
      best.reason = g.status != IkStatus::kSolved ? "unreachable: the grasp pose is outside the right arm's workspace"
                                                  : "unreachable: the pre-grasp pose is outside the workspace";
    }
  }
  return best;
}

}  // namespace vgrasp::control

#include "vgrasp/control/leg_ik.hpp"

#include <cmath>
#include <stdexcept>

#include "ik_detail.hpp"

namespace vgrasp::control {
namespace {

using detail::right_angle;
using detail::zero;

}  // namespace

std::vector<std::string> leg_structure_problems(const DhChain& leg) {
  std::vector<std::string> p;
  if (leg.size() != 6 || leg.joints.size() != 6) {
    p.push_back(leg.name + ".links: the analytic leg solver needs 6 links and joints");
    return p;
  }
  auto key = [&](int i, const char* f) { return leg.name + ".links[" + std::to_string(i) + "]." + f; };
  for (int i = 0; i < 6; ++i) {
    if (!zero(leg.links[static_cast<std::size_t>(i)].d_m)) p.push_back(key(i, "d_m") + ": must be 0 (Table 3.4)");
  }
  for (int i : {0, 1, 4}) {
    if (!zero(leg.links[static_cast<std::size_t>(i)].a_m)) p.push_back(key(i, "a_m") + ": must be 0 (Table 3.4)");
    if (!right_angle(leg.links[static_cast<std::size_t>(i)].alpha_rad)) p.push_back(key(i, "alpha_deg") + ": must be +-90");
  }
  for (int i : {2, 3, 5}) {
    if (!zero(leg.links[static_cast<std::size_t>(i)].alpha_rad)) p.push_back(key(i, "alpha_deg") + ": must be 0");
  }
  if (!(leg.links[2].a_m > 0 && leg.links[3].a_m > 0)) p.push_back(leg.name + ": thigh and shank lengths must be > 0");
  return p;
}

IkResult solve_leg_ik(const DhChain& leg, const Pose& X_BF, const Eigen::Ref<const Eigen::VectorXd>& q_seed,
                      const IkOptions& opt) {
  const std::vector<std::string> problems = leg_structure_problems(leg);
  if (!problems.empty()) {
    std::string msg = leg.name + ": chain unsuitable for the analytic leg solver:";
    for (const std::string& s : problems) msg += "\n  " + s;
    throw std::invalid_argument(msg);
  }
  if (q_seed.size() != 6) {
    throw std::invalid_argument(leg.name + ": expected 6 seed angles, got " + std::to_string(q_seed.size()));
  }
  const double L3 = leg.links[2].a_m, L4 = leg.links[3].a_m, L6 = leg.links[5].a_m;
  const Pose X_B6 = X_BF * leg.X_nT.inverse();
  const Vec3 x6 = X_B6.linear().col(0);
  const Vec3 z5 = X_B6.linear().col(2);
  const Vec3 A = X_B6.translation() - L6 * x6;  // ankle centre
  const Vec3 H = leg.X_B0.translation();
  const Vec3 x0 = leg.X_B0.linear().col(0), z0 = leg.X_B0.linear().col(2);
  const Vec3 D = A - H;
  const double c = D.norm();
  IkResult result;
  result.q = JointVector::Zero(6);
  if (c > L3 + L4 + 1e-12 || c < std::abs(L3 - L4) - 1e-12 || c < 1e-9) {
    result.status = IkStatus::kUnreachable;
    return result;
  }
  Vec3 n2 = D.cross(z5);
  if (n2.norm() < 1e-9) {  // the leg along the ankle-roll axis: not a walking posture
    result.status = IkStatus::kUnreachable;
    return result;
  }
  n2.normalize();
  const double cos_b = std::clamp((L3 * L3 + c * c - L4 * L4) / (2.0 * L3 * c), -1.0, 1.0);
  const double beta = std::acos(cos_b);
  const Vec3 Dn = D / c;

  JointVector cand[detail::kMaxCandidates];
  int count = 0;
  Vec3 x[7], z[7];
  x[0] = x0;
  z[0] = z0;
  x[6] = x6;
  z[5] = z5;
  for (int s2 = 0; s2 < 2; ++s2) {
    const Vec3 zp = s2 == 0 ? n2 : Vec3(-n2);  // pitch axes z2 = z3 = z4
    z[2] = z[3] = z[4] = zp;
    Vec3 n1 = z0.cross(zp);
    if (n1.norm() < 1e-9) continue;
    n1.normalize();
    for (int sk = 0; sk < (beta > 0 ? 2 : 1); ++sk) {
      const double b = sk == 0 ? beta : -beta;
      const Vec3 thigh = std::cos(b) * Dn + std::sin(b) * zp.cross(Dn);
      const Vec3 K = H + L3 * thigh;
      x[3] = thigh;
      x[4] = (A - K).normalized();
      x[5] = detail::x_axis_between(leg.links[4], z[4], z[5]);
      for (int s1 = 0; s1 < 2; ++s1) {
        z[1] = s1 == 0 ? n1 : Vec3(-n1);
        x[1] = detail::x_axis_between(leg.links[0], z[0], z[1]);
        x[2] = detail::x_axis_between(leg.links[1], z[1], z[2]);
        detail::angles_from_axes(leg, x, z, cand[count++]);
      }
    }
  }
  const bool ok = detail::select_candidate(leg, X_BF, cand, count, q_seed, opt, result);
  if (ok || !opt.dls_fallback) return result;
  IkResult r2 = solve_ik_dls(leg, X_BF, result.q, opt);
  r2.geometric_solutions = count;
  return r2.status == IkStatus::kSolved ? r2 : result;
}

Pose pelvis_pose_for(const RobotDescription& robot, const WalkingReference& ref) {
  Pose X_WB = Pose::Identity();
  X_WB.linear() = Eigen::AngleAxisd(ref.pelvis_yaw_rad, Vec3::UnitZ()).toRotationMatrix();
  X_WB.translation() = ref.p_W_com - X_WB.linear() * robot.p_BCoM;
  return X_WB;
}

bool leg_angles_for(const RobotDescription& robot, const WalkingReference& ref, Eigen::Ref<Eigen::VectorXd> q_right,
                    Eigen::Ref<Eigen::VectorXd> q_left, const IkOptions& options) {
  const Pose X_BW = pelvis_pose_for(robot, ref).inverse();
  const IkResult r = solve_leg_ik(robot.right_leg, X_BW * ref.X_WF_right, q_right, options);
  const IkResult l = solve_leg_ik(robot.left_leg, X_BW * ref.X_WF_left, q_left, options);
  if (r.status == IkStatus::kSolved) q_right = r.q;
  if (l.status == IkStatus::kSolved) q_left = l.q;
  return r.status == IkStatus::kSolved && l.status == IkStatus::kSolved;
}

}  // namespace vgrasp::control

// Arm IK benchmark: our analytic solver (vgrasp::control::solve_arm_ik) against orocos
// KDL's ChainIkSolverPos_NR_JL and ChainIkSolverPos_LMA on the same chain (SURALP's right
// arm, built from the same DH rows) and the same targets: FK of seeded random in-limit
// configurations, every solver started from the same seed (q = 0).
// Success = FK of the answer within 1e-5 m and 1e-4 rad of the target; "in limits" also
// requires every joint inside its limits. Prints solve rates and median / p95 time.
// Then KDL as its users run it for a robot with joint limits (as TRAC-IK does): restarts
// from random in-limit configurations until an in-limit solution or a time budget (1 ms,
// 5 ms), on the first 2000 targets; and 1000 unreachable targets (a reachable pose moved
// 1 m further out), where a solver must say "no": its rate of (wrong) answers and its time.
// Usage: arm_ik_bench [n_targets=10000]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include "vgrasp/control/arm_ik.hpp"

using namespace vgrasp;
using namespace vgrasp::control;

namespace {

KDL::Frame to_kdl(const Pose& X) {
  const Mat3& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(X.translation().x(), X.translation().y(), X.translation().z()));
}

KDL::Chain to_kdl(const DhChain& c) {
  KDL::Chain k;
  k.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(c.X_B0)));
  for (const DhLink& l : c.links) {
    k.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::DH(l.a_m, l.alpha_rad, l.d_m, l.theta_offset_rad)));
  }
  k.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(c.X_nT)));
  return k;
}

struct Stats {
  const char* name;
  int reached = 0, in_limits = 0, n = 0;
  std::vector<double> us;
};

void print(Stats& s) {
  std::sort(s.us.begin(), s.us.end());
  std::printf("  %-34s solve rate %7.3f %%  in limits %7.3f %%  median %8.2f us  p95 %8.2f us\n", s.name,
              100.0 * s.reached / s.n, 100.0 * s.in_limits / s.n, s.us[s.us.size() / 2], s.us[s.us.size() * 95 / 100]);
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 10000;
  const RobotDescription robot = suralp_description();
  const DhChain& arm = robot.right_arm;
  const KDL::Chain chain = to_kdl(arm);
  KDL::JntArray qmin(6), qmax(6);
  for (int i = 0; i < 6; ++i) {
    qmin(static_cast<unsigned>(i)) = arm.joints[static_cast<std::size_t>(i)].min_rad;
    qmax(static_cast<unsigned>(i)) = arm.joints[static_cast<std::size_t>(i)].max_rad;
  }
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv ikv(chain);
  KDL::ChainIkSolverPos_NR_JL nr_jl(chain, qmin, qmax, fk, ikv, 500, 1e-6);
  KDL::ChainIkSolverPos_LMA lma(chain, 1e-6, 500);

  std::mt19937 rng(2024);
  std::vector<Vec6d> configs(static_cast<std::size_t>(n));
  for (auto& q : configs) {
    for (int i = 0; i < 6; ++i) {
      std::uniform_real_distribution<double> u(arm.joints[static_cast<std::size_t>(i)].min_rad,
                                               arm.joints[static_cast<std::size_t>(i)].max_rad);
      q[i] = u(rng);
    }
  }
  // Check that both chains agree before timing anything.
  double fk_diff = 0;
  for (int i = 0; i < std::min(n, 100); ++i) {
    KDL::JntArray q(6);
    for (int j = 0; j < 6; ++j) q(static_cast<unsigned>(j)) = configs[static_cast<std::size_t>(i)][j];
    KDL::Frame F;
    fk.JntToCart(q, F);
    const Pose X = forward_kinematics(arm, configs[static_cast<std::size_t>(i)]);
    for (int r = 0; r < 3; ++r) {
      fk_diff = std::max(fk_diff, std::abs(F.p(r) - X.translation()[r]));
      for (int c = 0; c < 3; ++c) fk_diff = std::max(fk_diff, std::abs(F.M(r, c) - X.linear()(r, c)));
    }
  }
  std::printf("arm IK benchmark: %d targets (FK of random in-limit configurations, seed 2024), seed q = 0\n", n);
  std::printf("  KDL chain vs our FK: max difference %.2e\n", fk_diff);

  auto check = [&](const Vec6d& q, const Pose& target, Stats& s) {
    const Pose X = forward_kinematics(arm, q);
    const bool ok = (X.translation() - target.translation()).norm() <= 1e-5 && rotation_angle_between(X, target) <= 1e-4;
    s.reached += ok;
    s.in_limits += ok && within_limits(arm, q, -1e-9);
    ++s.n;
  };
  Stats ours{"vgrasp analytic (solve_arm_ik)"}, s_nr{"KDL ChainIkSolverPos_NR_JL"}, s_lma{"KDL ChainIkSolverPos_LMA"};
  std::vector<Pose> targets;
  for (const Vec6d& qt : configs) targets.push_back(forward_kinematics(arm, qt));
  // Each solver runs over all targets in its own loop (warm caches for every solver).
  for (const Pose& target : targets) {
    const auto t0 = std::chrono::steady_clock::now();
    const IkResult r = solve_arm_ik(arm, target, Vec6d::Zero());
    const auto t1 = std::chrono::steady_clock::now();
    ours.us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    if (r.status == IkStatus::kSolved) {
      check(r.q, target, ours);
    } else {
      ++ours.n;
    }
  }
  for (int which = 0; which < 2; ++which) {
    Stats& s = which == 0 ? s_nr : s_lma;
    for (const Pose& target : targets) {
      const KDL::Frame Ft = to_kdl(target);
      KDL::JntArray q0(6), q(6);
      const auto t0 = std::chrono::steady_clock::now();
      const int rc = which == 0 ? nr_jl.CartToJnt(q0, Ft, q) : lma.CartToJnt(q0, Ft, q);
      const auto t1 = std::chrono::steady_clock::now();
      s.us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      Vec6d qv;
      for (int j = 0; j < 6; ++j) qv[j] = wrap_angle(q(static_cast<unsigned>(j)));
      if (rc >= 0) {
        check(qv, target, s);
      } else {
        ++s.n;
      }
    }
  }
  print(ours);
  print(s_nr);
  print(s_lma);

  // KDL with random restarts until a time budget. As TRAC-IK does, the budget is checked
  // during an attempt, not only between attempts: an attempt runs in chunks of a few
  // iterations, each continuing from the previous chunk's iterate, with the clock read
  // between chunks (NR_JL 6 x 5 = 30 iterations per attempt). LMA keeps its damping between
  // iterations, which a chunk would reset, so it runs its 100 iterations as one (an attempt
  // takes a few hundred microseconds here).
  constexpr int kNrChunk = 5, kNrChunks = 6, kLmaChunk = 100, kLmaChunks = 1;
  KDL::ChainIkSolverPos_NR_JL nr_jl_short(chain, qmin, qmax, fk, ikv, kNrChunk, 1e-6);
  KDL::ChainIkSolverPos_LMA lma_short(chain, 1e-6, kLmaChunk);
  const int n_restart = std::min(n, 2000);
  std::mt19937 restart_rng(7);
  auto random_q = [&](KDL::JntArray& q) {
    for (int j = 0; j < 6; ++j) {
      std::uniform_real_distribution<double> u(arm.joints[static_cast<std::size_t>(j)].min_rad,
                                               arm.joints[static_cast<std::size_t>(j)].max_rad);
      q(static_cast<unsigned>(j)) = u(restart_rng);
    }
  };
  // One target: restarts (the first from q = 0) until an in-limit answer within tolerance or
  // the budget is spent. Returns whether it solved; `us` the time taken; `answered` whether
  // any in-limit answer was returned (for unreachable targets every answer is wrong).
  auto kdl_restarts = [&](int which, const Pose& target, double budget_us, double& us, int& attempts) {
    const KDL::Frame Ft = to_kdl(target);
    KDL::JntArray q0(6), q(6);
    attempts = 0;
    const auto t0 = std::chrono::steady_clock::now();
    bool solved = false;
    auto spent = [&] { return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count(); };
    for (;;) {
      if (attempts > 0) random_q(q0);
      ++attempts;
      int rc = -1;
      for (int chunk = 0; chunk < (which == 0 ? kNrChunks : kLmaChunks); ++chunk) {
        rc = which == 0 ? nr_jl_short.CartToJnt(q0, Ft, q) : lma_short.CartToJnt(q0, Ft, q);
        if (rc >= 0 || spent() >= budget_us) break;
        q0 = q;  // continue from this chunk's iterate
      }
      if (rc >= 0) {
        Vec6d qv;
        for (int j = 0; j < 6; ++j) qv[j] = wrap_angle(q(static_cast<unsigned>(j)));
        const Pose X = forward_kinematics(arm, qv);
        if ((X.translation() - target.translation()).norm() <= 1e-5 && rotation_angle_between(X, target) <= 1e-4 &&
            within_limits(arm, qv, -1e-9)) {
          solved = true;
          break;
        }
      }
      if (spent() >= budget_us) break;
    }
    us = spent();
    return solved;
  };
  std::printf("KDL with random restarts until an in-limit solution or the budget, checked every few iterations (first %d targets; NR_JL 30, LMA 100 iterations per attempt):\n",
              n_restart);
  for (const double budget_us : {1000.0, 5000.0}) {
    for (int which = 0; which < 2; ++which) {
      Stats s{which == 0 ? "KDL NR_JL + restarts" : "KDL LMA + restarts"};
      long total_attempts = 0;
      for (int i = 0; i < n_restart; ++i) {
        double us = 0;
        int attempts = 0;
        const bool ok = kdl_restarts(which, targets[static_cast<std::size_t>(i)], budget_us, us, attempts);
        s.reached += ok;
        s.in_limits += ok;
        ++s.n;
        s.us.push_back(us);
        total_attempts += attempts;
      }
      std::printf("  budget %4.0f ms: ", budget_us / 1000);
      print(s);
      std::printf("                   mean attempts %.1f\n", static_cast<double>(total_attempts) / n_restart);
    }
  }

  // Unreachable targets: a reachable pose moved 1 m further from the shoulder.
  const int n_far = std::min(n, 1000);
  const Vec3 shoulder = arm.X_B0.translation();
  std::vector<Pose> far_targets;
  for (int i = 0; i < n_far; ++i) {
    Pose X = targets[static_cast<std::size_t>(i)];
    Vec3 out = X.translation() - shoulder;
    if (out.norm() < 1e-6) out = Vec3::UnitX();
    X.translation() += out.normalized() * 1.0;
    far_targets.push_back(X);
  }
  std::printf("unreachable targets (%d: reachable poses moved 1 m further out); a solver must answer no:\n", n_far);
  {
    Stats s{"vgrasp analytic (solve_arm_ik)"};
    int answered = 0;
    for (const Pose& target : far_targets) {
      const auto t0 = std::chrono::steady_clock::now();
      const IkResult r = solve_arm_ik(arm, target, Vec6d::Zero());
      const auto t1 = std::chrono::steady_clock::now();
      s.us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      answered += r.status == IkStatus::kSolved;
      ++s.n;
    }
    std::sort(s.us.begin(), s.us.end());
    std::printf("  %-34s answered (wrongly) %5.1f %%  median %8.2f us  p95 %8.2f us\n", s.name, 100.0 * answered / s.n,
                s.us[s.us.size() / 2], s.us[s.us.size() * 95 / 100]);
  }
  for (const double budget_us : {1000.0, 5000.0}) {
    for (int which = 0; which < 2; ++which) {
      Stats s{which == 0 ? "KDL NR_JL + restarts" : "KDL LMA + restarts"};
      int answered = 0;
      for (int i = 0; i < std::min(n_far, 300); ++i) {  // each costs the whole budget
        double us = 0;
        int attempts = 0;
        answered += kdl_restarts(which, far_targets[static_cast<std::size_t>(i)], budget_us, us, attempts);
        s.us.push_back(us);
        ++s.n;
      }
      std::sort(s.us.begin(), s.us.end());
      std::printf("  budget %4.0f ms: %-22s answered (wrongly) %5.1f %%  median %8.2f us  p95 %8.2f us (%d targets)\n",
                  budget_us / 1000, s.name, 100.0 * answered / s.n, s.us[s.us.size() / 2], s.us[s.us.size() * 95 / 100], s.n);
    }
  }
  return 0;
}

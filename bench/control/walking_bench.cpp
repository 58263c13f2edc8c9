// Walking benchmark: per-tick cost of next() and ZMP tracking error (ZMP of the generated
// CoM, c - (z_c/g) c_dd, against the reference) of both generators on one plan: 2 s
// standing, start, 10 swings (B = 0.1 m, T = 1 s, tau = 0.2 s, b = 0.04 m, A = 0.1 m) on a
// path of 0.3 m straight, 0.4 m of a 1 m right arc, straight on; stop; 2 s standing.
// dt = 5 ms. Usage: walking_bench [repeats=50]

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <vector>

#include "vgrasp/control/walking.hpp"

using namespace vgrasp;
using namespace vgrasp::control;

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 50;
  WalkingParams p;
  const double inf = std::numeric_limits<double>::infinity();
  const FootstepPlan plan =
      make_footstep_plan(p, 10, PathMap({PathSegment{0.3, inf}, PathSegment{0.4, 1.0}, PathSegment{inf, inf}}));
  std::printf("walking benchmark: plan %.2f s, dt %.3f s, %d repeats (best of)\n", plan.duration_s, p.dt_s, repeats);
  struct Case {
    const char* label;
    std::unique_ptr<WalkingPatternGenerator> g;
  };
  std::vector<Case> cases;
  cases.push_back({"preview (Kajita 2003, 1.6 s)", std::make_unique<PreviewWalkingGenerator>()});
  cases.push_back({"fourier K=100, turn-corrected", std::make_unique<FourierWalkingGenerator>(100, true)});
  cases.push_back({"fourier K=30, turn-corrected", std::make_unique<FourierWalkingGenerator>(30, true)});
  cases.push_back({"fourier K=100, thesis mapping", std::make_unique<FourierWalkingGenerator>(100, false)});
  for (Case& c : cases) {
    double best_tick_us = 1e9, best_reset_ms = 1e9, rms = 0, mx = 0;
    int ticks = 0;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      c.g->reset(plan);
      const auto t1 = std::chrono::steady_clock::now();
      WalkingReference ref;
      double sum = 0;
      double m = 0;
      int n = 0;
      while (c.g->next(ref)) {
        const double e = (ref.p_W_zmp_lipm - ref.p_W_zmp_ref).norm();
        sum += e * e;
        m = std::max(m, e);
        ++n;
      }
      const auto t2 = std::chrono::steady_clock::now();
      best_reset_ms = std::min(best_reset_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
      best_tick_us = std::min(best_tick_us, std::chrono::duration<double, std::micro>(t2 - t1).count() / n);
      rms = std::sqrt(sum / n);
      mx = m;
      ticks = n;
    }
    std::printf("  %-32s ticks %5d  per tick %6.3f us (incl. error bookkeeping)  reset %7.2f ms  ZMP rms %.3f mm  max %.3f mm\n",
                c.label, ticks, best_tick_us, best_reset_ms, 1e3 * rms, 1e3 * mx);
  }
  return 0;
}

// render_bench: the simulator's head-camera frame (640×480, calibrated intrinsics and
// distortion, table, wall, clutter, noise) — the cost that bounds the fast mode's speed
// (issue 5: ≥ 20× real time). Box at 0.6, 1.2 and 2.5 m; OpenCV with 1 thread and with
// its default pool (renders use cv::parallel_for_).
//   build/bench/sim/render_bench [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "vgrasp/sim/world.hpp"

namespace {

using namespace vgrasp;

void BM_RenderCameraFrame(benchmark::State& state) {
  const double distance = state.range(0) / 10.0;
  const int threads = static_cast<int>(state.range(1));
  const int saved = cv::getNumThreads();
  cv::setNumThreads(threads);
  sim::WorldConfig wc;
  wc.placement.distance_m = distance;
  sim::World world(control::suralp_description(), wc);
  for (auto _ : state) {
    auto img = world.render_camera();
    benchmark::DoNotOptimize(img.bgr.data);
  }
  state.SetLabel("box at " + std::to_string(distance).substr(0, 3) + " m, " +
                 (threads > 0 ? std::to_string(threads) + " OpenCV thread(s)" : std::string("default OpenCV threads")));
  cv::setNumThreads(saved);
}
BENCHMARK(BM_RenderCameraFrame)
    ->ArgsProduct({{6, 12, 25}, {1, -1}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

}  // namespace

// Triangulating 10,000 point pairs through the paper's H_L/H_R (metres):
// vgrasp::stereo::triangulate_batch (Eq. (3), closed-form 3×3 normal
// equations) vs cv::triangulatePoints (SVD per point) on the same pairs.
// Before timing, checks the two agree (max difference printed; aborts > 1 µm).
#include <cstdio>
#include <cstdlib>
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>

#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/triangulation.hpp"

namespace {

using namespace vgrasp;
using namespace vgrasp::stereo;

constexpr int kN = 10000;

struct Data {
  Mat34 PL = paper::H_L_m(), PR = paper::H_R_m();
  Eigen::Matrix2Xd uvL, uvR;
  cv::Mat cvPL, cvPR, cvL, cvR;
  Data()
      : uvL(2, kN),
        uvR(2, kN),
        cvPL(3, 4, CV_64F),
        cvPR(3, 4, CV_64F),
        cvL(2, kN, CV_64F),
        cvR(2, kN, CV_64F) {
    const auto plate = paper::calibration_plate_points_m();
    const Vec3 c = plate[49];
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-0.015, 0.015);
    std::normal_distribution<double> g(0.0, 0.2);
    for (int i = 0; i < kN; ++i) {
      const Vec3 p = c + Vec3(u(rng), u(rng), 3 * u(rng));
      uvL.col(i) = project(PL, p) + Vec2(g(rng), g(rng));
      uvR.col(i) = project(PR, p) + Vec2(g(rng), g(rng));
    }
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k) {
        cvPL.at<double>(r, k) = PL(r, k);
        cvPR.at<double>(r, k) = PR(r, k);
      }
    for (int i = 0; i < kN; ++i)
      for (int r = 0; r < 2; ++r) {
        cvL.at<double>(r, i) = uvL(r, i);
        cvR.at<double>(r, i) = uvR(r, i);
      }
  }
};

const Data& data() {
  static const Data d;
  return d;
}

void check_agreement() {
  const Data& d = data();
  Eigen::Matrix3Xd X(3, kN);
  triangulate_batch(d.PL, d.PR, d.uvL, d.uvR, X);
  cv::Mat out;
  cv::triangulatePoints(d.cvPL, d.cvPR, d.cvL, d.cvR, out);
  double worst = 0;
  for (int i = 0; i < kN; ++i) {
    const double w = out.at<double>(3, i);
    const Vec3 c(out.at<double>(0, i) / w, out.at<double>(1, i) / w, out.at<double>(2, i) / w);
    worst = std::max(worst, (c - X.col(i)).norm());
  }
  std::printf("max |Eq.(3) batch - cv::triangulatePoints| over %d pairs: %.3g m\n", kN, worst);
  if (!(worst < 1e-6)) {
    std::fprintf(stderr, "results disagree\n");
    std::exit(1);
  }
}

void BM_Eq3Batch(benchmark::State& st) {
  const Data& d = data();
  Eigen::Matrix3Xd X(3, kN);
  for (auto _ : st) {
    triangulate_batch(d.PL, d.PR, d.uvL, d.uvR, X);
    benchmark::DoNotOptimize(X.data());
  }
  st.SetItemsProcessed(st.iterations() * kN);
}
BENCHMARK(BM_Eq3Batch)->Unit(benchmark::kMicrosecond);

void BM_Eq3BatchRefined(benchmark::State& st) {
  const Data& d = data();
  Eigen::Matrix3Xd X(3, kN);
  for (auto _ : st) {
    triangulate_batch_refined(d.PL, d.PR, d.uvL, d.uvR, X, 3);
    benchmark::DoNotOptimize(X.data());
  }
  st.SetItemsProcessed(st.iterations() * kN);
}
BENCHMARK(BM_Eq3BatchRefined)->Unit(benchmark::kMicrosecond);

void BM_CvTriangulatePoints(benchmark::State& st) {
  const Data& d = data();
  cv::Mat out;
  for (auto _ : st) {
    cv::triangulatePoints(d.cvPL, d.cvPR, d.cvL, d.cvR, out);
    benchmark::DoNotOptimize(out.data);
  }
  st.SetItemsProcessed(st.iterations() * kN);
}
BENCHMARK(BM_CvTriangulatePoints)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  check_agreement();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// The pixel fit of a small quadrilateral (quad_fit.hpp) on images drawn here without its
// model: each pixel the exact share of its area inside the polygon (32 × 32 samples), then
// OpenCV's Gaussian blur and Gaussian noise. The model's product of edge profiles is not
// how these images are made, so its bias at acute corners shows.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/quad_fit.hpp"

namespace vgrasp::vision {
namespace {

using Vec2 = Eigen::Vector2d;
using Quad = std::array<Vec2, 4>;

bool inside(const Quad& q, const Vec2& p) {
  for (std::size_t k = 0; k < 4; ++k) {
    const Vec2 e = q[(k + 1) % 4] - q[k], u = p - q[k];
    if (e.x() * u.y() - e.y() * u.x() < 0) return false;  // clockwise in y-down: inside on the right
  }
  return true;
}

// level_out + contrast × coverage, blurred, plus noise; pixel (x, y) centred at (x, y).
cv::Mat draw(const Quad& q, int w, int h, double blur_px, double noise, double level_out, double contrast,
             std::mt19937& rng, const Quad* second = nullptr, double second_level = 0) {
  cv::Mat img(h, w, CV_32F);
  constexpr int S = 32;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int n = 0, n2 = 0;
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) {
          const Vec2 p(x - 0.5 + (i + 0.5) / S, y - 0.5 + (j + 0.5) / S);
          n += inside(q, p);
          if (second) n2 += inside(*second, p) && !inside(q, p);
        }
      img.at<float>(y, x) = static_cast<float>(level_out + contrast * n / double(S * S) + second_level * n2 / double(S * S));
    }
  if (blur_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), blur_px);
  std::normal_distribution<double> g(0, noise);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<float>(y, x) += static_cast<float>(g(rng));
  return img;
}

// A square of side `side` seen tilted: its image is foreshortened to `squash` of its width
// across one axis, turned by `roll` in the image, centred at c.
Quad parallelogram(const Vec2& c, double side, double squash, double roll, double shear) {
  Quad q;
  const std::array<Vec2, 4> unit = {Vec2(-0.5, -0.5), Vec2(0.5, -0.5), Vec2(0.5, 0.5), Vec2(-0.5, 0.5)};
  const Eigen::Rotation2Dd R(roll);
  for (std::size_t k = 0; k < 4; ++k) {
    Vec2 u = unit[k];
    u.x() += shear * u.y();
    u.y() *= squash;
    q[k] = c + R * (side * u);
  }
  return q;
}

struct Trial {
  double rms_err = 0, max_err = 0;
  double nees = 0;  // mean per corner coordinate (1 expected)
  int ok = 0, n = 0;
  double mean_us = 0, mean_iterations = 0;
};

Trial run(int count, double side, double squash, double blur, double noise, double init_err, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  Trial t;
  double se = 0, nees = 0, us = 0;
  int coords = 0;
  for (int i = 0; i < count; ++i) {
    const Vec2 c(20 + 0.5 * U(rng), 20 + 0.5 * U(rng));
    const Quad q = parallelogram(c, side, squash, M_PI * U(rng), 0.3 * U(rng));
    const cv::Mat img = draw(q, 40, 40, blur, noise, 60, 120, rng);
    Quad init = q;
    for (auto& p : init) p += init_err * Vec2(U(rng), U(rng));
    const auto t0 = std::chrono::steady_clock::now();
    const QuadFitResult r = fit_quad_to_pixels(img, Vec2::Zero(), init);
    us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    ++t.n;
    t.mean_iterations += r.iterations / double(count);
    if (!r.ok) continue;
    ++t.ok;
    Eigen::Matrix<double, 8, 1> e;
    for (int k = 0; k < 4; ++k) e.segment<2>(2 * k) = r.corners[static_cast<std::size_t>(k)] - q[static_cast<std::size_t>(k)];
    for (int k = 0; k < 4; ++k) {
      const Vec2 ek = e.segment<2>(2 * k);
      se += ek.squaredNorm();
      t.max_err = std::max(t.max_err, ek.norm());
      nees += ek.dot(r.covariance.block<2, 2>(2 * k, 2 * k).inverse() * ek);
      coords += 2;
    }
  }
  t.rms_err = std::sqrt(se / std::max(1, coords / 2));
  t.nees = nees / std::max(1, coords);
  t.mean_us = us / count;
  std::printf("side %.0f squash %.2f blur %.1f noise %.0f init %.1f px: ok %d/%d, corner rms %.3f px (max %.3f), "
              "NEES %.2f per coordinate, %.0f us per fit (%.1f iterations)\n",
              side, squash, blur, noise, init_err, t.ok, t.n, t.rms_err, t.max_err, t.nees, t.mean_us, t.mean_iterations);
  return t;
}

TEST(QuadFit, FindsTheCornersOfAThinForeshortenedSquareFromRoughStarts) {
  // A 5 cm marker 2 m away tilted 55°: about 15 × 8.6 px. Starts 1.5 px off per coordinate.
  // Measured: 0.070 px rms, worst 0.17 px.
  const Trial t = run(60, 15, 0.57, 0.8, 3.0, 1.5, 1);
  EXPECT_EQ(t.ok, t.n);
  EXPECT_LT(t.rms_err, 0.10);
  EXPECT_LT(t.max_err, 0.3);
}

TEST(QuadFit, ItsBiasIsSmallWithoutNoise) {
  // The model's product of edge profiles against the exact area-and-blur image: what is left
  // without noise is its bias. Measured: 0.028 px rms on squares, 0.040 px on the sheared,
  // squashed ones (corners of 60° to 120°).
  const Trial square = run(20, 14, 1.0, 0.7, 0.0, 0.8, 2);
  EXPECT_EQ(square.ok, square.n);
  EXPECT_LT(square.rms_err, 0.04);
  const Trial squashed = run(20, 14, 0.5, 0.7, 0.0, 0.8, 2);
  EXPECT_EQ(squashed.ok, squashed.n);
  EXPECT_LT(squashed.rms_err, 0.055);
}

TEST(QuadFit, ItsCovarianceMatchesItsErrors) {
  // Normalised error squared per corner coordinate, 1 expected (measured 1.23).
  const Trial t = run(200, 16, 0.6, 0.9, 4.0, 1.0, 3);
  EXPECT_EQ(t.ok, t.n);
  EXPECT_GT(t.nees, 0.6);
  EXPECT_LT(t.nees, 1.6);
}

TEST(QuadFit, AnotherEdgeInTheWindowMovesTheCornersLittle) {
  // The marker nearly fills its box's face: the face's border runs 2 px outside one edge,
  // the background beyond it darker.
  std::mt19937 rng(4);
  const Quad q = parallelogram(Vec2(20, 20), 14, 0.6, 0.2, 0.1);
  // A dark band on one side: everything below a line 2.5 px past edge 2 is 40 darker.
  cv::Mat img = draw(q, 40, 40, 0.8, 2.0, 60, 120, rng);
  const Vec2 e = (q[3] - q[2]).normalized(), n_out(e.y(), -e.x());
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x)
      if ((Vec2(x, y) - q[2]).dot(n_out) > 2.5) img.at<float>(y, x) -= 40;
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.5);
  Quad init = q;
  for (auto& p : init) p += Vec2(0.8, -0.6);
  const QuadFitResult r = fit_quad_to_pixels(img, Vec2::Zero(), init);
  ASSERT_TRUE(r.ok) << r.failure;
  for (std::size_t k = 0; k < 4; ++k) EXPECT_LT((r.corners[k] - q[k]).norm(), 0.3) << "corner " << k;
}

TEST(QuadFit, AFlatPatchIsRefused) {
  std::mt19937 rng(5);
  const Quad q = parallelogram(Vec2(20, 20), 14, 0.6, 0.2, 0.1);
  const cv::Mat img = draw(q, 40, 40, 0.8, 2.0, 60, 0.0, rng);
  Quad init = q;
  const QuadFitResult r = fit_quad_to_pixels(img, Vec2::Zero(), init);
  // Either refused outright or fitted to no contrast: never a confident quadrilateral.
  if (r.ok) {
    EXPECT_LT(r.contrast, 10.0);
  }
}

TEST(QuadFit, AWindowOutsideTheImageIsRefused) {
  std::mt19937 rng(6);
  const Quad q = parallelogram(Vec2(4, 20), 14, 0.6, 0.2, 0.1);
  const cv::Mat img = draw(q, 40, 40, 0.8, 2.0, 60, 120, rng);
  const QuadFitResult r = fit_quad_to_pixels(img, Vec2::Zero(), q);
  EXPECT_FALSE(r.ok);
  EXPECT_STREQ(r.failure, "window leaves the image");
}

}  // namespace
}  // namespace vgrasp::vision

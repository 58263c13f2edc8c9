#include "vgrasp/stereo/edge_features.hpp"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A dark image with a bright quadrilateral whose corner (120.3, 90.7) is
// formed by edges at 20° and 100° (exact sub-pixel geometry), blurred and noisy.
struct Corner {
  cv::Mat img;
  Vec2 corner{120.3, 90.7};
  Vec2 d1{std::cos(20 * kDeg), std::sin(20 * kDeg)}, d2{std::cos(100 * kDeg), std::sin(100 * kDeg)};
  explicit Corner(double noise = 2.0, unsigned seed = 1) : img(240, 320, CV_8U, cv::Scalar(40)) {
    fill_polygon_aa(img, {corner, corner + 150 * d1, corner + 150 * d1 + 150 * d2, corner + 150 * d2}, 200);
    blur_and_noise(img, 0.8, noise, seed);
  }
  // Rectangle around the middle of edge k (excluding the corner).
  cv::Rect rect(int k) const {
    const Vec2 m = corner + 45 * (k == 0 ? d1 : d2);
    return {static_cast<int>(m.x()) - 15, static_cast<int>(m.y()) - 15, 30, 30};
  }
};

double line_offset(const Line2& L, const Vec2& p0, const Vec2& dir) {
  // Distance of the true line (p0, dir) from the fitted one, at the fitted centroid.
  const Vec2 n(-dir.y(), dir.x());
  return std::abs(n.dot(L.point - p0));
}

TEST(EdgeFeatures, EveryOperatorFindsAStraightEdgeToSubPixel) {
  const Corner c;
  for (auto [op, thr] : {std::pair{EdgeOperator::kRoberts, 30.0}, {EdgeOperator::kSobel, 30.0},
                         {EdgeOperator::kLaplacian, 30.0}, {EdgeOperator::kKirsch, 30.0},
                         {EdgeOperator::kThreshold, 120.0}}) {
    EdgeOptions o;
    o.op = op;
    o.threshold = thr;
    const LineFeature f = fit_line_in_rect(c.img, c.rect(0), o);
    ASSERT_EQ(f.status, FeatureStatus::kOk) << static_cast<int>(op) << " " << f.reason;
    const double off = line_offset(f.line, c.corner, c.d1);
    const double ang = std::acos(std::min(1.0, std::abs(f.line.direction.dot(c.d1))));
    std::printf("operator %d: %d points, offset %.3f px, angle %.3f deg, rms %.3f px\n",
                static_cast<int>(op), f.line.n_points, off, ang / kDeg, f.line.rms_residual);
    EXPECT_LT(off, 0.15) << static_cast<int>(op);
    EXPECT_LT(ang, 0.5 * kDeg) << static_cast<int>(op);
  }
}

TEST(EdgeFeatures, VertexIsTheSubPixelIntersectionOfTwoFittedLines) {
  const Corner c;
  EdgeOptions o;
  const LineFeature a = fit_line_in_rect(c.img, c.rect(0), o), b = fit_line_in_rect(c.img, c.rect(1), o);
  ASSERT_EQ(a.status, FeatureStatus::kOk);
  ASSERT_EQ(b.status, FeatureStatus::kOk);
  const Vertex2 v = intersect_lines({a.line, b.line});
  ASSERT_EQ(v.status, FeatureStatus::kOk);
  std::printf("vertex error %.3f px\n", (v.point_px - c.corner).norm());
  EXPECT_LT((v.point_px - c.corner).norm(), 0.25);
  EXPECT_LT(v.rms_residual, 1e-9);  // two lines meet exactly
}

TEST(EdgeFeatures, ThreeOrMoreLinesMeetInTheLeastSquaresPoint) {
  auto line_through = [](const Vec2& p, double deg) {
    std::vector<Vec2> pts{p, p + 10 * Vec2(std::cos(deg * kDeg), std::sin(deg * kDeg))};
    return *fit_line(pts);
  };
  const Vec2 p(10.25, -3.5);
  const Vertex2 v = intersect_lines({line_through(p, 0), line_through(p, 60), line_through(p, 130)});
  ASSERT_EQ(v.status, FeatureStatus::kOk);
  EXPECT_LT((v.point_px - p).norm(), 1e-9);
  // A third line off by 0.3 px: the point moves less than 0.3 and the residual is reported.
  const Vertex2 w = intersect_lines(
      {line_through(p, 0), line_through(p, 60), line_through(p + Vec2(0, 0.3), 130)});
  EXPECT_GT(w.rms_residual, 0.01);
  EXPECT_LT((w.point_px - p).norm(), 0.3);
}

TEST(EdgeFeatures, ParallelLinesAndTooFewLinesAreStatusesNotThrows) {
  const Line2 a = *fit_line({{0, 0}, {10, 0}}), b = *fit_line({{0, 1}, {10, 1.0001}});
  EXPECT_EQ(intersect_lines({a, b}).status, FeatureStatus::kLinesParallel);
  EXPECT_NE(intersect_lines({a, b}).reason.find("parallel"), std::string::npos);
  EXPECT_EQ(intersect_lines({a}).status, FeatureStatus::kTooFewPoints);
}

TEST(EdgeFeatures, DominantChainKeepsNoiseBlobsOutOfTheFit) {
  Corner c(2.0, 3);
  const cv::Rect r = c.rect(0);
  // Bright specks inside the rectangle, away from the edge.
  std::mt19937 rng(9);
  int drawn = 0;
  for (int k = 0; drawn < 6 && k < 1000; ++k) {
    const Vec2 p(r.x + 2 + rng() % (r.width - 6), r.y + 2 + rng() % (r.height - 6));
    const Vec2 n(-c.d1.y(), c.d1.x());
    if (std::abs(n.dot(p - c.corner)) < 6) continue;
    cv::rectangle(c.img, cv::Rect(static_cast<int>(p.x()), static_cast<int>(p.y()), 2, 2),
                  cv::Scalar(n.dot(p - c.corner) > 0 ? 40 : 200), cv::FILLED);
    ++drawn;
  }
  EdgeOptions o;
  const LineFeature kept = fit_line_in_rect(c.img, r, o);
  o.keep_dominant_chain = false;
  const LineFeature all = fit_line_in_rect(c.img, r, o);
  ASSERT_EQ(kept.status, FeatureStatus::kOk);
  ASSERT_EQ(all.status, FeatureStatus::kOk);
  std::printf("with region following: %d pts, rms %.3f px; without: %d pts, rms %.3f px\n",
              kept.line.n_points, kept.line.rms_residual, all.line.n_points, all.line.rms_residual);
  EXPECT_LT(kept.line.n_points, all.line.n_points);
  EXPECT_LT(kept.line.rms_residual, 0.2);
  EXPECT_GT(all.line.rms_residual, kept.line.rms_residual);
  EXPECT_LT(line_offset(kept.line, c.corner, c.d1), 0.15);
}

TEST(EdgeFeatures, EllipseFitRecoversARenderedEllipse) {
  cv::Mat img(240, 320, CV_8U, cv::Scalar(30));
  const Vec2 centre(160.4, 118.8);
  const double a = 60, b = 35, th = 25 * kDeg;
  // Q for ((R^T(x−c))_x/a)^2 + ((R^T(x−c))_y/b)^2 − 1.
  Eigen::Matrix2d R;
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  const Eigen::Matrix2d A = R * Eigen::Vector2d(1 / (a * a), 1 / (b * b)).asDiagonal() * R.transpose();
  Mat3 Q;
  Q.topLeftCorner<2, 2>() = A;
  Q.topRightCorner<2, 1>() = -A * centre;
  Q.bottomLeftCorner<1, 2>() = (-A * centre).transpose();
  Q(2, 2) = centre.dot(A * centre) - 1;
  fill_ellipse_aa(img, Q, 210);
  blur_and_noise(img, 0.8, 2.0, 5);
  EdgeOptions o;
  const EllipseFeature f = fit_ellipse_in_rect(img, cv::Rect(80, 50, 160, 140), o);
  ASSERT_EQ(f.status, FeatureStatus::kOk) << f.reason;
  const Ellipse2& e = f.ellipse_px;
  std::printf("ellipse: centre err %.3f px, a %.3f (60), b %.3f (35), angle %.3f deg, rms %.3f\n",
              (e.centre - centre).norm(), e.a, e.b, e.angle / kDeg, e.rms_residual);
  EXPECT_LT((e.centre - centre).norm(), 0.1);
  EXPECT_NEAR(e.a, a, 0.15);
  EXPECT_NEAR(e.b, b, 0.15);
  EXPECT_NEAR(std::remainder(e.angle - th, M_PI), 0.0, 0.3 * kDeg);
  // Through K: the same ellipse comes back in pixels.
  Mat3 K;
  K << 900, 3, 160, 0, 950, 120, 0, 0, 1;
  const EllipseFeature g = fit_ellipse_in_rect(img, cv::Rect(80, 50, 160, 140), o, K);
  ASSERT_EQ(g.status, FeatureStatus::kOk);
  ASSERT_TRUE(g.ellipse_norm.has_value());
  EXPECT_LT((g.ellipse_px.centre - centre).norm(), 0.1);
  EXPECT_NEAR(g.ellipse_px.a, a, 0.15);
}

TEST(EdgeFeatures, EllipseFitIsExactOnExactPoints) {
  std::vector<Vec2> pts;
  for (int i = 0; i < 40; ++i) {
    const double t = i * 2 * M_PI / 40;
    pts.emplace_back(5 + 3 * std::cos(t) * std::cos(0.3) - 1 * std::sin(t) * std::sin(0.3),
                     -2 + 3 * std::cos(t) * std::sin(0.3) + 1 * std::sin(t) * std::cos(0.3));
  }
  const auto e = fit_ellipse(pts);
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->a, 3, 1e-9);
  EXPECT_NEAR(e->b, 1, 1e-9);
  EXPECT_LT((e->centre - Vec2(5, -2)).norm(), 1e-9);
  EXPECT_LT(e->rms_residual, 1e-9);
  EXPECT_FALSE(fit_ellipse({{0, 0}, {1, 1}, {2, 2}}).has_value());
}

TEST(EdgeFeatures, VertexFromRectanglesNamesTheFailingRectangle) {
  const Corner c;
  const EdgeOptions o;
  const VertexFeature ok = vertex_from_rects(c.img, {c.rect(0), c.rect(1)}, o);
  ASSERT_EQ(ok.status, FeatureStatus::kOk) << ok.reason;
  EXPECT_LT((ok.vertex.point_px - c.corner).norm(), 0.25);
  const VertexFeature bad = vertex_from_rects(c.img, {c.rect(0), cv::Rect(5, 200, 20, 20)}, o);
  EXPECT_EQ(bad.status, FeatureStatus::kNoEdgeFound);
  EXPECT_EQ(bad.failed_rect, 1);
  EXPECT_NE(bad.reason.find("rectangle 1"), std::string::npos) << bad.reason;
  const VertexFeature par = vertex_from_rects(c.img, {c.rect(0), c.rect(0)}, o);
  EXPECT_EQ(par.status, FeatureStatus::kLinesParallel);
  EXPECT_EQ(par.failed_rect, -1);
}

TEST(EdgeFeatures, EmptyOrOutsideRectanglesAreReported) {
  const Corner c;
  EdgeOptions o;
  EXPECT_EQ(fit_line_in_rect(c.img, cv::Rect(1000, 1000, 20, 20), o).status,
            FeatureStatus::kRectOutsideImage);
  EXPECT_EQ(fit_line_in_rect(c.img, cv::Rect(5, 200, 20, 20), o).status, FeatureStatus::kNoEdgeFound);
  EXPECT_EQ(fit_ellipse_in_rect(c.img, cv::Rect(5, 200, 20, 20), o).status,
            FeatureStatus::kNoEdgeFound);
  cv::Mat color(10, 10, CV_8UC3);
  EXPECT_THROW(detect_edges(color, cv::Rect(0, 0, 5, 5), o), std::invalid_argument);
}

}  // namespace
}  // namespace vgrasp::stereo

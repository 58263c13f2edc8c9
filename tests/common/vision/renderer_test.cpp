#include "vgrasp/vision/renderer.hpp"

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/marker_types.hpp"
#include "vgrasp/vision/projection.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
CameraIntrinsics pinhole() {
  CameraIntrinsics c = default_synthetic_camera();
  c.distortion.clear();
  return c;
}
Pose facing(const Vec3& t) {  // O faces the camera: x_O = x_C, y_O = -y_C, z_O = -z_C
  Pose X = Pose::Identity();
  X.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X.translation() = t;
  return X;
}
}  // namespace

// Pixel-centre convention: a square covering [u0, u1] × [v0, v1] in continuous pixel
// coordinates has a coverage centroid at ((u0+u1)/2, (v0+v1)/2) and area (u1-u0)(v1-v0)
// only if pixel (i, j) covers [i-0.5, i+0.5] × [j-0.5, j+0.5] (OpenCV's convention).
TEST(Renderer, CoverageCentroidMatchesOpenCvPixelCentreConvention) {
  const CameraIntrinsics cam = pinhole();
  RenderWorkspace ws;
  // A white square at depth 1 m whose projection spans u ∈ [100.3, 160.8], v ∈ [50.25, 130.6].
  const double u0 = 100.3, u1 = 160.8, v0 = 50.25, v1 = 130.6, z = 1.0;
  auto back = [&](double u, double v) { return Vec3((u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z); };
  SceneQuad q;
  q.p0 = back(u0, v0);
  q.ea = back(u1, v0) - q.p0;
  q.eb = back(u0, v1) - q.p0;
  q.bgr = Vec3(255, 255, 255);
  q.shaded = false;
  RenderOptions opt;
  opt.supersample = 16;
  const cv::Mat img = render_quads_C(cam, {q}, Vec3(0, 0, 0), opt, ws);
  double sum = 0, su = 0, sv = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double w = img.at<cv::Vec3b>(y, x)[0] / 255.0;
      sum += w;
      su += w * x;
      sv += w * y;
    }
  EXPECT_NEAR(su / sum, (u0 + u1) / 2, 0.01);
  EXPECT_NEAR(sv / sum, (v0 + v1) / 2, 0.01);
  EXPECT_NEAR(sum, (u1 - u0) * (v1 - v0), 0.01 * (u1 - u0) * (v1 - v0) * 0.01 + 2.0);
}

TEST(Renderer, GroundTruthCornersAreDistortedProjectionsAndSitOnTheRenderedEdges) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  MarkerScene scene;
  scene.X_CO = facing(Vec3(0.25, 0.15, 0.8));  // near the image corner, where distortion matters
  RenderOptions opt;
  const RenderResult r = render_marker_scene(cam, scene, opt, ws);
  ASSERT_TRUE(r.corners_in_image);
  const auto cO = marker_corners_O(scene.marker_side_m);
  // Independently of our projection code: OpenCV's projectPoints with the same K and Brown
  // coefficients, and its undistortPoints back to the pinhole projection.
  std::vector<cv::Point3d> object;
  for (const Vec3& c : cO) object.emplace_back(c.x(), c.y(), c.z());
  const Eigen::AngleAxisd aa(scene.X_CO.linear());
  const Vec3 rv = aa.axis() * aa.angle(), tv = scene.X_CO.translation();
  std::vector<cv::Point2d> projected;
  cv::projectPoints(object, cv::Vec3d(rv.x(), rv.y(), rv.z()), cv::Vec3d(tv.x(), tv.y(), tv.z()), cv::Mat(cam.K_cv()),
                    cam.distortion_cv(), projected);
  std::vector<cv::Point2d> gt, undistorted;
  for (const Vec2& c : r.corners_px) gt.emplace_back(c.x(), c.y());
  cv::undistortPoints(gt, undistorted, cv::Mat(cam.K_cv()), cam.distortion_cv(), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r.corners_px[k].x(), projected[static_cast<std::size_t>(k)].x, 1e-6);
    EXPECT_NEAR(r.corners_px[k].y(), projected[static_cast<std::size_t>(k)].y, 1e-6);
    const Vec3 p = scene.X_CO * cO[k];
    EXPECT_NEAR(undistorted[static_cast<std::size_t>(k)].x, p.x() / p.z(), 1e-8);
    EXPECT_NEAR(undistorted[static_cast<std::size_t>(k)].y, p.y() / p.z(), 1e-8);
  }
  // Along each (curved) edge, the red coverage across the edge changes by half at the GT edge
  // position: check at the midpoint of edge 1-2 (top edge, roughly horizontal).
  const Vec3 mid_O = (cO[0] + cO[1]) / 2;
  const Vec2 m = project_point_px(cam, scene.X_CO * mid_O);
  const int x = static_cast<int>(std::lround(m.x()));
  // Red fraction per pixel of column x from the red channel minus green (box white -> 0, marker -> 1).
  auto redness = [&](int y) {
    const cv::Vec3b p = r.image.at<cv::Vec3b>(y, x);
    return (p[2] - p[1]) / 1.0;
  };
  const double inside = redness(static_cast<int>(m.y()) + 6), outside = redness(static_cast<int>(m.y()) - 6);
  double cover = 0;
  for (int y = static_cast<int>(m.y()) - 5; y <= static_cast<int>(m.y()) + 5; ++y)
    cover += (redness(y) - outside) / (inside - outside);
  // Edge at v_e: pixels y > v_e covered; count within [y0-0.5, y1+0.5] = (y1 + 0.5 - v_e).
  // (x is the nearest column, the curve's slope there is tiny: evaluate the GT edge at column x.)
  const double v_e = m.y();
  EXPECT_NEAR(cover, (static_cast<int>(m.y()) + 5 + 0.5) - v_e, 0.08);
}

TEST(Renderer, SameSeedGivesSameImageAndNoiseHasRequestedSigma) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  MarkerScene scene;
  scene.X_CO = facing(Vec3(0, 0, 1.0));
  scene.environment = false;
  RenderOptions opt;
  const cv::Mat clean = render_marker_scene(cam, scene, opt, ws).image.clone();
  opt.noise_sigma = 4;
  opt.seed = 3;
  const cv::Mat a = render_marker_scene(cam, scene, opt, ws).image.clone();
  const cv::Mat b = render_marker_scene(cam, scene, opt, ws).image.clone();
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  cv::Mat diff;
  cv::subtract(a, clean, diff, cv::noArray(), CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(diff.reshape(1), mean, stddev);
  EXPECT_NEAR(stddev[0], 4.0, 0.2);
}

TEST(Renderer, ChessboardCornersAreInsideAndBoardIsDrawn) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  ChessboardScene cb;
  cb.X_CB.translation() = Vec3(-0.1, -0.06, 0.6);
  const ChessboardRender r = render_chessboard(cam, cb, RenderOptions{}, ws);
  EXPECT_TRUE(r.all_corners_in_image);
  ASSERT_EQ(r.corners_px.size(), 54u);
  // Square (0,0) (between the first inner corners) is dark, its right neighbour light.
  const Vec2 a = (r.corners_px[0] + r.corners_px[1] + r.corners_px[9] + r.corners_px[10]) / 4;
  const Vec2 b = (r.corners_px[1] + r.corners_px[2] + r.corners_px[10] + r.corners_px[11]) / 4;
  const int ga = r.image.at<cv::Vec3b>(static_cast<int>(a.y()), static_cast<int>(a.x()))[0];
  const int gb = r.image.at<cv::Vec3b>(static_cast<int>(b.y()), static_cast<int>(b.x()))[0];
  EXPECT_GT(std::abs(ga - gb), 150);
}

TEST(Renderer, InvalidSceneThrowsWithValues) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  MarkerScene scene;
  scene.marker_side_m = -1;
  EXPECT_THROW(render_marker_scene(cam, scene, RenderOptions{}, ws), std::invalid_argument);
  CameraIntrinsics bad = cam;
  bad.fx = 0;
  EXPECT_THROW(render_marker_scene(bad, MarkerScene{}, RenderOptions{}, ws), std::invalid_argument);
}

// End to end on rendered stereo images (§2 of the paper): a cuboid and a
// sphere rendered through H_L/H_R with blur and noise; edges detected in
// operator-style rectangles, lines and ellipses fitted, vertices
// intersected and triangulated (Eq. 3), primitives built and compared with
// the ground truth.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "vgrasp/stereo/edge_features.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/primitives.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"
#include "vgrasp/stereo/triangulation.hpp"

namespace vgrasp::stereo {
namespace {

struct World {
  BoxSpec box;
  Vec3 sphere_centre;
  double sphere_radius = paper::kSphereRadius_m;
  World() {
    const Vec3 c = paper::calibration_plate_points_m()[49];
    box.X_WO = Pose::Identity();
    box.X_WO.linear() = Eigen::AngleAxisd(0.25, Vec3::UnitY()).toRotationMatrix() *
                        Eigen::AngleAxisd(-0.15, Vec3::UnitX()).toRotationMatrix();
    box.X_WO.translation() = c + Vec3(-0.028, 0.0, 0.0);
    box.size_m = Vec3(0.034, 0.028, 0.020);
    sphere_centre = c + Vec3(0.027, 0.002, 0.015);
  }
};

cv::Mat render(const World& w, const Mat34& P, unsigned seed) {
  cv::Mat img(paper::kImageHeight, paper::kImageWidth, CV_8U, cv::Scalar(35));
  render_box(img, P, w.box, {110, 150, 190, 130, 230, 170});
  fill_ellipse_aa(img, sphere_image_conic(P, w.sphere_centre, w.sphere_radius), 200);
  blur_and_noise(img, 0.8, 2.0, seed);
  return img;
}

// The operator's rectangle for box edge (a, b): around the middle fifth of
// its image, padded by 4 px.
cv::Rect edge_rect(const Mat34& P, const Vec3& a, const Vec3& b) {
  const Vec2 p = project(P, a + 0.4 * (b - a)), q = project(P, a + 0.6 * (b - a));
  const int x0 = static_cast<int>(std::floor(std::min(p.x(), q.x()))) - 4;
  const int y0 = static_cast<int>(std::floor(std::min(p.y(), q.y()))) - 4;
  const int x1 = static_cast<int>(std::ceil(std::max(p.x(), q.x()))) + 4;
  const int y1 = static_cast<int>(std::ceil(std::max(p.y(), q.y()))) + 4;
  return {x0, y0, x1 - x0, y1 - y0};
}

TEST(ModellingPipeline, CuboidFromRenderedStereoPairMatchesGroundTruth) {
  const World w;
  const Mat34 P[2] = {paper::H_L_m(), paper::H_R_m()};
  const cv::Mat img[2] = {render(w, P[0], 1), render(w, P[1], 2)};
  const auto c = box_corners(w.box);  // index bits (x, y, z)
  // Figure vertices 1, 2, 3, 6 are box corners 0, 1, 3, 5; edges between
  // corners differ in one bit. Adjacent faces decide visibility.
  const int fig[4] = {0, 1, 3, 5};
  const CameraDecomposition d[2] = {decompose(P[0]), decompose(P[1])};
  auto face_visible = [&](int cam, int axis, int side) {
    Vec3 n = w.box.X_WO.linear().col(axis) * (side ? 1.0 : -1.0);
    const Vec3 fc = w.box.X_WO.translation() + 0.5 * w.box.size_m(axis) * n;
    return n.dot(d[cam].p_WC - fc) > 0;
  };
  Vec3 measured[4];
  for (int v = 0; v < 4; ++v) {
    Vec2 px[2];
    for (int cam = 0; cam < 2; ++cam) {
      std::vector<Line2> lines;
      for (int axis = 0; axis < 3; ++axis) {
        const int a = fig[v], b = a ^ (1 << axis);
        // The edge is visible when one of its two adjacent faces is.
        bool vis = false;
        for (int other = 0; other < 3; ++other)
          if (other != axis) vis = vis || face_visible(cam, other, (a >> other) & 1);
        if (!vis) continue;
        const LineFeature f = fit_line_in_rect(img[cam], edge_rect(P[cam], c[a], c[b]), EdgeOptions{EdgeOperator::kSobel, 15.0, true});
        ASSERT_EQ(f.status, FeatureStatus::kOk) << "vertex " << v << " cam " << cam << ": " << f.reason;
        lines.push_back(f.line);
      }
      const Vertex2 vx = intersect_lines(lines);
      ASSERT_EQ(vx.status, FeatureStatus::kOk) << vx.reason;
      px[cam] = vx.point_px;
      EXPECT_LT((px[cam] - project(P[cam], c[fig[v]])).norm(), 0.5) << "vertex " << v << " cam " << cam;
    }
    measured[v] = *triangulate(P[0], P[1], px[0], px[1]);
  }
  const Cuboid cub = cuboid_from_vertices(measured[0], measured[1], measured[2], measured[3]);
  ASSERT_TRUE(cub.ok) << cub.reason;
  const double pos_err = (cub.X_WO.translation() - w.box.X_WO.translation()).norm();
  const double rot_err = rotation_angle_between(cub.X_WO, w.box.X_WO);
  std::printf("cuboid: size err [mm] %.3f %.3f %.3f, centre %.3f mm, rotation %.3f deg, vertex "
              "residual %.3f mm, orthogonality %.3f deg\n",
              1e3 * (cub.size_m.x() - w.box.size_m.x()), 1e3 * (cub.size_m.y() - w.box.size_m.y()),
              1e3 * (cub.size_m.z() - w.box.size_m.z()), 1e3 * pos_err, rot_err * 180 / M_PI,
              1e3 * cub.rms_vertex_residual_m, cub.max_orthogonality_error_rad * 180 / M_PI);
  EXPECT_LT((cub.size_m - w.box.size_m).cwiseAbs().maxCoeff(), 0.6e-3);  // paper: < 0.6 mm
  EXPECT_LT(pos_err, 0.6e-3);
  EXPECT_LT(rot_err, 2.0 * M_PI / 180);
}

TEST(ModellingPipeline, SphereFromTheSameRenderedPairByBothMethods) {
  const World w;
  const Mat34 P[2] = {paper::H_L_m(), paper::H_R_m()};
  Mat3 Q[2];
  std::pair<Vec2, Vec2> ends[2];
  for (int cam = 0; cam < 2; ++cam) {
    const cv::Mat img = render(w, P[cam], 3 + cam);
    const auto E = ellipse_from_conic(sphere_image_conic(P[cam], w.sphere_centre, w.sphere_radius));
    ASSERT_TRUE(E.has_value());
    const int m = static_cast<int>(E->a) + 6;
    const cv::Rect rect(static_cast<int>(E->centre.x()) - m, static_cast<int>(E->centre.y()) - m, 2 * m, 2 * m);
    const Mat3 K = decompose(P[cam]).K;
    const EllipseFeature f = fit_ellipse_in_rect(img, rect, EdgeOptions{}, K);
    ASSERT_EQ(f.status, FeatureStatus::kOk) << f.reason;
    Q[cam] = f.ellipse_px.Q;
    ends[cam] = *major_axis_ends_px(f.ellipse_norm->Q, K);
  }
  const Sphere cone = sphere_cone_tangency(P[0], P[1], Q[0], Q[1]);
  const Sphere corr = sphere_paper_corrected(P[0], P[1], ends[0].first, ends[0].second,
                                             ends[1].first, ends[1].second);
  ASSERT_TRUE(cone.ok && corr.ok);
  const double r = w.sphere_radius;
  std::printf("sphere: radius err cone %+.3f %%, corrected %+.3f %% (paper 0.74-0.82 %%); centre "
              "err %.3f / %.3f mm\n",
              100 * (cone.radius_m - r) / r, 100 * (corr.radius_m - r) / r,
              1e3 * (cone.centre_W() - w.sphere_centre).norm(),
              1e3 * (corr.centre_W() - w.sphere_centre).norm());
  EXPECT_LT(std::abs(cone.radius_m - r) / r, 0.002);
  EXPECT_LT(std::abs(corr.radius_m - r) / r, 0.004);
  EXPECT_LT((cone.centre_W() - w.sphere_centre).norm(), 0.5e-3);
}

}  // namespace
}  // namespace vgrasp::stereo

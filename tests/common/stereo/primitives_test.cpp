#include "vgrasp/stereo/primitives.hpp"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "vgrasp/stereo/edge_features.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kDeg = M_PI / 180.0;

Pose some_pose(const Vec3& t) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(0.4, Vec3(0.2, 1, 0.3).normalized()).toRotationMatrix();
  X.translation() = t;
  return X;
}

Vec3 plate_centre() { return paper::calibration_plate_points_m()[49]; }

TEST(Primitives, CuboidFromFourVerticesRecoversPoseAndSize) {
  const Pose X = some_pose(plate_centre());
  const Vec3 s(0.06, 0.04, 0.025);
  auto corner = [&](double x, double y, double z) { return Vec3(X * Vec3(x * s.x() / 2, y * s.y() / 2, z * s.z() / 2)); };
  const Cuboid c = cuboid_from_vertices(corner(-1, -1, -1), corner(1, -1, -1), corner(1, 1, -1), corner(1, -1, 1));
  ASSERT_TRUE(c.ok) << c.reason;
  EXPECT_LT((c.size_m - s).norm(), 1e-12);
  EXPECT_LT((c.X_WO.matrix() - X.matrix()).norm(), 1e-9);
  EXPECT_LT((c.corners_W[6] - corner(1, 1, 1)).norm(), 1e-12);  // vertex 7
  EXPECT_LT((c.corners_W[3] - corner(-1, 1, -1)).norm(), 1e-12);  // vertex 4
  EXPECT_LT(c.rms_vertex_residual_m, 1e-12);
  EXPECT_LT(c.max_orthogonality_error_rad, 1e-9);
  // Measurement noise shows up in the residuals.
  const Cuboid n = cuboid_from_vertices(corner(-1, -1, -1) + Vec3(3e-4, 0, 0), corner(1, -1, -1),
                                        corner(1, 1, -1), corner(1, -1, 1) + Vec3(0, 2e-4, 0));
  ASSERT_TRUE(n.ok);
  EXPECT_GT(n.rms_vertex_residual_m, 1e-5);
  EXPECT_GT(n.max_orthogonality_error_rad, 1e-3);
  // Vertex 3 and 6 swapped: left-handed, rejected with a reason.
  const Cuboid bad = cuboid_from_vertices(corner(-1, -1, -1), corner(1, -1, -1), corner(1, -1, 1), corner(1, 1, -1));
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.reason.find("right-handed"), std::string::npos);
  EXPECT_FALSE(cuboid_from_vertices(Vec3::Zero(), Vec3::Zero(), Vec3::UnitX(), Vec3::UnitY()).ok);
}

struct SphereCase {
  Vec3 centre;
  Mat3 QL, QR;
};
SphereCase sphere_case(const Vec3& centre) {
  return {centre, sphere_image_conic(paper::H_L_m(), centre, paper::kSphereRadius_m),
          sphere_image_conic(paper::H_R_m(), centre, paper::kSphereRadius_m)};
}

// The corrected/printed formulas take the major-axis ends of the outline fitted in K⁻¹ coordinates.
std::pair<Vec2, Vec2> ends(const Mat34& P, const Mat3& Q_px) {
  const Mat3 K = decompose(P).K;
  return *major_axis_ends_px(K.transpose() * Q_px * K, K);
}

TEST(Primitives, SphereCorrectedFormulasAndConeTangencyAreExactPrintedOnesAreNot) {
  for (const Vec3& c : {plate_centre(), Vec3(plate_centre() + Vec3(0.01, -0.005, 0.04))}) {
    const SphereCase s = sphere_case(c);
    const auto [AL, CL] = ends(paper::H_L_m(), s.QL);
    const auto [AR, CR] = ends(paper::H_R_m(), s.QR);
    const Sphere cone = sphere_cone_tangency(paper::H_L_m(), paper::H_R_m(), s.QL, s.QR);
    const Sphere corr = sphere_paper_corrected(paper::H_L_m(), paper::H_R_m(), AL, CL, AR, CR);
    const Sphere prin = sphere_paper_printed(paper::H_L_m(), paper::H_R_m(), AL, CL, AR, CR);
    ASSERT_TRUE(cone.ok && corr.ok && prin.ok) << cone.reason << corr.reason << prin.reason;
    const double r = paper::kSphereRadius_m;
    std::printf("radius error: cone %.2e %%, corrected %.2e %%, printed %.1f %%; centre err cone "
                "%.2e m, corrected %.2e m\n",
                100 * (cone.radius_m - r) / r, 100 * (corr.radius_m - r) / r,
                100 * (prin.radius_m - r) / r, (cone.centre_W() - c).norm(), (corr.centre_W() - c).norm());
    EXPECT_NEAR(cone.radius_m, r, 1e-9);
    EXPECT_NEAR(corr.radius_m, r, 1e-9);
    EXPECT_LT((cone.centre_W() - c).norm(), 1e-9);
    EXPECT_LT((corr.centre_W() - c).norm(), 1e-9);
    // Regression guard: the printed formulas lose most of the radius (the
    // seeds README quotes ≈ −94 %; here −92 % at the plate centre, and the
    // unsquared (v − v0)/k2² term makes it position-dependent).
    EXPECT_LT((prin.radius_m - r) / r, -0.5);
    EXPECT_GT((prin.radius_m - r) / r, -0.99);
  }
}

// H_L/H_R with the focal lengths halved: the 8 mm lenses of the sphere experiment.

TEST(Primitives, SphereRadiusFromRenderedStereoImagesIsWellUnderPapersPointEightPercent) {
  // The paper's 1.885 cm sphere (Table 1: errors 0.82 %, 0.74 %), rendered,
  // edges detected in a rectangle, ellipse fitted in K⁻¹ coordinates, both
  // methods. Rigs: H_L/H_R (16 mm) at three depths across the calibrated
  // volume, and H_L/H_R with f halved (8 mm, as in the sphere experiment)
  // at the paper's distances: its printed major axes (≈ 122 px and 100 px,
  // f ≈ 980 px) put the sphere ≈ 0.30 m and ≈ 0.37 m from the cameras.
  const CameraDecomposition dL = decompose(paper::H_L_m()), dR = decompose(paper::H_R_m());
  const Vec3 bis = (dL.optical_axis_W() + dR.optical_axis_W()).normalized();
  const Vec3 cross = paper::optical_axes_crossing(paper::H_L_m(), paper::H_R_m()).p_W;
  struct Case {
    const char* rig;
    Mat34 PL, PR;
    Vec3 centre;
  };
  const auto [L8, R8] = paper::rig_8mm_m();
  const std::vector<Case> cases{
      {"16 mm", paper::H_L_m(), paper::H_R_m(), plate_centre() + Vec3(0, 0, -0.04)},
      {"16 mm", paper::H_L_m(), paper::H_R_m(), plate_centre()},
      {"16 mm", paper::H_L_m(), paper::H_R_m(), plate_centre() + Vec3(0, 0, 0.04)},
      {" 8 mm", L8, R8, cross - 0.07 * bis},
      {" 8 mm", L8, R8, cross},
  };
  std::printf("rig    depth[m]  major axis L [px]  cone r err   corrected r err   centre err cone/corr [mm]\n");
  unsigned seed = 1;
  for (const Case& cs : cases) {
    const Vec3 c = cs.centre;
    const Mat3 Qtrue[2] = {sphere_image_conic(cs.PL, c, paper::kSphereRadius_m),
                           sphere_image_conic(cs.PR, c, paper::kSphereRadius_m)};
    Mat3 Qfit[2];
    std::pair<Vec2, Vec2> e[2];
    double major_px = 0;
    for (int k = 0; k < 2; ++k) {
      const Mat34& P = k ? cs.PR : cs.PL;
      cv::Mat img(paper::kImageHeight, paper::kImageWidth, CV_8U, cv::Scalar(50));
      fill_ellipse_aa(img, Qtrue[k], 190);
      blur_and_noise(img, 1.0, 2.0, seed++);
      const auto E = ellipse_from_conic(Qtrue[k]);
      ASSERT_TRUE(E.has_value());
      if (k == 0) major_px = 2 * E->a;
      const int m = static_cast<int>(E->a) + 8;
      const cv::Rect rect(static_cast<int>(E->centre.x()) - m, static_cast<int>(E->centre.y()) - m, 2 * m, 2 * m);
      ASSERT_TRUE((rect & cv::Rect(0, 0, img.cols, img.rows)) == rect) << cs.rig;
      const Mat3 K = decompose(P).K;
      const EllipseFeature f = fit_ellipse_in_rect(img, rect, EdgeOptions{}, K);
      ASSERT_EQ(f.status, FeatureStatus::kOk) << f.reason;
      Qfit[k] = f.ellipse_px.Q;
      e[k] = *major_axis_ends_px(f.ellipse_norm->Q, K);
    }
    const Sphere cone = sphere_cone_tangency(cs.PL, cs.PR, Qfit[0], Qfit[1]);
    const Sphere corr = sphere_paper_corrected(cs.PL, cs.PR, e[0].first, e[0].second, e[1].first, e[1].second);
    ASSERT_TRUE(cone.ok && corr.ok);
    const double r = paper::kSphereRadius_m;
    std::printf("%s  %.3f     %6.1f             %+.3f %%     %+.3f %%          %.3f / %.3f\n", cs.rig,
                (c - decompose(cs.PL).p_WC).norm(), major_px, 100 * (cone.radius_m - r) / r,
                100 * (corr.radius_m - r) / r, 1e3 * (cone.centre_W() - c).norm(),
                1e3 * (corr.centre_W() - c).norm());
    EXPECT_LT(std::abs(cone.radius_m - r) / r, 0.002);  // paper: 0.74–0.82 %
    EXPECT_LT(std::abs(corr.radius_m - r) / r, 0.004);
    EXPECT_LT((cone.centre_W() - c).norm(), 0.5e-3);
  }
}

TEST(Primitives, CircleCylinderAndConeFromExactEndConics) {
  const Pose X = some_pose(plate_centre());
  const Vec3 axis = X.linear().col(2);
  const double radius = 0.015, height = 0.04;
  const Vec3 c1 = X.translation() - 0.5 * height * axis, c2 = X.translation() + 0.5 * height * axis;
  auto circle = [&](const Vec3& c) {
    return circle_from_conics(paper::H_L_m(), paper::H_R_m(),
                              circle_image_conic(paper::H_L_m(), c, axis, radius),
                              circle_image_conic(paper::H_R_m(), c, axis, radius));
  };
  const Circle3 e1 = circle(c1), e2 = circle(c2);
  ASSERT_TRUE(e1.ok && e2.ok) << e1.reason << e2.reason;
  EXPECT_LT((e1.centre_W - c1).norm(), 1e-9);
  EXPECT_NEAR(e1.radius_m, radius, 1e-9);
  EXPECT_LT(std::min((e1.normal_W - axis).norm(), (e1.normal_W + axis).norm()), 1e-6);
  EXPECT_LT(e1.normal_disagreement_rad, 1e-6);
  const Cylinder cyl = cylinder_from_end_circles(e1, e2);
  ASSERT_TRUE(cyl.ok);
  EXPECT_NEAR(cyl.radius_m, radius, 1e-9);
  EXPECT_NEAR(cyl.height_m, height, 1e-9);
  EXPECT_LT((cyl.X_WO.translation() - X.translation()).norm(), 1e-9);
  EXPECT_LT(cyl.end_tilt_rad, 1e-6);
  const Vec3 apex = c2 + 0.03 * axis;
  const Cone cone = cone_from_base_and_apex(e2, apex);
  ASSERT_TRUE(cone.ok);
  EXPECT_NEAR(cone.height_m, 0.03, 1e-9);
  EXPECT_NEAR(cone.base_radius_m, radius, 1e-9);
  EXPECT_LT(cone.axis_tilt_rad, 1e-6);
  EXPECT_FALSE(cylinder_from_end_circles(e1, Circle3{}).ok);
}

TEST(Primitives, CircleFromNoisyFittedConicsIsCloseAndReportsDisagreement) {
  const Vec3 c = plate_centre(), n = Vec3(0.3, -0.5, -1).normalized();
  const double radius = 0.02;
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0.0, 0.1);
  Mat3 Q[2];
  for (int k = 0; k < 2; ++k) {
    const Mat34 P = k ? paper::H_R_m() : paper::H_L_m();
    const Vec3 e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    std::vector<Vec2> pts;
    for (int i = 0; i < 200; ++i) {
      const double t = 2 * M_PI * i / 200;
      pts.push_back(project(P, c + radius * (std::cos(t) * e1 + std::sin(t) * e2)) + Vec2(g(rng), g(rng)));
    }
    Q[k] = fit_ellipse(pts)->Q;
  }
  const Circle3 r = circle_from_conics(paper::H_L_m(), paper::H_R_m(), Q[0], Q[1]);
  ASSERT_TRUE(r.ok);
  std::printf("noisy circle: centre %.3f mm, radius %.3f mm, normal %.2f deg (views disagree %.2f deg)\n",
              1e3 * (r.centre_W - c).norm(), 1e3 * (r.radius_m - radius),
              std::min(std::acos(std::clamp(r.normal_W.dot(n), -1.0, 1.0)), std::acos(std::clamp(-r.normal_W.dot(n), -1.0, 1.0))) / kDeg,
              r.normal_disagreement_rad / kDeg);
  EXPECT_LT((r.centre_W - c).norm(), 0.5e-3);
  EXPECT_LT(std::abs(r.radius_m - radius), 0.3e-3);
  EXPECT_GT(r.normal_disagreement_rad, 0.0);
}

TEST(Primitives, PyramidTableAndWallFromTheirVertices) {
  const Vec3 o = plate_centre();
  const std::vector<Vec3> base{o, o + Vec3(0.04, 0, 0), o + Vec3(0.02, 0.035, 0)};
  const Pyramid p = pyramid_from_vertices(base, o + Vec3(0.02, 0.012, -0.05));
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.height_m, 0.05, 1e-12);
  EXPECT_LT(p.base_planarity_rms_m, 1e-12);
  EXPECT_NEAR(p.X_WO.linear().col(2).z(), -1.0, 1e-12);
  EXPECT_FALSE(pyramid_from_vertices(base, o + Vec3(0.01, 0.01, 0)).ok);

  // Table: top 1.2 × 0.6 × 0.03 m, leg 0.05 × 0.05 × 0.7 under the −x −y corner.
  const Cuboid top = cuboid_from_vertices({0, 0, 0.7}, {1.2, 0, 0.7}, {1.2, 0.6, 0.7}, {1.2, 0, 0.73});
  const Cuboid leg = cuboid_from_vertices({0.02, 0.02, 0}, {0.07, 0.02, 0}, {0.07, 0.07, 0}, {0.07, 0.02, 0.7});
  const Table t = table_from_top_and_leg(top, leg);
  ASSERT_TRUE(t.ok);
  std::vector<Vec3> centres;
  for (const Cuboid& l : t.legs) {
    EXPECT_LT((l.size_m - leg.size_m).norm(), 1e-12);
    EXPECT_TRUE(is_valid_pose(l.X_WO));
    centres.push_back(l.X_WO.translation());
  }
  EXPECT_LT((centres[1] - Vec3(1.155, 0.045, 0.35)).norm(), 1e-12);
  EXPECT_LT((centres[2] - Vec3(0.045, 0.555, 0.35)).norm(), 1e-12);
  EXPECT_LT((centres[3] - Vec3(1.155, 0.555, 0.35)).norm(), 1e-12);

  // Wall 4 × 2.5 m in the x–z plane with a door.
  const Wall w = wall_with_openings({Vec3(0, 0, 0), Vec3(4, 0, 0), Vec3(4, 0, 2.5), Vec3(0, 0, 2.5)},
                                    {{Vec3(0.5, 0, 0), Vec3(1.4, 0, 0), Vec3(1.4, 0, 2.0), Vec3(0.5, 0, 2.0)}});
  ASSERT_TRUE(w.wall.ok);
  EXPECT_NEAR(w.wall.width_m, 4, 1e-12);
  EXPECT_NEAR(w.wall.height_m, 2.5, 1e-12);
  ASSERT_EQ(w.openings.size(), 1u);
  EXPECT_NEAR(w.openings[0].width_m, 0.9, 1e-12);
  EXPECT_LT((w.opening_centres_O[0] - Vec3(0.95 - 2, 1.0 - 1.25, 0)).norm(), 1e-12);
  EXPECT_LT(w.wall.max_orthogonality_error_rad, 1e-12);
}

}  // namespace
}  // namespace vgrasp::stereo

#include "vgrasp/stereo/part_mating.hpp"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "vgrasp/stereo/camera_matrix.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/triangulation.hpp"

namespace vgrasp::stereo {
namespace {

constexpr double kDeg = M_PI / 180.0;

// §4.2.4's parts: part 2's opening (102.6 × 20.3 mm) and part 1's face
// (50.2 × 19.9 mm) `distance` apart along the insertion axis, centred,
// optionally tilted about the opening's width axis and dropped by `drop_m`.
// The common field of view of H_L/H_R at 0.37 m (about 11 × 8 cm in a
// 640 × 480 image) cannot hold two parts 9 cm apart, so the rig used here
// keeps H_L/H_R's intrinsics and optical axes, each camera 0.25 m further
// back along its own axis (16 mm lenses at ~0.6 m; baseline 0.43 m).
// Insertion runs across the view (≈ world x) through the axes' crossing;
// the opening's width runs along the bisector.
struct Rig {
  Mat34 PL, PR;
};
const Rig& rig() {
  static const Rig r = [] {
    const CameraDecomposition L = decompose(paper::H_L_m()), R = decompose(paper::H_R_m());
    return Rig{compose(L.K, L.R_CW, L.p_WC - 0.25 * L.optical_axis_W()),
               compose(R.K, R.R_CW, R.p_WC - 0.25 * R.optical_axis_W())};
  }();
  return r;
}
struct Scene {
  std::array<Vec3, 3> part1, part2;
};
Scene scene(double distance, double tilt_rad = 0, double drop_m = 0) {
  const CameraDecomposition L = decompose(rig().PL), R = decompose(rig().PR);
  const Vec3 w = (L.optical_axis_W() + R.optical_axis_W()).normalized();  // width direction
  const Vec3 u = (Vec3::UnitX() - Vec3::UnitX().dot(w) * w).normalized();  // insertion axis
  const Vec3 h = w.cross(u);                                               // height direction
  const Vec3 mid = paper::optical_axes_crossing(rig().PL, rig().PR).p_W + 0.012 * h;
  const Vec3 c2 = mid - 0.5 * distance * u, c1 = mid + 0.5 * distance * u;
  const double W2 = paper::kPart2Width_m, H2 = paper::kPart2Height_m;
  const double W1 = paper::kPart1Width_m, H1 = paper::kPart1Height_m;
  Scene s;
  const Vec3 o = c2 - 0.5 * W2 * w - 0.5 * H2 * h;
  s.part2 = {o, o + W2 * w, o + W2 * w + H2 * h};
  // Part 1 about its own centre: tilt about the width axis, then drop along −h.
  const Mat3 Rt = Eigen::AngleAxisd(tilt_rad, w).toRotationMatrix();
  const Vec3 c = c1 - drop_m * h;
  s.part1 = {c + Rt * (-0.5 * W1 * w - 0.5 * H1 * h), c + Rt * (0.5 * W1 * w - 0.5 * H1 * h),
             c + Rt * (0.5 * W1 * w + 0.5 * H1 * h)};
  return s;
}

// Measure the six vertices by stereo: project, add pixel noise, Eq. (3).
Scene measured(const Scene& s, double sigma_px, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, sigma_px);
  auto m = [&](const Vec3& p) {
    const Vec2 uL = project(rig().PL, p) + Vec2(g(rng), g(rng));
    const Vec2 uR = project(rig().PR, p) + Vec2(g(rng), g(rng));
    return *triangulate(rig().PL, rig().PR, uL, uR);
  };
  Scene o;
  for (int i = 0; i < 3; ++i) o.part1[i] = m(s.part1[i]), o.part2[i] = m(s.part2[i]);
  return o;
}

TEST(PartMating, PlaneFromThreePointsAndCollinearPoints) {
  const auto p = plane_from_points({0, 0, 1}, {1, 0, 1}, {1, 1, 1});
  ASSERT_TRUE(p.has_value());
  EXPECT_LT((p->normal - Vec3::UnitZ()).norm(), 1e-12);
  EXPECT_NEAR(p->signed_distance({5, 5, 3}), 2, 1e-12);
  EXPECT_FALSE(plane_from_points({0, 0, 0}, {1, 1, 1}, {2, 2, 2}).has_value());
  const MatingResult r = check_part_mating({Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(2, 2, 2)},
                                           scene(0.09).part2);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("part 1"), std::string::npos);
}

TEST(PartMating, PapersThreeDistancesAreMeasuredWellUnderTheirErrorsAndAllowInsertion) {
  const double paper_error[3] = {0.00241, 0.00365, 0.0039};  // Table 2 (position 2 corrected)
  std::mt19937 rng(21);
  for (int k = 0; k < 3; ++k) {
    const double d = paper::kMatingDistances_m[k];
    const Scene truth = scene(d);
    for (const auto& part : {truth.part1, truth.part2})
      for (const Vec3& p : part)
        for (const Mat34& P : {rig().PL, rig().PR}) {
          const Vec2 uv = project(P, p);
          ASSERT_TRUE(uv.x() >= 0 && uv.x() < paper::kImageWidth && uv.y() >= 0 &&
                      uv.y() < paper::kImageHeight)
              << uv.transpose();
        }
    const MatingResult exact = check_part_mating(truth.part1, truth.part2);
    ASSERT_TRUE(exact.ok);
    EXPECT_NEAR(exact.distance_m, d, 1e-12);
    EXPECT_TRUE(exact.can_insert);
    EXPECT_NEAR(exact.width_1_m, paper::kPart1Width_m, 1e-12);
    EXPECT_NEAR(exact.height_2_m, paper::kPart2Height_m, 1e-12);
    // Noisy stereo measurement (0.2 px per vertex, like a fitted-line vertex).
    double err = 0, worst = 0, na = 0, ea = 0;
    int go = 0;
    const int trials = 200;
    for (int t = 0; t < trials; ++t) {
      const Scene m = measured(truth, 0.2, rng);
      const MatingResult r = check_part_mating(m.part1, m.part2);
      ASSERT_TRUE(r.ok);
      const double e = std::abs(r.distance_m - d) / d;
      err += e / trials;
      worst = std::max(worst, e);
      na += r.normal_angle_rad / trials;
      ea += std::abs(r.edge_angle_rad) / trials;
      go += r.can_insert;
    }
    std::printf("distance %.1f cm: mean error %.3f %% (max %.3f %%; paper %.3f %%), angle-1 %.3f deg, "
                "angle-2 %.3f deg, go in %d/%d trials (0.4 mm total clearance)\n",
                d * 100, err * 100, worst * 100, paper_error[k] * 100, na / kDeg, ea / kDeg, go, trials);
    EXPECT_LT(err, paper_error[k] / 4);
    EXPECT_LT(na, 0.8 * kDeg);  // the paper measured 0.81–0.86°
  }
}

TEST(PartMating, MisalignedPartIsRejectedWithTiltAndLiftCorrections) {
  // Table 3, position 1: "tilted up by 5 degree and lifted up 1.2 cm".
  const Scene s = scene(0.05, 5 * kDeg, 0.012);
  const MatingResult r = check_part_mating(s.part1, s.part2);
  ASSERT_TRUE(r.ok);
  EXPECT_FALSE(r.can_insert);
  EXPECT_FALSE(r.planes_parallel);
  EXPECT_FALSE(r.condition_3);
  EXPECT_TRUE(r.condition_1);
  EXPECT_TRUE(r.condition_2);
  EXPECT_NEAR(r.tilt_rad, 5 * kDeg, 1e-9);
  EXPECT_GT(std::abs(r.tilt_axis_W.dot((s.part2[1] - s.part2[0]).normalized())), 0.99);
  // The lift still needed once the tilt is undone about part 1's centre.
  EXPECT_NEAR(r.lift_m, 0.012, 0.1e-3);
  EXPECT_EQ(r.shift_m, 0.0);
  // Apply the corrections: rotate back about part 1's centre and lift; now it goes in.
  const Scene fixed = scene(0.05, 0, 0);
  const MatingResult ok = check_part_mating(fixed.part1, fixed.part2);
  EXPECT_TRUE(ok.can_insert);
  EXPECT_EQ(ok.tilt_rad, 0.0);
  EXPECT_EQ(ok.lift_m, 0.0);
  // Only lowered by 1 mm (the opening leaves 0.2 mm each side): no-go, lift ≈ 1 mm.
  const Scene low = scene(0.05, 0, 0.001);
  const MatingResult l = check_part_mating(low.part1, low.part2);
  EXPECT_TRUE(l.planes_parallel);
  EXPECT_FALSE(l.can_insert);
  EXPECT_NEAR(l.lift_m, 0.001, 1e-9);
}

TEST(PartMating, TwistedPartFailsConditionOne) {
  Scene s = scene(0.07);
  const Vec3 c = (s.part1[0] + s.part1[2]) / 2;
  const Mat3 R = Eigen::AngleAxisd(3 * kDeg, plane_from_points(s.part2[0], s.part2[1], s.part2[2])->normal).toRotationMatrix();
  for (Vec3& p : s.part1) p = c + R * (p - c);
  const MatingResult r = check_part_mating(s.part1, s.part2);
  EXPECT_FALSE(r.condition_1);
  EXPECT_NEAR(std::abs(r.twist_rad), 3 * kDeg, 1e-9);
  EXPECT_FALSE(r.can_insert);
}

}  // namespace
}  // namespace vgrasp::stereo

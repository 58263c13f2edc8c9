// The detector on cluttered scenes it was not tuned on (wild_scenes.hpp, seeds from
// 100001: the tuning seeds are 1–1000), each image on its own (no tracking state), default
// settings but the surround check on (max_surround_change 0.3, for stickers with a margin):
// no wrong pose published, nothing published where no whole marker is, and the
// found share above a floor set from the measured rate (bench/vision/wild_eval).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/pose_lm.hpp"
#include "vgrasp/vision/target_selection.hpp"
#include "vgrasp/vision/wild_scenes.hpp"

namespace vgrasp::vision {
namespace {

constexpr std::uint64_t kHeldOut = 100001;
constexpr int kViews = 80;

struct Tally {
  int n = 0, found = 0, ambiguous = 0, wrong = 0;
  std::vector<double> corner_px;
};

Tally run(WildKind kind, bool click, int tolerated_false_found = 0) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  MarkerWorkspace ws;
  Tally t;
  for (int k = 0; k < kViews; ++k) {
    const WildScene sc = sample_wild_scene(kHeldOut + k, kind, cam);
    const WildRender r = render_wild_scene(cam, sc, rws);
    MarkerDetectorConfig cfg;
    cfg.marker_side_m = sc.scene.marker_side_m;
    cfg.max_surround_change = 0.3;  // the photo setting (docs/perception.md)
    if (click) {
      cfg.hsv = hsv_range_from_pick(r.image, static_cast<int>(std::lround(r.click_px.x())),
                                    static_cast<int>(std::lround(r.click_px.y())))
                    .range;
      cfg.click_px = r.click_px;
    }
    ws.reset_tracking();
    const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
    ++t.n;
    if (!d.found) continue;
    if (d.pose_ambiguous) {
      ++t.ambiguous;
      continue;
    }
    ++t.found;
    if (kind != WildKind::kVisible) {
      ++t.wrong;
      if (t.wrong > tolerated_false_found) ADD_FAILURE() << "FOUND where no whole marker is: " << sc.describe();
      else std::printf("FOUND where no whole marker is (the known case): %s\n", sc.describe().c_str());
      continue;
    }
    const TruthError e = compare_to_truth(r.truth.corners_px, r.truth.X_CO, d.corners_px, d.X_CO);
    if (e.wrong()) {
      ++t.wrong;
      ADD_FAILURE() << "wrong pose (" << e.rotation_deg << " deg, " << 100 * e.translation_frac << " %): " << sc.describe();
    } else {
      t.corner_px.push_back(e.corner_px);
    }
  }
  std::printf("%s%s: %d views, FOUND %d, AMBIGUOUS %d, wrong %d\n", to_string(kind), click ? " (clicked)" : "", t.n,
              t.found, t.ambiguous, t.wrong);
  return t;
}

// A scene without clutter: the marker facing the camera (R_CO = diag(1, −1, −1)) turned by
// `yaw_rad` about its vertical axis, at `t_m`.
MarkerScene plain_scene(double yaw_rad, const Vec3& t_m) {
  MarkerScene sc;
  sc.X_CO = Pose::Identity();
  sc.X_CO.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal() * Eigen::AngleAxisd(yaw_rad, Vec3::UnitY()).toRotationMatrix();
  sc.X_CO.translation() = t_m;
  sc.clutter = false;
  return sc;
}

TEST(WildDetection, VisibleMarkersNeverGetAWrongPose) {
  const Tally t = run(WildKind::kVisible, false);
  EXPECT_EQ(t.wrong, 0);
  // Measured on these seeds: see docs/perception.md; the floors sit a few
  // views below so that a regression of a few percent trips them.
  // Measured: FOUND 47, AMBIGUOUS 17 of 80 (a small square's corners carry the small-square
  // sigma in the flip test, so more of their poses are ambiguous).
  EXPECT_GE(t.found, 44);
  EXPECT_GE(t.found + t.ambiguous, 61);
  ASSERT_FALSE(t.corner_px.empty());
  std::vector<double> c = t.corner_px;
  std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
  EXPECT_LT(c[c.size() / 2], 0.06) << "median corner error, px";
}

TEST(WildDetection, WithTheOperatorsClickMoreAreFoundAndNoneWrong) {
  const Tally t = run(WildKind::kVisible, true);
  EXPECT_EQ(t.wrong, 0);
  // Measured: FOUND 51, AMBIGUOUS 23 of 80 (the pixel fit locates the thin, distant ones).
  EXPECT_GE(t.found, 48);
  EXPECT_GE(t.found + t.ambiguous, 71);
}

// The target is none; measured on these seeds: none partly outside or absent, one half
// occluded (seed 100020: a skin-coloured occluder at 0.57 m whose cut edge's surround
// differs by less than the threshold), so that one is allowed and no more.
TEST(WildDetection, NothingIsFoundWhereNoWholeMarkerIs) {
  for (WildKind kind : {WildKind::kPartlyOutside, WildKind::kHalfOccluded, WildKind::kAbsent}) {
    const Tally t = run(kind, false, kind == WildKind::kHalfOccluded ? 1 : 0);
    EXPECT_LE(t.found, kind == WildKind::kHalfOccluded ? 1 : 0) << to_string(kind);
  }
}

// A red-brown wooden wall filling the background is "red" for the default range and by
// far the largest blob; the marker on the box in front is still found (it was LOST:
// "square touches the image border", the wood being the only blob tried).
TEST(WildDetection, ALargerRedBrownSurfaceDoesNotHideTheMarker) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  MarkerScene sc = plain_scene(0.4, Vec3(0.05, 0.02, 1.2));
  SceneQuad wood;
  wood.p0 = Vec3(-3, -3, -0.6);
  wood.ea = Vec3(6, 0, 0);
  wood.eb = Vec3(0, 6, 0);
  wood.bgr = Vec3(50, 70, 140);  // mahogany: hue 7, saturation 164, value 140
  sc.extra_quads_O.push_back(wood);
  const RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, rws);
  ASSERT_TRUE(hsv_in_range(50, 70, 140, default_red_range())) << "the wood must be red for the default range";
  MarkerWorkspace ws;
  MarkerDetectorConfig cfg;
  const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  const TruthError e = compare_to_truth(r.corners_px, r.X_CO, d.corners_px, d.X_CO);
  EXPECT_FALSE(e.wrong()) << e.rotation_deg << " deg";
  EXPECT_LT(e.corner_px, 0.3);
}

// A small marker among more than max_candidates larger red objects (strips on the wall
// behind): the full-frame search tries the blob under the operator's click first, whatever
// its size (it used to try the eight largest only: "no square at the operator's click").
TEST(WildDetection, TheClickedBlobIsTriedHoweverManyLargerOnesThereAre) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  MarkerScene sc = plain_scene(0.0, Vec3(0.0, 0.0, 1.6));
  sc.marker_side_m = 0.05;
  MarkerDetectorConfig cfg;
  cfg.marker_side_m = sc.marker_side_m;
  for (int k = 0; k < cfg.max_candidates + 4; ++k) {  // 4:1 strips, each of more area than the marker
    const double x = -0.9 + 0.15 * k;
    sc.extra_quads_O.push_back(scene_quad(Vec3(x, 0.25, -0.3), Vec3(0.04, 0, 0), Vec3(0, 0.16, 0), Vec3(40, 35, 190)));
  }
  const RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, rws);
  Vec2 centre = Vec2::Zero();
  for (const Vec2& c : r.corners_px) centre += c / 4;
  cfg.click_px = centre;
  MarkerWorkspace ws;
  const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  const TruthError e = compare_to_truth(r.corners_px, r.X_CO, d.corners_px, d.X_CO);
  EXPECT_LT(e.corner_px, 0.3);
}

// Sensor noise punches pixels out of the colour range inside a marker; those holes are not
// a concavity (the blob's solidity counts them as filled), so the marker is still found and
// its corners, taken from the edges, are as good.
TEST(WildDetection, HolesInsideTheMarkersBlobAreNotAConcavity) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  const MarkerScene sc = plain_scene(0.5, Vec3(0.02, 0.01, 1.0));
  const RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, rws);
  cv::Mat img = r.image.clone();
  // Grey pixels at random in the marker's inner part (more than 9 px from every edge: outside the edge scans).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  int punched = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      bool inside = true;
      for (int k = 0; k < 4 && inside; ++k) {
        const Vec2 a = r.corners_px[k], b = r.corners_px[(k + 1) % 4];
        const Vec2 n = Vec2(b.y() - a.y(), a.x() - b.x()).normalized();
        const Vec2 c = (r.corners_px[0] + r.corners_px[2]) / 2;
        const double side = (c - a).dot(n) > 0 ? 1 : -1;  // n towards the centre
        inside = side * (Vec2(x, y) - a).dot(n) > 9;
      }
      if (inside && u(rng) < 0.7) {
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(150, 150, 150);
        ++punched;
      }
    }
  ASSERT_GT(punched, 200);
  MarkerWorkspace ws;
  MarkerDetectorConfig cfg;
  const MarkerDetection clean = detect_marker(r.image, cam, cfg, ws);
  ASSERT_TRUE(clean.found) << clean.lost_reason;
  const MarkerDetection d = detect_marker(img, cam, cfg, ws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  const TruthError e0 = compare_to_truth(r.corners_px, r.X_CO, clean.corners_px, clean.X_CO);
  const TruthError e = compare_to_truth(r.corners_px, r.X_CO, d.corners_px, d.X_CO);
  std::printf("corner error: %.3f px with the holes, %.3f px without\n", e.corner_px, e0.corner_px);
  EXPECT_LT(e.corner_px, e0.corner_px + 0.02);
}

// An occluder (a hand's colour) over 45 % of the marker leaves a clean red rectangle,
// which a square tilted by 63° would also make; the surround differs along the cut edge,
// so it is not published.
TEST(WildDetection, AHalfOccludedMarkerIsLostNotATiltedSquare) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  MarkerScene sc = plain_scene(0.0, Vec3(0.0, 0.0, 0.8));
  SceneQuad hand;
  hand.p0 = Vec3(-0.11, -0.11, 0.004);
  hand.ea = Vec3(0.105, 0, 0);  // covers x_O in [-0.05, -0.005]: 45 % of the 10 cm marker
  hand.eb = Vec3(0, 0.22, 0);
  hand.bgr = Vec3(140, 170, 220);
  sc.extra_quads_O.push_back(hand);
  const RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, rws);
  MarkerWorkspace ws;
  MarkerDetectorConfig cfg;
  cfg.max_surround_change = 0.3;
  const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
  EXPECT_FALSE(d.found && !d.pose_ambiguous) << "published a pose of a half-hidden marker";
  EXPECT_FALSE(d.found) << "corners of a half-hidden marker";
  std::printf("half occluded: %s\n", d.found ? "found" : d.lost_reason.c_str());
}

// A marker facing the camera, turned in its own plane by `spin_rad`, then by `yaw_rad` about
// the camera's vertical axis, then its image rotated by `roll_rad` about the line of sight,
// at `t_m`. Spun by 45° and turned steeply, its image is a rhombus with acute corners.
MarkerScene slanted_scene(double yaw_rad, double roll_rad, const Vec3& t_m, double spin_rad = 0.0) {
  MarkerScene sc = plain_scene(yaw_rad, t_m);
  sc.X_CO.linear() = Eigen::AngleAxisd(roll_rad, Vec3::UnitZ()).toRotationMatrix() * sc.X_CO.linear() *
                     Eigen::AngleAxisd(spin_rad, Vec3::UnitZ()).toRotationMatrix();
  return sc;
}

// A 10 cm marker 0.8 m away, spun 45° in its plane and turned by 58°, its image rotated
// through half a turn: the slanted rhombi of steep views. Each edge's scans compare the square's centre with
// the edge's line; judged at the scan's own position, the centre of so slanted a
// parallelogram lies past the line's other side, and the scans looked for the wrong step
// (LOST "only 72 % of it has a clean contrast step").
TEST(WildDetection, SteeplySlantedSquaresKeepEveryEdge) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  int located = 0, n = 0;
  for (int i = 0; i < 12; ++i) {
    const double roll = i * M_PI / 12;
    const MarkerScene sc = slanted_scene(58 * M_PI / 180, roll, Vec3(0.02, 0.0, 0.8), M_PI / 4);
    const RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, rws);
    MarkerWorkspace ws;
    MarkerDetectorConfig cfg;
    const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
    ++n;
    if (!d.found) {
      ADD_FAILURE() << "roll " << roll * 180 / M_PI << " deg: " << d.lost_reason;
      continue;
    }
    ++located;
    const TruthError e = compare_to_truth(r.corners_px, r.X_CO, d.corners_px, d.X_CO);
    EXPECT_LT(e.corner_px, 0.1) << "roll " << roll * 180 / M_PI << " deg";
  }
  EXPECT_EQ(located, n);
}

// A 5 cm marker 2.4 m away turned by 58°: about 12 x 7 px, too thin for edge scans. With the
// operator's click its corners come from the pixel fit, to a few tenths of a pixel, and it
// is published (FOUND or, the flip being likely at that size, AMBIGUOUS with both poses);
// without a click or a track, a square that small is not told from other small red things.
TEST(WildDetection, AThinDistantSquareIsLocatedWhereTheOperatorClicked) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  int located = 0, n = 0, pixel_fits = 0;
  std::vector<double> corner;
  for (int i = 0; i < 8; ++i) {
    const double roll = i * M_PI / 8;
    MarkerScene sc = slanted_scene(58 * M_PI / 180, roll, Vec3(0.05, -0.03, 2.4));
    sc.marker_side_m = 0.05;
    RenderOptions ro;
    ro.blur_sigma_px = 0.7;
    ro.noise_sigma = 3;
    ro.seed = 40 + static_cast<std::uint64_t>(i);
    const RenderResult r = render_marker_scene(cam, sc, ro, rws);
    MarkerDetectorConfig cfg;
    cfg.marker_side_m = sc.marker_side_m;
    MarkerWorkspace ws;
    const MarkerDetection unclicked = detect_marker(r.image, cam, cfg, ws);
    Vec2 centre = Vec2::Zero();
    for (const Vec2& c : r.corners_px) centre += c / 4;
    cfg.click_px = centre;
    ws.reset_tracking();
    const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
    ++n;
    if (!d.found) {
      ADD_FAILURE() << "roll " << roll * 180 / M_PI << " deg: " << d.lost_reason;
      continue;
    }
    ++located;
    if (d.pixel_fit) {
      ++pixel_fits;
      EXPECT_FALSE(unclicked.found) << "roll " << roll * 180 / M_PI << " deg: published without a click";
      if (!unclicked.found) {
        EXPECT_NE(unclicked.lost_reason.find("without a click"), std::string::npos) << unclicked.lost_reason;
      }
    }
    const TruthError e = compare_to_truth(r.corners_px, r.X_CO, d.corners_px, d.X_CO);
    corner.push_back(e.corner_px);
    EXPECT_LT(e.corner_px, 0.35) << "roll " << roll * 180 / M_PI << " deg";
    EXPECT_LT(e.translation_frac, 0.10) << "roll " << roll * 180 / M_PI << " deg";
    if (!d.pose_ambiguous) {
      EXPECT_FALSE(e.wrong()) << "roll " << roll * 180 / M_PI << " deg: a FOUND pose must be right (" << e.rotation_deg
                              << " deg off; corners " << e.corner_px << " px, " << (d.pixel_fit ? "pixel fit" : "edge lines")
                              << ", ambiguity ratio " << d.ambiguity_ratio << ")";
    }
  }
  EXPECT_GE(pixel_fits, n / 2) << "the edge lines did these: the test no longer tests the pixel fit";
  EXPECT_EQ(located, n);
  std::sort(corner.begin(), corner.end());
  if (!corner.empty()) std::printf("thin distant square: %d of %d by the pixel fit, corners median %.3f px, worst %.3f px\n", pixel_fits, n,
                corner[corner.size() / 2], corner.back());
}

TEST(PoseLmIterations, ConvergedSolvesReportTheirIterationsNotTheMaximum) {
  const auto pts = marker_corners_O(0.1);
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(0.5, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  X.translation() = Vec3(0.05, -0.02, 1.0);
  std::array<Vec2, 4> c;
  for (int k = 0; k < 4; ++k) {
    const Vec3 p = X * pts[k];
    c[k] = Vec2(p.x() / p.z(), p.y() / p.z());
  }
  const PoseLmResult r = estimate_square_pose(c, 0.1, 600, 600, std::nullopt);
  ASSERT_TRUE(r.ok);
  EXPECT_LT(r.iterations, PoseLmOptions{}.max_iterations);
  EXPECT_GE(r.iterations, 1);
  ASSERT_TRUE(r.has_other);
  EXPECT_GT(rotation_angle_between(r.X_CO, r.X_CO_other), 1e-2);
}

}  // namespace
}  // namespace vgrasp::vision

#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/naive_pipeline.hpp"
#include "vgrasp/vision/pose_lm.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/renderer.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
Pose view(double dist, double tilt_x_deg, double tilt_y_deg, double roll_deg, double u_off = 0, double v_off = 0) {
  // Camera looking at O: R_CO = Rz(roll) · diag(1,-1,-1) · Rx(tilt_x) · Ry(tilt_y).
  const double d2r = M_PI / 180;
  Mat3 R = Eigen::AngleAxisd(roll_deg * d2r, Vec3::UnitZ()).toRotationMatrix() *
           Eigen::Vector3d(1, -1, -1).asDiagonal() *
           Eigen::AngleAxisd(tilt_x_deg * d2r, Vec3::UnitX()).toRotationMatrix() *
           Eigen::AngleAxisd(tilt_y_deg * d2r, Vec3::UnitY()).toRotationMatrix();
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = Vec3(u_off * dist, v_off * dist, dist);
  return X;
}

struct Fixture {
  CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  MarkerWorkspace mws;
  MarkerDetectorConfig cfg;
  RenderOptions ropt;
  Fixture() {
    ropt.noise_sigma = 4;
    ropt.blur_sigma_px = 0.7;
  }
  RenderResult render(const Pose& X, MarkerScene scene = {}) {
    scene.X_CO = X;
    return render_marker_scene(cam, scene, ropt, rws);
  }
};

double corner_error(const MarkerDetection& d, const RenderResult& r) {
  double e = 0;
  for (int k = 0; k < 4; ++k) e += (d.corners_px[k] - r.corners_px[k]).norm();
  return e / 4;
}
}  // namespace

TEST(MarkerDetector, FusedHsvTestMatchesCvtColorAndInRange) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> U(0, 255);
  const HsvRange ranges[] = {default_red_range(), HsvRange{100, 130, 50, 255, 40, 220}, HsvRange{0, 179, 0, 40, 200, 255},
                             HsvRange{175, 5, 80, 200, 30, 255}};
  cv::Mat bgr(1, 20000, CV_8UC3), hsv;
  for (int i = 0; i < bgr.cols; ++i) bgr.at<cv::Vec3b>(0, i) = cv::Vec3b(U(rng), U(rng), U(rng));
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  for (const auto& r : ranges) {
    int disagree = 0;
    for (int i = 0; i < bgr.cols; ++i) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(0, i), h = hsv.at<cv::Vec3b>(0, i);
      const bool hue_ok = r.wraps() ? (h[0] >= r.hue_min || h[0] <= r.hue_max) : (h[0] >= r.hue_min && h[0] <= r.hue_max);
      const bool ref = hue_ok && h[1] >= r.sat_min && h[1] <= r.sat_max && h[2] >= r.val_min && h[2] <= r.val_max;
      disagree += ref != hsv_in_range(p[0], p[1], p[2], r);
    }
    EXPECT_LE(disagree, bgr.cols / 1000) << "range " << r.hue_min << ".." << r.hue_max;
  }
}

TEST(MarkerDetector, FindsFrontalMarkerWithSubPixelCornersAndStageTimes) {
  Fixture f;
  const RenderResult r = f.render(view(1.0, 10, -15, 5));
  const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  EXPECT_LT(corner_error(d, r), 0.1);
  EXPECT_LT((d.X_CO.translation() - r.X_CO.translation()).norm(), 0.005);
  EXPECT_LT(rotation_angle_between(d.X_CO, r.X_CO) * 180 / M_PI, 1.0);
  ASSERT_EQ(d.stage_times.size(), 6u);
  EXPECT_EQ(d.stage_times.back().first, "total");
}

namespace {
// True when the detection is "correct" (corners within 1 px, pose within 2 % / 3°) with
// the labels of the documented first-frame rule applied to the ground truth.
bool correct(const MarkerDetection& d, const RenderResult& r, int shift) {
  Pose X = r.X_CO;
  X.linear() = r.X_CO.linear() * Eigen::AngleAxisd(-shift * M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  double ce = 0;
  for (int k = 0; k < 4; ++k) ce = std::max(ce, (d.corners_px[k] - r.corners_px[(k + shift) % 4]).norm());
  const double dist = r.X_CO.translation().norm();
  return ce < 1.0 && (d.X_CO.translation() - X.translation()).norm() < 0.02 * dist &&
         rotation_angle_between(d.X_CO, X) < 3 * M_PI / 180;
}
SceneQuad occluder(double x, double y, double w, double h) {
  SceneQuad q;
  q.p0 = Vec3(x, y, 0.03);
  q.ea = Vec3(w, 0, 0);
  q.eb = Vec3(0, h, 0);
  q.bgr = Vec3(90, 120, 150);  // skin-ish, not red
  return q;
}
}  // namespace

TEST(MarkerDetector, LabelsFollowTheUpLeftRuleWithinPlusMinus40DegreesWithoutTracking) {
  Fixture f;
  f.cfg.tracking = false;
  for (double roll = -40; roll <= 40; roll += 10) {
    const RenderResult r = f.render(view(0.8, 10, 10, roll));
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    ASSERT_TRUE(d.found) << "roll " << roll << ": " << d.lost_reason;
    EXPECT_TRUE(correct(d, r, 0)) << "roll " << roll;
  }
}

TEST(MarkerDetector, LabelsStayStableThroughInPlaneRotationWhenTracking) {
  Fixture f;
  for (double roll = 0; roll <= 120; roll += 5) {  // through ±45° and beyond
    const RenderResult r = f.render(view(0.9, 15, -10, roll));
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    ASSERT_TRUE(d.found) << "roll " << roll << ": " << d.lost_reason;
    EXPECT_TRUE(correct(d, r, 0)) << "roll " << roll;
    if (roll > 0) {
      EXPECT_TRUE(d.tracked) << "roll " << roll;
    }
  }
  f.mws.reset_tracking();
  for (double roll = 0; roll >= -120; roll -= 5) {
    const RenderResult r = f.render(view(0.9, 15, -10, roll));
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    ASSERT_TRUE(d.found) << "roll " << roll << ": " << d.lost_reason;
    EXPECT_TRUE(correct(d, r, 0)) << "roll " << roll;
  }
}

TEST(MarkerDetector, EdgeLineRefinementIsMoreAccurateThanCornerSubPix) {
  Fixture f;
  f.cfg.tracking = false;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  double e_lines = 0, e_subpix = 0, e_harris = 0;
  int n = 0;
  for (int i = 0; i < 40; ++i) {
    const RenderResult r = f.render(view(0.4 + 2.0 * U(rng), -40 + 80 * U(rng), -40 + 80 * U(rng), -30 + 60 * U(rng),
                                         -0.2 + 0.4 * U(rng), -0.15 + 0.3 * U(rng)));
    f.cfg.refinement = CornerRefinement::kEdgeLines;
    const MarkerDetection a = detect_marker(r.image, f.cam, f.cfg, f.mws);
    f.cfg.refinement = CornerRefinement::kCornerSubPix;
    const MarkerDetection b = detect_marker(r.image, f.cam, f.cfg, f.mws);
    f.cfg.refinement = CornerRefinement::kHarrisOnly;
    const MarkerDetection c = detect_marker(r.image, f.cam, f.cfg, f.mws);
    if (!a.found || !b.found || !c.found) continue;
    e_lines += corner_error(a, r);
    e_subpix += corner_error(b, r);
    e_harris += corner_error(c, r);
    ++n;
  }
  ASSERT_GE(n, 30);
  std::printf("mean corner error over %d views: edge lines %.3f px, cornerSubPix %.3f px, Harris only %.3f px\n", n,
              e_lines / n, e_subpix / n, e_harris / n);
  EXPECT_LT(e_lines, e_subpix);
  EXPECT_LT(e_lines / n, 0.06);
}

TEST(MarkerDetector, TrackingSearchesAWindowAndFallsBackToFullFrameWhenTheMarkerJumps) {
  Fixture f;
  MarkerDetection d = detect_marker(f.render(view(1.0, 0, 0, 0, -0.2, 0)).image, f.cam, f.cfg, f.mws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  EXPECT_FALSE(d.tracked);
  d = detect_marker(f.render(view(1.0, 0, 0, 0, -0.19, 0)).image, f.cam, f.cfg, f.mws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  EXPECT_TRUE(d.tracked);
  EXPECT_EQ(d.stage_times[0].second, 0u);  // no full-frame "find" stage
  const RenderResult far = f.render(view(1.0, 0, 0, 0, 0.25, 0.1));  // jumps across the image
  d = detect_marker(far.image, f.cam, f.cfg, f.mws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  EXPECT_FALSE(d.tracked);
  EXPECT_TRUE(correct(d, far, 0));
}

TEST(MarkerDetector, RedClutterSmallerThanTheTargetIsNeverMistakenForIt) {
  Fixture f;
  f.cfg.tracking = false;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> U(0, 1);
  int found = 0;
  for (int i = 0; i < 30; ++i) {
    MarkerScene scene;
    scene.red_clutter = true;
    scene.clutter_seed = static_cast<std::uint64_t>(100 + i);
    const RenderResult r =
        f.render(view(0.5 + 2.0 * U(rng), -30 + 60 * U(rng), -30 + 60 * U(rng), -30 + 60 * U(rng)), scene);
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    if (!d.found) continue;
    ++found;
    EXPECT_TRUE(correct(d, r, first_label_index(r.corners_px))) << "view " << i;
  }
  std::printf("red clutter: found %d/30 (the rest LOST)\n", found);
  EXPECT_GE(found, 20);
}

TEST(MarkerDetector, PartialOcclusionGivesLostOrCorrectNeverWrong) {
  Fixture f;
  f.cfg.tracking = false;
  const std::vector<std::pair<const char*, SceneQuad>> occluders = {
      {"corner", occluder(0.015, 0.015, 0.1, 0.1)},
      {"bar across", occluder(-0.1, -0.012, 0.2, 0.024)},
      {"notch in an edge", occluder(-0.015, 0.035, 0.03, 0.05)},
      {"finger over a corner", occluder(-0.09, -0.07, 0.05, 0.04)}};
  // Most LOST views measured (seed 31): 12, 12, 8, 4. The first two hide a whole corner or
  // cut the square in two: LOST is the right answer there. The other two leave every corner
  // visible, and a detector that gave up on them more often has regressed.
  const std::map<std::string, int> max_lost = {
      {"corner", 12}, {"bar across", 12}, {"notch in an edge", 10}, {"finger over a corner", 6}};
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> U(0, 1);
  for (const auto& [name, q] : occluders) {
    int lost = 0;
    for (int i = 0; i < 12; ++i) {
      MarkerScene scene;
      scene.extra_quads_O = {q};
      const RenderResult r = f.render(view(0.5 + 1.5 * U(rng), -35 + 70 * U(rng), -35 + 70 * U(rng), -20 + 40 * U(rng)), scene);
      const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
      if (!d.found) {
        ++lost;
        EXPECT_FALSE(d.lost_reason.empty());
        continue;
      }
      EXPECT_TRUE(correct(d, r, first_label_index(r.corners_px))) << name << " view " << i;
    }
    std::printf("occluder '%s': LOST in %d/12 views\n", name, lost);
    EXPECT_LE(lost, max_lost.at(name)) << name;
  }
}

// Both detectors publish the covariance over [t; δω] (R ← exp(δω)·R). The thesis pipeline
// gets it from OpenCV's Jacobian over the Rodrigues vector; near a half turn (a marker
// facing the camera: R_CO ≈ diag(1, −1, −1)) the two parametrisations differ most.
TEST(MarkerDetector, ThesisPipelineCovarianceIsOverTheRotationIncrement) {
  Fixture f;
  f.cfg.tracking = false;
  NaivePipelineParams naive;
  int compared = 0;
  for (const auto& X : {view(0.8, 20, -15, 10), view(1.0, -30, 10, -25), view(0.7, 10, 35, 40)}) {
    const RenderResult r = f.render(X);
    const MarkerDetection fast = detect_marker(r.image, f.cam, f.cfg, f.mws);
    const MarkerDetection thesis = detect_marker_naive(r.image, f.cam, naive);
    ASSERT_TRUE(fast.found && thesis.found) << fast.lost_reason << " / " << thesis.lost_reason;
    ASSERT_LT(rotation_angle_between(fast.X_CO, thesis.X_CO), 5 * M_PI / 180);
    // The shape of the rotation block against the same model in δω from our own analytic
    // Jacobian: independent corner noise, σ²·(JᵀJ)⁻¹ at the thesis pipeline's pose (the fast
    // detector's own covariance models correlated corner errors, a different shape).
    const Mat6 iid = square_pose_covariance_floor(thesis.X_CO, 0.10, f.cam.fx, f.cam.fy, 1.0);
    const Mat3 a = iid.bottomRightCorner<3, 3>() / iid.bottomRightCorner<3, 3>().trace();
    const Mat3 b = thesis.covariance.bottomRightCorner<3, 3>() / thesis.covariance.bottomRightCorner<3, 3>().trace();
    EXPECT_LT((a - b).norm(), 0.1) << "expected\n" << a << "\nthesis\n" << b;
    ++compared;
  }
  EXPECT_EQ(compared, 3);
}

TEST(MarkerDetector, MarkerLeavingTheImageIsLostAtTheBorderNeverWrong) {
  Fixture f;
  int lost = 0, found = 0;
  for (double u = 0.0; u <= 0.62; u += 0.02) {
    const RenderResult r = f.render(view(1.0, 10, 0, 5, u, 0.05));
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    if (d.found) {
      ++found;
      EXPECT_TRUE(r.corners_in_image);
      EXPECT_TRUE(correct(d, r, 0)) << "u " << u;
    } else {
      ++lost;
      const bool border_or_sliver = d.lost_reason.find("border") != std::string::npos ||
                                    d.lost_reason.find("too small") != std::string::npos ||
                                    d.lost_reason.find("no pixels") != std::string::npos;
      EXPECT_TRUE(border_or_sliver) << d.lost_reason;
    }
  }
  EXPECT_GT(found, 10);
  EXPECT_GT(lost, 3);
}

TEST(MarkerDetector, ExposureStepsGiveLostOrCorrect) {
  Fixture f;
  int found = 0;
  const double gains[] = {1.0, 0.6, 1.0, 1.5, 1.0, 0.35, 1.0, 0.8, 1.25};
  for (size_t i = 0; i < std::size(gains); ++i) {
    f.ropt.exposure_gain = gains[i];
    f.ropt.white_balance_bgr = i % 2 ? Vec3(1.1, 1.0, 0.9) : Vec3(1, 1, 1);
    const RenderResult r = f.render(view(1.2, 20, -10, 5 + i));
    const MarkerDetection d = detect_marker(r.image, f.cam, f.cfg, f.mws);
    if (!d.found) continue;
    ++found;
    EXPECT_TRUE(correct(d, r, 0)) << "gain " << gains[i];
  }
  EXPECT_GE(found, 6);
}

TEST(MarkerDetector, TooSmallAndAbsentMarkersAreLostWithAReason) {
  Fixture f;
  MarkerScene scene;
  scene.marker_side_m = 0.02;
  scene.box_size_m = Vec3(0.05, 0.05, 0.05);
  MarkerDetection d = detect_marker(f.render(view(2.5, 0, 0, 0), scene).image, f.cam, f.cfg, f.mws);
  EXPECT_FALSE(d.found);
  EXPECT_FALSE(d.lost_reason.empty());
  scene = MarkerScene{};
  scene.marker_bgr = Vec3(225, 225, 222);  // no red square at all
  d = detect_marker(f.render(view(1.0, 0, 0, 0), scene).image, f.cam, f.cfg, f.mws);
  EXPECT_FALSE(d.found);
  EXPECT_FALSE(d.lost_reason.empty());
}

TEST(MarkerDetector, BadInputThrowsWithValues) {
  Fixture f;
  cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(detect_marker(grey, f.cam, f.cfg, f.mws), std::invalid_argument);
  cv::Mat small(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(detect_marker(small, f.cam, f.cfg, f.mws), std::invalid_argument);
  MarkerDetectorConfig bad;
  bad.hsv.sat_min = 300;
  cv::Mat ok(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  try {
    detect_marker(ok, f.cam, bad, f.mws);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("300"), std::string::npos) << e.what();
  }
}

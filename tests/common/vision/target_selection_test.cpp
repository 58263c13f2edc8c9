#include "vgrasp/vision/target_selection.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/marker_pipeline.hpp"
#include "vgrasp/vision/renderer.hpp"
#include "vgrasp/vision/wild_scenes.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;

namespace {
Pose facing(double x, double y, double z, double roll_deg = 0) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(roll_deg * M_PI / 180, Vec3::UnitZ()).toRotationMatrix() *
               Eigen::Vector3d(1, -1, -1).asDiagonal();
  X.translation() = Vec3(x, y, z);
  return X;
}
}  // namespace

TEST(TargetSelection, CircularMedianHandlesTheRedWrapAround) {
  EXPECT_EQ(circular_median_hue({178, 179, 0, 1, 2}), 0);
  const int m = circular_median_hue({175, 176, 177, 178, 1});
  EXPECT_EQ(m, 177);
  double spread = 0;
  EXPECT_EQ(circular_median_hue({90, 90, 91}, &spread), 90);
  EXPECT_NEAR(spread, 1.0 / 3, 1e-9);
}

TEST(TargetSelection, PickOnTheRedSquareGivesAWrappingRangeThatSelectsItAndNotTheBackground) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  RenderOptions ro;
  ro.noise_sigma = 4;
  MarkerScene sc;
  sc.X_CO = facing(0, 0, 0.8, 10);
  const RenderResult r = render_marker_scene(cam, sc, ro, ws);
  const PickResult p = hsv_range_from_pick(r.image, static_cast<int>(r.centre_px.x()), static_cast<int>(r.centre_px.y()));
  EXPECT_TRUE(p.hue_used);
  EXPECT_TRUE(p.range.wraps()) << p.range.hue_min << ".." << p.range.hue_max;
  EXPECT_TRUE(p.range.validate().empty()) << p.range.validate();
  // The picked range segments the marker: the detector finds it with this range.
  MarkerDetectorConfig cfg;
  cfg.hsv = p.range;
  MarkerWorkspace mws;
  const MarkerDetection d = detect_marker(r.image, cam, cfg, mws);
  ASSERT_TRUE(d.found) << d.lost_reason;
  // White box and wood table are outside the range.
  EXPECT_FALSE(hsv_in_range(225, 225, 222, p.range));
  EXPECT_FALSE(hsv_in_range(70, 110, 150, p.range));
}

TEST(TargetSelection, WeaklySaturatedPickSelectsByValue) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(30, 30, 30));  // black marker on grey
  img(cv::Rect(0, 50, 100, 50)).setTo(cv::Scalar(160, 160, 160));
  const PickResult p = hsv_range_from_pick(img, 50, 20);
  EXPECT_FALSE(p.hue_used);
  EXPECT_EQ(p.range.hue_min, 0);
  EXPECT_EQ(p.range.hue_max, 179);
  EXPECT_TRUE(hsv_in_range(30, 30, 30, p.range));
  EXPECT_FALSE(hsv_in_range(160, 160, 160, p.range));
}

// A range typed by a user (--hsv of detect, vision_server, wild_eval): six integers, each
// field checked; an error names what was expected or which field is out of range.
TEST(TargetSelection, ATypedRangeIsParsedOrRejectedNamingTheField) {
  const HsvRange r = parse_hsv_range("172,8,140,255,60,250");
  EXPECT_EQ(r.hue_min, 172);
  EXPECT_EQ(r.hue_max, 8);
  EXPECT_TRUE(r.wraps());
  EXPECT_EQ(r.sat_min, 140);
  EXPECT_EQ(r.val_max, 250);
  auto message = [](const std::string& text) {
    try {
      parse_hsv_range(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("170,10,120,255,60").find("six integers"), std::string::npos);
  EXPECT_NE(message("170,10,120,255,60,255,1").find("six integers"), std::string::npos);
  EXPECT_NE(message("170,10,120,255,60,255x").find("six integers"), std::string::npos);
  EXPECT_NE(message("190,10,120,255,60,255").find("hue_min"), std::string::npos);
  EXPECT_NE(message("170,10,200,100,60,255").find("sat_min > sat_max"), std::string::npos);
}

TEST(TargetSelection, PickOutsideTheImageThrowsWithTheValues) {
  cv::Mat img(100, 120, CV_8UC3, cv::Scalar(0, 0, 255));
  try {
    hsv_range_from_pick(img, 130, 5);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("130"), std::string::npos) << e.what();
  }
  EXPECT_THROW(hsv_range_from_pick(cv::Mat(), 0, 0), std::invalid_argument);
}

TEST(TargetSelection, AdaptationFollowsSlowDimmingAndGivesUpWhenTooDark) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  RenderOptions ro;
  ro.noise_sigma = 3;
  MarkerScene sc;
  sc.X_CO = facing(0.02, 0.01, 0.9, 5);
  RenderResult r = render_marker_scene(cam, sc, ro, ws);
  const PickResult pick = hsv_range_from_pick(r.image, static_cast<int>(r.centre_px.x()), static_cast<int>(r.centre_px.y()));
  AdaptState st = make_adapt_state(pick);
  MarkerDetectorConfig fixed_cfg, adapt_cfg;
  fixed_cfg.hsv = adapt_cfg.hsv = pick.range;
  MarkerWorkspace w_fixed, w_adapt;
  int lost_fixed = 0, lost_adapt = 0;
  // Exposure falls from 1.0 to 0.32 over 60 frames.
  for (int f = 0; f < 60; ++f) {
    ro.exposure_gain = 1.0 - 0.68 * f / 59.0;
    ro.seed = static_cast<std::uint64_t>(f + 1);
    r = render_marker_scene(cam, sc, ro, ws);
    const MarkerDetection a = detect_marker(r.image, cam, fixed_cfg, w_fixed);
    lost_fixed += !a.found;
    adapt_cfg.hsv = st.range;
    const MarkerDetection b = detect_marker(r.image, cam, adapt_cfg, w_adapt);
    lost_adapt += !b.found;
    if (b.found) adapt_hsv_range(r.image, b.corners_px, AdaptOptions{}, st);
  }
  std::printf("slow dimming to 32 %%: lost frames fixed range %d, adapted %d; val_min now %d\n", lost_fixed, lost_adapt,
              st.range.val_min);
  EXPECT_GT(lost_fixed, 5);
  EXPECT_EQ(lost_adapt, 0);
  EXPECT_FALSE(st.gave_up) << st.reason;
  EXPECT_EQ(st.range.hue_min, pick.range.hue_min);  // hue anchored
  // Much darker: adaptation reports that it gives up.
  ro.exposure_gain = 0.12;
  r = render_marker_scene(cam, sc, ro, ws);
  EXPECT_FALSE(adapt_hsv_range(r.image, r.corners_px, AdaptOptions{}, st));
  EXPECT_TRUE(st.gave_up);
  EXPECT_NE(st.reason.find("dark"), std::string::npos) << st.reason;
}

// Black and dark-blue markers end to end through the vision server's pipeline: the click,
// detection, adaptation and pose, while the exposure falls to 45 % and rises to 120 % (the
// white box stays below saturation: clipped edges bias corners, a separate matter). The
// black one must not be taken for a colour (noise on a dark patch has a high saturation)
// and neither may give up (a black target's value is low by definition).
TEST(TargetSelection, DarkMarkersArePickedDetectedAndFollowedEndToEnd) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  for (const Vec3& bgr : {Vec3(22, 22, 22), Vec3(95, 35, 20)}) {
    RenderOptions ro;
    ro.noise_sigma = 3;
    ro.blur_sigma_px = 0.6;
    MarkerScene sc;
    sc.marker_bgr = bgr;
    sc.X_CO = facing(0.03, 0.02, 0.8, 10);
    RenderResult r = render_marker_scene(cam, sc, ro, ws);
    MarkerPipelineOptions po, po_fixed;
    po_fixed.adapt_to_lighting = false;
    MarkerPipeline adaptive(po), fixed(po_fixed);
    const PickResult& p = adaptive.pick(r.image, r.centre_px.x(), r.centre_px.y());
    std::printf("pick on BGR (%.0f, %.0f, %.0f): hue used %d, range hue %d..%d sat %d..%d val %d..%d\n", bgr.x(), bgr.y(),
                bgr.z(), p.hue_used, p.range.hue_min, p.range.hue_max, p.range.sat_min, p.range.sat_max,
                p.range.val_min, p.range.val_max);
    fixed.pick(r.image, r.centre_px.x(), r.centre_px.y());
    int lost_adaptive = 0, lost_fixed = 0, wrong = 0;
    const int frames = 120;
    for (int f = 0; f < frames; ++f) {
      const double phase = static_cast<double>(f) / (frames - 1);
      ro.exposure_gain = phase < 0.5 ? 1.0 - 1.1 * phase : 0.45 + 1.5 * (phase - 0.5);  // 1 → 0.45 → 1.2
      ro.seed = static_cast<std::uint64_t>(f + 1);
      r = render_marker_scene(cam, sc, ro, ws);
      const MarkerDetection& a = adaptive.process(r.image, cam, false);
      lost_adaptive += !a.found;
      if (a.found) {
        double corner_px = 0;  // modulo the square's labelling
        (void)truth_in_detection_labels(r.corners_px, r.X_CO, a.corners_px, &corner_px);
        const bool bad = corner_px > 0.5 || (a.X_CO.translation() - r.X_CO.translation()).norm() > 0.01;
        wrong += bad;
        if (f == 0 || bad) std::printf("  frame %d: corners %.3f px off, translation %.1f mm off\n", f, corner_px,
                                       1000 * (a.X_CO.translation() - r.X_CO.translation()).norm());
      } else if (lost_adaptive == 1) {
        std::printf("  frame %d LOST: %s\n", f, a.lost_reason.c_str());
      }
      for (const auto& note : adaptive.take_notes()) ADD_FAILURE() << "BGR " << bgr.transpose() << ": " << note;
      // The same frames with adaptation off.
      lost_fixed += !fixed.process(r.image, cam, false).found;
    }
    std::printf("marker BGR (%.0f, %.0f, %.0f), exposure 1 -> 0.45 -> 1.2: lost %d/%d adapted, %d/%d with the picked range; "
                "range now val %d..%d sat %d..%d\n",
                bgr.x(), bgr.y(), bgr.z(), lost_adaptive, frames, lost_fixed, frames, adaptive.range().val_min,
                adaptive.range().val_max, adaptive.range().sat_min, adaptive.range().sat_max);
    EXPECT_EQ(p.hue_used, bgr.x() != bgr.y()) << "a grey patch is selected by value, a coloured one by hue";
    EXPECT_EQ(lost_adaptive, 0) << bgr.transpose();
    EXPECT_EQ(wrong, 0) << bgr.transpose();
  }
}

TEST(TargetSelection, AdaptationGivesUpWhenTheHueDrifts) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace ws;
  MarkerScene sc;
  sc.X_CO = facing(0, 0, 0.9);
  RenderResult r = render_marker_scene(cam, sc, RenderOptions{}, ws);
  AdaptState st = make_adapt_state(hsv_range_from_pick(r.image, static_cast<int>(r.centre_px.x()), static_cast<int>(r.centre_px.y())));
  sc.marker_bgr = Vec3(40, 150, 190);  // orange now
  r = render_marker_scene(cam, sc, RenderOptions{}, ws);
  EXPECT_FALSE(adapt_hsv_range(r.image, r.corners_px, AdaptOptions{}, st));
  EXPECT_NE(st.reason.find("hue drifted"), std::string::npos) << st.reason;
}

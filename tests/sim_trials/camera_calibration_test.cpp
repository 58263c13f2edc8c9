// The trials' vision side works with a calibration of the simulated head camera made as a
// user makes one (chessboard views rendered through the true camera, then the calibrate
// tool's solver), not with the renderer's values: close to the truth, never equal to it,
// and actually the camera the detector uses.
#include <gtest/gtest.h>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/sim/camera_calibration.hpp"
#include "vgrasp/trials/trial.hpp"

namespace vgrasp::sim {
namespace {

TEST(SimulatedCalibration, IsCloseToTheTruthButNotTheTruthAndRepeatsPerSeed) {
  const vision::CameraIntrinsics truth = vision::default_synthetic_camera();
  CalibrationViewsOptions o;
  const vision::CalibrationResult a = calibrate_simulated_camera(truth, o);
  ASSERT_TRUE(a.ok) << a.error;
  EXPECT_EQ(a.images_used, o.views);
  EXPECT_LT(a.rms_px, 0.1);
  // Within the calibration test's documented tolerances (focal 0.5 %, principal point 2 px) ...
  EXPECT_NEAR(a.camera.fx, truth.fx, 0.005 * truth.fx);
  EXPECT_NEAR(a.camera.fy, truth.fy, 0.005 * truth.fy);
  EXPECT_NEAR(a.camera.cx, truth.cx, 2.0);
  EXPECT_NEAR(a.camera.cy, truth.cy, 2.0);
  EXPECT_NEAR(a.camera.distortion[0], truth.distortion[0], 0.02);
  // ... but estimated: noise and blur on 15 views leave a residual error.
  EXPECT_GT(std::abs(a.camera.fx - truth.fx) + std::abs(a.camera.cx - truth.cx) + std::abs(a.camera.cy - truth.cy), 0.01);
  const vision::CalibrationResult again = calibrate_simulated_camera(truth, o);
  EXPECT_EQ(again.camera.fx, a.camera.fx);
  o.seed = 2;
  EXPECT_NE(calibrate_simulated_camera(truth, o).camera.fx, a.camera.fx);
}

// The same placement, twice: with the simulated calibration the box is grasped; told a
// focal length 25 % too long, the detector puts the marker 25 % too far and the robot
// walks into the table (or stops short of a grasp) — the field reaches the detector.
TEST(SimulatedCalibration, TheTrialDetectsWithTheCalibrationItIsGiven) {
  TrialSpec spec;
  spec.world.placement.distance_m = 1.2;
  spec.client.walk.mode = control_client::WalkMode::kSingleStep;
  const vision::CalibrationResult cal = calibrate_simulated_camera(spec.world.camera);
  ASSERT_TRUE(cal.ok) << cal.error;
  spec.vision_camera = cal.camera;
  const TrialResult good = run_trial(control::suralp_description(), spec);
  EXPECT_EQ(good.outcome.kind, OutcomeKind::kGrasped) << good.outcome.detail;
  spec.vision_camera->fx *= 1.25;
  spec.vision_camera->fy *= 1.25;
  const TrialResult bad = run_trial(control::suralp_description(), spec);
  EXPECT_NE(bad.outcome.kind, OutcomeKind::kGrasped) << bad.outcome.detail;
  std::printf("calibrated: %s; focal +25 %%: %s (%s)\n", to_string(good.outcome.kind), to_string(bad.outcome.kind),
              bad.outcome.detail.c_str());
}

}  // namespace
}  // namespace vgrasp::sim

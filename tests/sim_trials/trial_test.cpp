// Closed-loop trials in one process (trials/trial.hpp) for placements the 200-trial run
// found failing. With perfect perception they isolate the behaviour's own planning.
#include <gtest/gtest.h>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/sim/camera_calibration.hpp"
#include "vgrasp/trials/trial.hpp"

namespace vgrasp::sim {
namespace {

struct Case {
  double distance_m, bearing_deg, yaw_deg;
};

// Placements 129 and 159 of `sim_trials 200` (seed 1, the second rounded): the box close and
// ahead. The grasp's analytic IK landed on another branch than the straight approach
// from the pre-grasp, so the last approach waypoint swung the whole arm and the wrist
// swept through the box's face (judged a collision, with perfect perception too). The
// approach now follows one branch to the grasp.
TEST(Trial, CloseBoxesAreGraspedWithoutSweepingTheArmThroughThem) {
  for (const Case c : {Case{0.8655, -8.32, -3.12}, Case{1.13, 25.0, -12.0}}) {
    for (const auto mode : {control_client::WalkMode::kSingleStep, control_client::WalkMode::kContinuous}) {
      TrialSpec spec;
      spec.perception = Perception::kPerfect;
      spec.world.placement.distance_m = c.distance_m;
      spec.world.placement.bearing_rad = control::deg2rad(c.bearing_deg);
      spec.world.placement.yaw_rad = control::deg2rad(c.yaw_deg);
      spec.client.walk.mode = mode;
      const TrialResult r = run_trial(control::suralp_description(), spec);
      EXPECT_EQ(r.outcome.kind, OutcomeKind::kGrasped)
          << "box at " << c.distance_m << " m, bearing " << c.bearing_deg << " deg, yaw " << c.yaw_deg << " deg, "
          << control_client::to_string(mode) << ": " << to_string(r.outcome.kind) << ": " << r.outcome.detail;
      EXPECT_TRUE(r.behaviour_claimed_grasp);
      std::printf("%s %.1f s: %s\n", to_string(r.outcome.kind), r.sim_time_s, r.outcome.detail.c_str());
    }
  }
}

// Placements 40 and 187 of `sim_trials 200` (seed 1), with the camera: the box 0.52 m
// away, below the camera's view at the start, while a smaller red object on the wall
// 2 m away is in view. Before the survey the robot tracked the decoy and walked into the
// table; before the back and side steps, the stand point (beside and behind the body)
// was out of reach of forward arcs even with perfect perception.
//
// Run in the world these placements were found in (no observation latency): with the
// default 40 ms, placement 40 single step loses the marker beside the box and, after the
// jump gate's reset, takes the wall's red decoy 2.6 m away for it and walks into the
// table — the known failure of the held-out seeds (docs/simulator.md), still open.
TEST(Trial, ANearBoxBelowTheViewIsFoundAndReachedWithCorrectiveSteps) {
  for (const int placement : {40, 187}) {
    for (const auto mode : {control_client::WalkMode::kSingleStep, control_client::WalkMode::kContinuous}) {
      TrialSpec spec;
      spec.world = trial_world(1, placement, 10.0);
      spec.latency = ObservationLatency{0, 0, 0};
      spec.client.walk.mode = mode;
      const TrialResult r = run_trial(control::suralp_description(), spec);
      EXPECT_EQ(r.outcome.kind, OutcomeKind::kGrasped)
          << "placement " << placement << ", " << control_client::to_string(mode) << ": " << to_string(r.outcome.kind)
          << ": " << r.outcome.detail;
      std::printf("%s %.1f s: %s\n", to_string(r.outcome.kind), r.sim_time_s, r.outcome.detail.c_str());
    }
  }
}

// Without the survey and without the height check the same placement ends in the table
// (the decoy wins): the test above depends on them, not on luck. The wall's decoy, taken
// for the marker, lies too high or too low for a box on a table (behaviour.target_*_height_m),
// so the height check alone is enough here too.
TEST(Trial, WithoutTheSurveyTheDecoyIsTrackedInstead) {
  TrialSpec spec;
  spec.world = trial_world(1, 40, 10.0);
  spec.latency = ObservationLatency{0, 0, 0};
  spec.client.search.survey = false;
  spec.client.behaviour.target_min_height_m = spec.client.behaviour.target_max_height_m = 0.0;
  const TrialResult r = run_trial(control::suralp_description(), spec);
  EXPECT_NE(r.outcome.kind, OutcomeKind::kGrasped) << r.outcome.detail;
  spec.client.behaviour = control_client::BehaviourConfig{};
  const TrialResult checked = run_trial(control::suralp_description(), spec);
  EXPECT_EQ(checked.outcome.kind, OutcomeKind::kGrasped) << checked.outcome.detail;
}

// Placement 861 of `sim_trials 1000 --seed 9640251`: the robot reaches the stand point
// about 60 degrees turned away from its heading, where the arm cannot reach the box. A
// turning back arc and the arc planner's next forward arc (towards an aim point beside the
// approach line) undid each other until the corrective steps were spent (UNREACHABLE
// "63 deg off its heading"); turning on until the heading is right, it grasps.
TEST(Trial, AtTheStandPointFarOffItsHeadingItTurnsUntilTheHeadingIsRight) {
  TrialSpec spec;
  spec.world = trial_world(9640251, 861, 10.0);
  // As sim_trials runs it: the head camera calibrated from the seed's chessboard views, the
  // default latency (40 +- 10 ms, 1 % lost).
  CalibrationViewsOptions co;
  co.seed = 9640251;
  const vision::CalibrationResult cal = calibrate_simulated_camera(spec.world.camera, co);
  ASSERT_TRUE(cal.ok) << cal.error;
  spec.vision_camera = cal.camera;
  const TrialResult r = run_trial(control::suralp_description(), spec);
  EXPECT_EQ(r.outcome.kind, OutcomeKind::kGrasped) << to_string(r.outcome.kind) << ": " << r.outcome.detail;
  std::printf("%s %.1f s: %s\n", to_string(r.outcome.kind), r.sim_time_s, r.outcome.detail.c_str());
}

}  // namespace
}  // namespace vgrasp::sim

// The trials' observation path is late and lossy by default, as a network and a camera
// are: 40 ± 10 ms from capture to the control client, in order, 1 % lost. The client
// still grasps (it places each observation at its capture time); two seconds late,
// every observation is stale on arrival and the robot never takes a step.
#include <gtest/gtest.h>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/trials/trial.hpp"

namespace vgrasp::sim {
namespace {

TrialSpec placement() {
  TrialSpec spec;
  spec.world.placement.distance_m = 1.2;
  spec.client.walk.mode = control_client::WalkMode::kSingleStep;
  return spec;
}

TEST(ObservationLatency, LateInOrderAndSometimesLostTheBoxIsStillGrasped) {
  const TrialSpec spec = placement();
  ASSERT_DOUBLE_EQ(spec.latency.mean_s, 0.040);
  const TrialResult r = run_trial(control::suralp_description(), spec);
  EXPECT_EQ(r.outcome.kind, OutcomeKind::kGrasped) << r.outcome.detail;
  const double n = static_cast<double>(r.observations_delivered + r.observations_dropped);
  ASSERT_GT(n, 300);
  // Delivered at the first 10 ms control tick after arrival: 40 ms + about half a tick.
  EXPECT_GT(r.mean_delay_s, 0.040);
  EXPECT_LT(r.mean_delay_s, 0.052);
  // 1 % of n lost: within four binomial standard deviations.
  const double sd = std::sqrt(n * 0.01 * 0.99);
  EXPECT_NEAR(static_cast<double>(r.observations_dropped), 0.01 * n, 4 * sd);
  std::printf("%.0f observations, %llu lost, mean delay %.1f ms: %s\n", n,
              static_cast<unsigned long long>(r.observations_dropped), 1e3 * r.mean_delay_s, to_string(r.outcome.kind));
}

TEST(ObservationLatency, TwoSecondsLateNoStepIsTaken) {
  TrialSpec spec = placement();
  spec.latency = ObservationLatency{2.0, 0.0, 0.0};
  spec.world.time_limit_s = 30;
  const TrialResult r = run_trial(control::suralp_description(), spec);
  EXPECT_NE(r.outcome.kind, OutcomeKind::kGrasped) << r.outcome.detail;
  EXPECT_EQ(r.outcome.steps, 0) << r.outcome.detail;
  EXPECT_GT(r.observations_delivered, 0u);
}

}  // namespace
}  // namespace vgrasp::sim

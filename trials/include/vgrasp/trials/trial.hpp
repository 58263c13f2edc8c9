#pragma once
// One closed-loop trial in one process, in the fast deterministic mode: the simulator's
// World, the vision server's detector (vision::detect_marker on the rendered frame, the
// observation through its wire form and the control client's validation), and the control
// client's Behaviour driving World::robot() — the same components robot_sim,
// vision_server and control_client run in the demo, wired by function calls instead of
// sockets. The clock advances with the control loop (100 Hz); a run is a deterministic
// function of its TrialSpec.
//
// Perception kPerfect replaces the camera by the ground truth X_CO whenever the marker is
// inside the image (same rate): the "oracle" run that tells whether a placement can be
// brought into the arm's workspace by this robot's walking at all.

#include <cstdint>
#include <optional>
#include <string>

#include "vgrasp/control_client/client_config.hpp"
#include "vgrasp/sim/world.hpp"

namespace vgrasp::sim {

enum class Perception { kCamera, kPerfect };

/// The observation path's delay in simulated time (camera exposure, transfer, detection):
/// each frame's observation reaches the control client mean ± jitter (Gaussian, never
/// negative) after its capture, in capture order as over TCP, and a share never arrives.
/// The client compensates with the capture time stamp, as over the network.
struct ObservationLatency {
  double mean_s = 0.040, jitter_s = 0.010, drop_probability = 0.01;
};

struct TrialSpec {
  WorldConfig world;
  control_client::ClientConfig client;
  Perception perception = Perception::kCamera;
  /// The intrinsics the vision side detects with (kCamera), e.g. calibrate_simulated_camera's;
  /// std::nullopt: the renderer's own, an exact calibration.
  std::optional<vision::CameraIntrinsics> vision_camera;
  /// kCamera only; ObservationLatency{0, 0, 0}: delivered in the tick the frame was rendered.
  ObservationLatency latency;
};

struct TrialResult {
  Outcome outcome;
  std::string final_state;        ///< the behaviour's last state
  bool behaviour_claimed_grasp = false;  ///< behaviour ended in DONE
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  std::uint64_t frames = 0, frames_found = 0;
  std::uint64_t observations_delivered = 0, observations_dropped = 0;  ///< usable ones, through the latency
  double mean_delay_s = 0.0;                                            ///< capture → delivery, of those delivered
  int decoys_found = 0;  ///< targets the behaviour's scale check found not to be the marker
};

/// Runs until the judge decides (the behaviour's final state, a collision, or the world's
/// time limit). Throws std::invalid_argument for invalid configurations.
TrialResult run_trial(const control::RobotDescription& description, const TrialSpec& spec);

/// Placement `index` of the trials with `seed` (sim_trials): distance 0.5–2.5 m, bearing
/// ±40°, yaw ±30°, noise, exposure (and its drift) and blur drawn from one generator per
/// placement, so any placement can be replayed on its own.
WorldConfig trial_world(std::uint64_t seed, int index, double camera_fps);

/// Wilson score interval for k successes out of n at 95 %.
std::pair<double, double> wilson_interval(std::uint64_t k, std::uint64_t n);

}  // namespace vgrasp::sim

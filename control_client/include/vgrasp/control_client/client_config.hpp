#pragma once
// The control client's configuration (config/control_client.yaml): gaze gains, search,
// walking, behaviour mode, grasp tolerances, the box and the marker's place on it.
// Every field has a default here (ClientConfig{} is usable); the file may set any subset.
// Units: SI; angles in degrees only in keys ending _deg (converted to radians here).
// Unknown keys and invalid values throw std::runtime_error naming the file and the key:
//   "config/control_client.yaml: gaze.lambda_per_s: expected a number > 0, got -1".

#include <string>

#include "vgrasp/control/safety_filter.hpp"
#include "vgrasp/control/arm_ik.hpp"
#include "vgrasp/control/gaze.hpp"
#include "vgrasp/control/walking.hpp"

namespace vgrasp::control_client {

enum class WalkMode { kSingleStep, kContinuous };
enum class GeneratorKind { kPreview, kFourier };
const char* to_string(WalkMode m);
const char* to_string(GeneratorKind g);

struct SearchConfig {
  double pan_amplitude_rad = control::deg2rad(60.0);  ///< sweep the neck pan over +-this
  double pan_speed_rad_s = control::deg2rad(30.0);
  double tilt_rad = control::deg2rad(0.0);
  double timeout_s = 30.0;                            ///< searching longer -> outcome LOST
  /// Survey (ours): at the first sighting, sweep the tilt over its whole range before
  /// committing, and track the marker seen nearest (the largest in the image: the thesis's
  /// largest-contour rule over the sweep, not one frame), so a smaller red object in view
  /// does not win over the target just below or above the view.
  bool survey = true;
  double survey_tilt_speed_rad_s = control::deg2rad(40.0);
  double survey_return_timeout_s = 3.0;  ///< turning back to the nearest sighting: give up after this
};

struct WalkConfig {
  WalkMode mode = WalkMode::kSingleStep;
  GeneratorKind generator = GeneratorKind::kPreview;
  double max_step_m = 0.10;            ///< B: longest body step
  double min_step_m = 0.02;            ///< shorter remaining moves are not walked
  double min_turn_radius_m = 0.30;     ///< |r_c| is never smaller (thesis: fixed minimum)
  /// Corrective steps (ours; the thesis walks forward arcs only): within fine_zone_m of the
  /// stand point, when no forward arc gets there (it is beside or behind the body, or the
  /// arc would end too near the table), one straight step back (<= max_back_step_m) or
  /// forward plus a side step (<= max_side_step_m); at most max_fine_steps of them.
  double max_back_step_m = 0.08;
  double max_side_step_m = 0.08;
  int max_fine_steps = 8;
  double fine_zone_m = 0.6;
  double step_period_s = 0.5;          ///< T of one swing
  double double_support_s = 0.1;       ///< tau
  double step_height_m = 0.04;
  double foot_lateral_m = 0.10;
  double zmp_forward_m = 0.04;
  int max_steps = 60;                  ///< more steps than this -> UNREACHABLE (no convergence)
  /// Where to stand is planned along the marker's face normal when the box is nearer than
  /// normal_trust_near_m, along the line of sight beyond normal_trust_far_m, blended between
  /// (a small marker's normal is noisy from afar). near >= far: always the normal.
  double normal_trust_near_m = 0.8;
  double normal_trust_far_m = 1.6;
  double min_face_distance_m = 0.22;   ///< no step ends with the pelvis nearer the marked face's plane...
  double table_half_width_m = 0.8;     ///< ...within this of the box sideways (the table)
  /// The walking generator's parameters for one plan (bridges that run the generator).
  control::WalkingParams walking_params(double com_height_m, double gravity_m_s2) const;
};

struct GraspConfig {
  control::GraspOptions options;       ///< approach, pre-grasp distance, clearance, IK limit margin
  double stand_x_m = 0.33;             ///< where the box centre should be in B to grasp (ahead)
  double stand_y_m = -0.25;            ///< (right of the pelvis: the right arm grasps)
  double arrive_tol_m = 0.04;          ///< at the stand point to within this...
  double arrive_tol_rad = control::deg2rad(8.0);  ///< ...and its heading to within this -> arrived (else turning steps)
  double arm_tol_rad = control::deg2rad(1.0);   ///< arm joints at target to within this
  double position_tol_m = 0.01;        ///< FK of the measured arm at the grasp point, before closing
  double squeeze_m = 0.01;             ///< close to (box width - squeeze)
  double grip_tol_m = 0.004;           ///< closed = opening within box width + this
  double lift_height_m = 0.05;
  double table_clearance_m = 0.02;     ///< arm above the table top (the box's bottom) by this
  /// The arm's links stay this far outside the box (link radius + margin), except the
  /// last finger_length_m before the gripper point (the fingers go around the box).
  double box_clearance_m = 0.015;
  double finger_length_m = 0.055;  ///< shorter than the hand's 6 cm: the palm at the wrist counts
  double phase_timeout_s = 10.0;       ///< one arm/gripper motion taking longer -> FAILED
};

struct BehaviourConfig {
  double tick_hz = 100.0;
  double settle_s = 0.3;               ///< standing still this long before an observation counts
  int observations_per_decision = 3;   ///< averaged X_BO per walking decision
  double freshness_s = 0.3;            ///< no observation for this long -> target lost
  double centred_tol = 0.05;           ///< |s| (normalised image error) counted as centred in TRACK
  double track_max_s = 2.0;            ///< TRACK -> APPROACH after this even if not centred (neck at a limit)
  /// An observation putting the marker farther than this (in W) from the current estimate
  /// is a jump the robot's own motion cannot explain (e.g. a smaller red object while the
  /// target is out of view): ignored, counted, logged once...
  double jump_gate_m = 0.25;
  /// ...unless nothing but such observations arrived for this long: then the estimate is
  /// reset to the new one (the first one was not it, or the target was really moved)...
  double jump_reset_s = 3.0;
  /// ...also after the first step while this is set (the default). Off, a far sighting after
  /// a search never replaces the estimate once the robot walks towards it: on held-out
  /// placements 7 of 12 table collisions were the robot walking to a red object seen 3 s
  /// into a search, and off they end LOST instead; but off also loses grasps that the reset
  /// recovers (200 trials on seed 1: 185 instead of 192 per mode). Measured in
  /// docs/simulator.md.
  bool jump_reset_after_walking = true;
  /// The scale check (geometry/static_scale.hpp): once the camera has moved this much (rms
  /// of its positions) while seeing the current target...
  double scale_min_spread_m = 0.12;
  /// ...a target whose estimates fit a scale k with |k - 1| above this (and above 3 sigma)
  /// is not the marker (the red decoys are 0.25-0.65 of its side: k = 1.5-4); 0 disables.
  double scale_tolerance = 0.25;
  /// Where the marker's centre can be above the floor (W's z = 0 is the floor the robot
  /// stands on): a box on a table. A sighting outside is not the marker: a red object on the
  /// floor, or a smaller red square, whose pose at the marker's size lies k times too far
  /// along its ray (below a table seen from above, above it seen from below). Both 0: off.
  double target_min_height_m = 0.5;
  double target_max_height_m = 1.2;
};

struct ClientConfig {
  control::GazeParams gaze;
  /// The safety layer between the behaviour and the robot (control/safety_filter.hpp):
  /// an independent second check, so its limits are looser than the behaviour's own.
  control::SafetyLimits safety;
  SearchConfig search;
  WalkConfig walk;
  GraspConfig grasp;
  BehaviourConfig behaviour;
  control::BoxDimensions box;
  Vec3 p_OF_face = Vec3::Zero();       ///< centre of the marked box face in O (marker off-centre)
  /// Throws std::runtime_error("SOURCE: KEY: ...") for the first invalid value.
  void validate(const std::string& source = "config") const;
};

/// Loads a YAML file (subset of keys; defaults for the rest). Throws std::runtime_error
/// naming the file and the key (unknown keys, wrong types, out-of-range values).
ClientConfig load_client_config(const std::string& path);
ClientConfig parse_client_config(const std::string& yaml_text, const std::string& source);

}  // namespace vgrasp::control_client

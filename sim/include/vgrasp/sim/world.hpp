#pragma once
// The simulated world of robot_sim: the robot (control::KinematicRobot, the same model the
// control client's tests use), a table with a box carrying the red marker, the head camera
// (rendered with vision::render_marker_scene at the calibrated intrinsics and distortion),
// and the judge that decides the outcome. Pure logic: no sockets, no files, no clock —
// time advances only through step(dt), so a run is a deterministic function of the
// configuration, its seed and the commands received.
//
// Frames (see common/include/vgrasp/geometry/frames.md):
//   W  world: floor at z = 0, the robot starts at the origin facing +x.
//   B  pelvis (x forward, y left, z up), X_WB from the robot model (its odometry is exact
//      here; the head oscillation below is the only thing it does not know about).
//   C  camera optical frame: X_WC = X_WB X_Bosc X_BC(q_neck), X_Bosc the head oscillation.
//   O  marker frame (centre of the marked face, x right, y up, z out of the face).
//   K  box centre: X_WK = X_WO translated by -depth/2 along z_O (the grasp point).
//   G  gripper: X_WG = X_WB FK(right arm, q_arm); z_G the approach axis, y_G the finger
//      closing axis (common/control/arm_ik.hpp).
// The table spans x_O in [-0.7, 0.7], z_O in [-0.9, 0] and its top is the box's bottom face
// (the renderer's environment); the floor is table_height_m below it.
//
// Judge (documented in docs/simulator.md): the grasp succeeds when the gripper closes on the box
// (fingers across the box's width, |y_G . x_O| >= cos 25 deg, gripper point within
// grasp_tol_m of the box centre) and then lifts it at least lift_min_m, without the arm
// (links sampled every 1 cm, radius arm_radius_m; the fingers, the last finger_length_m
// before the gripper point, only with the gripper open around the box) having entered the
// table top or the box,
// and without the body (a vertical cylinder of body_radius_m around the pelvis) having
// entered the table's footprint. Otherwise the failure reason (SimOutcomeKind).
// Under physics (WorldConfig::physics "mujoco") nothing is attached: the box is held if it is
// off the table (lifted at least 1 cm) with its centre within 3 cm of the gripper point; the
// grasp succeeds when the behaviour reports DONE with the box held and it stays held until
// it has been held 2 s, lifted at least lift_min_m; a box held and then back on the table or away from the hand is
// DROPPED; a pelvis below 0.45 m or tilted beyond 30 deg is FELL; the body in the table's
// footprint is COLLISION (the physics keeps the fingers out of the table and the box; the
// links do not collide). The judge reads the physics' truth; the robot reports its odometry.

#include <cstdint>
#include <memory>

#include "vgrasp/sim/mjcf.hpp"
#include "vgrasp/sim/mujoco_robot.hpp"
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/control/robot_model.hpp"
#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/renderer.hpp"

namespace vgrasp::sim {

enum class OutcomeKind { kGrasped, kNeverReached, kCollision, kDropped, kUnreachable, kLostTarget, kTimeout, kFailed, kFell };
const char* to_string(OutcomeKind k);  ///< "grasped", "never_reached", ...

struct Outcome {
  OutcomeKind kind = OutcomeKind::kTimeout;
  std::string detail;
  double t_s = 0.0;
  std::uint64_t steps = 0;
  double grasp_error_m = -1.0;       ///< gripper point vs box centre when the fingers closed (-1: never)
  double final_distance_m = 0.0;     ///< horizontal pelvis-to-box distance at the end
  /// Under physics: the robot's odometry (RobotState::X_WB) against the truth when decided —
  /// horizontal position and heading — and the largest growth of that error over one step
  /// (-1: kinematic, the odometry is the truth).
  double odometry_error_m = -1.0, odometry_yaw_error_rad = -1.0;
  double odometry_drift_per_step_m = -1.0, odometry_yaw_drift_per_step_rad = -1.0;
  bool success() const { return kind == OutcomeKind::kGrasped; }
};

/// Where the box stands, relative to the robot's start pose.
struct Placement {
  double distance_m = 1.2;   ///< horizontal, pelvis start to box centre
  double bearing_rad = 0.0;  ///< of the box seen from the start (positive left)
  double yaw_rad = 0.0;      ///< box turned about z from facing the start position
};

struct WorldConfig {
  Placement placement;
  // The box (width along x_O, height along y_O, depth behind the face), defaults equal to
  // the control client's box (config/control_client.yaml) so the gripper (0..80 mm) fits.
  double box_width_m = 0.06, box_height_m = 0.12, box_depth_m = 0.06;
  double marker_side_m = 0.05;
  double table_height_m = 0.75;
  bool clutter = true;           ///< objects on the table and the wall
  bool red_clutter = true;       ///< red objects smaller than the target
  double pelvis_height_m = 0.67; ///< pelvis above the floor while walking
  // Walking (the robot model): one body step = two swings of step_period_s, then a pause.
  double step_period_s = 0.5, double_support_s = 0.1;
  /// The pelvis follows the CoM of the Fourier walking generator (LIPM; forward surge and
  /// lateral sway, start and stop from standing) instead of a smooth arc profile.
  bool lipm_gait = true;
  /// "kinematic" (the model above) or "mujoco": the robot under physics (mujoco_robot.hpp),
  /// the box a free body held by the fingers' friction, the camera where the physics puts the
  /// head; the judge then decides from the physics (see World).
  std::string physics = "kinematic";
  // Head oscillation while a step is in progress (the thesis's reason to stop after each
  // step): roll and pitch of the head, amplitude and frequency.
  double head_oscillation_rad = 0.0, head_oscillation_hz = 2.0;
  // Camera: intrinsics and distortion, rate, image effects.
  vision::CameraIntrinsics camera = vision::default_synthetic_camera();
  double camera_fps = 30.0;
  double noise_sigma = 2.0;      ///< grey levels
  double blur_sigma_px = 0.6;
  double exposure_gain = 1.0;
  double exposure_drift = 0.05;  ///< slow exposure change: gain x (1 + drift sin(2 pi t / 7 s))
  int supersample = 4;           ///< edge anti-aliasing samples per axis
  // Judge.
  double grasp_tol_m = 0.015;
  double lift_min_m = 0.03;
  double arm_radius_m = 0.025;
  double finger_length_m = 0.06;  ///< the last part of the hand before the gripper point (palm behind it)
  double body_radius_m = 0.15;
  double time_limit_s = 240.0;
  std::uint64_t seed = 1;
  /// Throws std::invalid_argument naming the field for out-of-range values.
  void validate() const;
};

/// Something that happened, for the simulator's log (JSON lines) and the tests.
struct WorldEvent {
  double t_s = 0.0;
  std::string kind;    ///< "step_started", "step_done", "contact", "attached", "released", "collision", "outcome", ...
  std::string detail;
};

struct CameraImage {
  cv::Mat bgr;
  double t_s = 0.0;
  std::uint64_t sequence = 0;
  Pose X_CO = Pose::Identity();   ///< ground truth
  bool marker_in_view = false;    ///< all four corners inside the image
};

class World {
 public:
  /// Throws std::invalid_argument when the configuration is invalid.
  World(control::RobotDescription description, WorldConfig config);

  /// The robot to command (neck, arm, gripper, steps): the bridge applies commands here.
  /// The robot: the kinematic model, or the robot under physics with WorldConfig::physics "mujoco".
  control::RobotInterface& robot() { return physics_ ? static_cast<control::RobotInterface&>(*physics_) : robot_; }
  const control::RobotInterface& robot() const {
    return physics_ ? static_cast<const control::RobotInterface&>(*physics_) : robot_;
  }
  /// The robot under physics (null with the kinematic model).
  const MujocoRobot* physics() const { return physics_.get(); }
  const control::RobotDescription& description() const { return description_; }
  const WorldConfig& config() const { return config_; }

  /// Advances the world by dt (0 < dt <= 0.1 s): robot, box, judge. After the outcome is
  /// decided the world keeps running (so a client can be told) but the outcome stays.
  void step(double dt);
  double time() const { return robot().read().t_s; }

  /// A camera frame is due (its time has come); render_camera() renders it and schedules
  /// the next one at 1 / camera_fps.
  bool camera_due() const { return time() + 1e-9 >= next_frame_t_; }
  CameraImage render_camera();
  /// Schedules the next frame without rendering this one (nobody is looking).
  void skip_camera_frame();

  /// The control client's behaviour state (via the bridge): a final state decides the
  /// outcome ("DONE" is judged against what really happened).
  void report_behaviour(const std::string& state, const std::string& reason, bool final);

  const std::optional<Outcome>& outcome() const { return outcome_; }
  /// Events since the last call (oldest first).
  std::vector<WorldEvent> take_events();

  Pose X_WO() const;  ///< the marker now (moves with the box when held)
  Pose X_WK() const;  ///< box centre now
  Pose X_WC() const;  ///< camera now (with the head oscillation)
  Pose X_WG() const;  ///< gripper now
  bool box_held() const { return attached_; }
  /// The box centre's height above its place on the table (m).
  double box_lift_m() const { return X_WK().translation().z() - X_WK0_.translation().z(); }

  /// Marker pose in W for a placement (also used by the trials' map).
  static Pose marker_in_world(const WorldConfig& c);
  /// The same layout for the physics model (the table top and the box, in W).
  static MjcfWorld mjcf_world(const WorldConfig& c);
  /// The table in the marker frame O: x_O in [min, max], z_O in [min, max], top at the box's bottom.
  static constexpr double kTableXMin = -0.7, kTableXMax = 0.7, kTableZMin = -0.9, kTableZMax = 0.0;
  static constexpr double kTableTopThickness = 0.04;

 private:
  void judge(double dt);
  /// Physics: the odometry's horizontal position error (estimate - truth, W) and heading error (rad).
  std::pair<Vec2, double> odometry_error() const;
  void decide(OutcomeKind kind, const std::string& detail);
  void event(const std::string& kind, const std::string& detail);
  double contact_opening(const control::RobotState& rs);
  /// The arm's links against the table and the box (the last finger length may surround it),
  /// and with `gripper` the gripper point against the box and the table, for the robot at
  /// rs (pelvis, arm joints).
  std::optional<std::string> arm_collision(const control::RobotState& rs, bool gripper = true) const;
  bool point_in_box(const Pose& X_KW, const Vec3& p_W, double inflate_m) const;

  control::RobotDescription description_;
  WorldConfig config_;
  control::KinematicRobot robot_;
  Pose X_WO0_, X_WK0_;
  bool attached_ = false, was_attached_ = false;
  std::unique_ptr<MujocoRobot> physics_;
  double held_since_s_ = -1.0;  ///< physics: since when the box is off the table between the fingers
  bool done_reported_ = false;  ///< physics: DONE came with the box held; the verdict after 2 s of holding
  void judge_physics();
  void judge_physics_done();
  /// The body in the table's footprint (COLLISION) or the time limit (TIMEOUT).
  void judge_body_and_time(const Vec3& p_W_pelvis, double t_s);
  Pose X_GK_ = Pose::Identity();   ///< box in the gripper while held
  double close_error_m_ = -1.0;
  std::uint64_t last_steps_done_ = 0;
  /// Physics: the odometry's error (position in W, heading) at the last step's end, and the
  /// largest growth over one step so far.
  Vec2 odometry_error_at_step_ = Vec2::Zero();
  double odometry_yaw_error_at_step_ = 0.0, odometry_drift_max_m_ = 0.0, odometry_yaw_drift_max_rad_ = 0.0;
  bool was_stepping_ = false;
  double next_frame_t_ = 0.0;
  std::uint64_t frame_sequence_ = 0;
  std::optional<Outcome> outcome_;
  std::vector<WorldEvent> events_;
  std::string behaviour_state_;
  vision::MarkerScene scene_;
  vision::RenderOptions render_;
  vision::RenderWorkspace workspace_;
  std::mt19937_64 rng_;
  double exposure_phase_ = 0.0;
};

}  // namespace vgrasp::sim

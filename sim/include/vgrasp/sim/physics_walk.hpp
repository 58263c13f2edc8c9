#pragma once
// Walking under physics without a stabiliser: the walking generator's references (CoM,
// feet, pelvis yaw) through the leg IK into the joint servo's targets at the generator's
// tick, the pelvis free. What the open-loop gait does to a 114 kg robot with the mass
// distribution of the description — the baseline a balance stabiliser has to beat.
// Measured: whether and when it falls (pelvis below 0.45 m or tilted beyond 30 deg), the
// ZMP from the ankle force/torque sensors against the generator's reference, and where the
// pelvis ends up against the plan. The robot's IMU runs its attitude filter and fall
// detector (control::AttitudeFilter at every physics step, control::FallDetector at the
// control tick) along, for their figures: the
// filter's tilt against the truth, and when a fall was detected against when it happened
// (the plan goes on after a detection: no safe stop here, so a false alarm shows as one).
#include <array>
#include <cstdint>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "vgrasp/control/attitude.hpp"
#include "vgrasp/control/balance.hpp"
#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/control/walking.hpp"
#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::sim {

struct PhysicsWalkOptions {
  control::WalkingParams walking;
  int swings = 6;
  std::string generator = "preview";   ///< preview | fourier
  double servo_settle_s = 0.05;
  double turn_radius_m = std::numeric_limits<double>::infinity();
  /// Place the pelvis so that the whole body's CoM (the description's masses) follows the
  /// reference, instead of the pelvis point com.p_BCoM.
  bool whole_body_com = false;
  /// The leg odometry's support from the gait's phase (else from the soles' forces).
  bool odometry_from_phase = true;
  /// A push on the pelvis (N, in W) for push_duration_s from push_at_s (none when zero).
  Vec3 push_n = Vec3::Zero();
  double push_at_s = 0.0, push_duration_s = 0.1;
  /// The balance stabiliser (control::BalanceStabiliser) on the sensors, the encoders and the
  /// leg odometry; std::nullopt: open loop.
  std::optional<control::BalanceOptions> balance;
  control::AttitudeOptions attitude;
  control::FallDetectorOptions fall;
};

/// One control tick of a walk, for plots (Fig. 3.10's layout) and for the targets' checks.
struct PhysicsWalkSample {
  double t_s = 0.0;
  Vec2 zmp_ref = Vec2::Zero();       ///< the generator's ZMP reference, W
  Vec2 zmp_measured = Vec2::Zero();  ///< from the ankle force/torque sensors (valid if fz_total_n > 100)
  Vec2 zmp_contacts = Vec2::Zero();  ///< centre of pressure of the floor's contact forces
  Vec3 com_ref = Vec3::Zero();       ///< the generator's CoM reference
  Vec3 com_true = Vec3::Zero();      ///< the whole body's centre of mass (the physics' truth)
  Vec2 zmp_planned = Vec2::Zero();   ///< the multibody ZMP of the commanded motion (multibody_zmp)
  Vec2 zmp_desired = Vec2::Zero();   ///< the stabiliser's (the reference when open loop)
  double fz_right_n = 0.0, fz_left_n = 0.0;  ///< the soles' vertical forces (sensors)
  /// Distance from the contact forces' centre of pressure to the edge of the support polygon
  /// (the soles in contact; negative outside).
  double support_margin_m = 0.0;
  control::SupportPhase phase = control::SupportPhase::kDouble;
  double tilt_rad = 0.0;            ///< the pelvis's tilt (truth)
  double tilt_estimated_rad = 0.0;  ///< the attitude filter's
};

struct PhysicsWalkResult {
  bool fell = false;
  double fell_at_s = -1.0;
  double duration_s = 0.0;          ///< of the plan
  double simulated_s = 0.0;
  double zmp_rms_m = 0.0;           ///< measured vs reference ZMP, over the ticks with the robot on its feet
  Vec2 zmp_mean_error_m = Vec2::Zero();  ///< its mean (measured - reference), in W
  double sensor_vs_contacts_rms_m = 0.0;  ///< the sensors' ZMP against the contact forces' centre of pressure
  double planned_vs_reference_rms_m = 0.0;  ///< the commanded motion's multibody ZMP against the reference
  /// Share of the ticks on the feet (soles' contact forces > 100 N) whose contact centre of
  /// pressure lies at least 15 mm inside the support polygon.
  double margin_15mm_share = 0.0;
  double max_tilt_rad = 0.0;
  double final_position_error_m = 0.0;  ///< pelvis against the plan's last pelvis pose (if it did not fall)
  double final_yaw_rad = 0.0, planned_yaw_rad = 0.0;  ///< the pelvis's heading at the end, and the plan's
  double wall_s = 0.0;
  /// The robot's leg odometry (control::LegOdometry: encoders, sole forces, gyro) against the
  /// simulator's truth at the end of the plan, and its support changes.
  double odometry_position_error_m = 0.0, odometry_yaw_error_rad = 0.0;
  std::uint64_t odometry_support_changes = 0;
  /// The attitude filter's tilt against the truth (rms and worst over the walk, until a fall),
  /// and when the fall detector fired (< 0: never).
  double tilt_error_rms_rad = 0.0, tilt_error_max_rad = 0.0;
  double fall_detected_at_s = -1.0;
  std::string fall_detection;  ///< the detector's reason
  std::string reason;               ///< why it fell, or an IK failure
  std::vector<PhysicsWalkSample> trace;  ///< one per control tick
};

PhysicsWalkResult walk_under_physics(const control::RobotDescription& robot, const PhysicsWalkOptions& options);

/// Signed distance (m) from p_W to the edge of the support polygon, the convex hull of the
/// given soles (length x width rectangles centred on each X_WF, in its x-y plane); positive
/// inside, -infinity without soles.
double support_margin(const std::vector<Pose>& X_WF_soles, double length_m, double width_m, const Vec2& p_W);

class MujocoModel;
struct JointServo;

/// One sole's measurement from its ankle force/torque sensors (sensor ids of `model`; what
/// the foot exerts on the leg): the normal force and the centre of pressure in the sole's
/// frame F, the sole placed at X_WF (the truth, or where the robot believes it is).
control::SoleMeasurement sole_measurement(const MujocoModel& model, int force_sensor, int torque_sensor, const Pose& X_WF);
/// The soles' combined centre of pressure in W, of the soles carrying more than 10 N;
/// std::nullopt when together they carry 100 N or less (the robot is not on its feet).
std::optional<Vec2> combined_cop(const std::array<control::SoleMeasurement, 2>& soles);

/// The legs' joint angles for walking references, through the leg IK: the pelvis placed so
/// that the whole body's centre of mass (the description's masses, in a kinematic copy of
/// the MJCF model: `mjcf`) is at the reference's CoM, with the upper body where
/// sync() last put it; or, with whole_body_com false, the description's pelvis
/// point p_BCoM at the reference (control::pelvis_pose_for), as the kinematic robot does.
class LegPostures {
 public:
  LegPostures(const control::RobotDescription& robot, const std::string& mjcf, bool whole_body_com = true);
  ~LegPostures();
  /// Takes the joints other than the legs' (arm, neck, fingers) from `model`'s state (the
  /// robot's encoders; model must be the same MJCF), the legs' as the next seeds, and where
  /// the whole body's CoM is against the pelvis as the next first guess.
  void sync(const MujocoModel& model);
  /// Pelvis and legs for `w` (the seeds: the previous solution); false when the IK fails
  /// (the previous solution then stays).
  bool solve(const control::WalkingReference& w);
  const Pose& X_WB() const { return X_WB_; }
  const Eigen::VectorXd& q_right() const { return q_right_; }
  const Eigen::VectorXd& q_left() const { return q_left_; }
  /// The kinematic copy's qpos as of the last solve() (the commanded whole-body posture).
  const double* qpos() const;
  MujocoModel& model() { return *planner_; }
  int root_body() const { return pelvis_; }

 private:
  const control::RobotDescription& robot_;
  bool whole_body_com_;
  std::unique_ptr<MujocoModel> planner_;
  int root_ = -1, pelvis_ = -1;
  std::vector<int> right_, left_;
  std::vector<bool> own_qpos_;
  Pose X_WB_ = Pose::Identity();
  Eigen::VectorXd q_right_, q_left_;
  Vec3 offset_B_ = Vec3::Zero();  ///< the whole body's CoM against p_BCoM, in B, as last solved
};

/// The ZMP (ground z = 0) of a whole-body motion of `model`'s robot, given as its qpos at
/// every tick of dt (the free joint included): from the rate of the total linear momentum
/// (the CoM's acceleration by central differences) and of the angular momentum about the
/// CoM (MuJoCo's subtree_angmom of `root_body`, velocities from differences of the
/// positions). What the cart-table model leaves out: the limbs' own motion. The first and
/// last tick repeat their neighbours'.
std::vector<Vec2> multibody_zmp(MujocoModel& model, int root_body, const std::vector<std::vector<double>>& qpos, double dt);
/// Puts the robot of `m` standing with its pelvis at X_WB (2 mm above, to settle), the soles
/// flat under the hips on the floor, and the servo's leg targets there. Throws
/// std::runtime_error when the leg IK has no posture for that height.
void hold_standing(MujocoModel& m, JointServo& servo, const control::RobotDescription& robot, const Pose& X_WB);

}  // namespace vgrasp::sim

#pragma once
// The robot model: every kinematic number of SURALP in one constant struct.
// Chains use standard (distal) Denavit–Hartenberg parameters, the convention of
// the thesis's Tables 3.4 and 6.1:  X_{i-1,i}(q) = Rz(q + theta_offset) Tz(d) Tx(a) Rx(alpha).
// Each chain is anchored in the pelvis frame B by X_B0 (DH frame 0 in B) and ends in
// a tool frame (camera C, gripper G, sole F) given by X_nT (tool in the last DH frame).
// Units: metres, radians, seconds (the YAML file uses degrees, keys end in _deg).
// Which numbers come from the thesis and which are ours: config/robot/suralp.yaml.

#include <string>
#include <vector>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

/// Most joints in one chain (arm/leg: 6, neck: 2); sizes fixed-capacity Eigen types.
inline constexpr int kMaxChainJoints = 7;

struct DhLink {
  double a_m = 0.0;
  double alpha_rad = 0.0;
  double d_m = 0.0;
  double theta_offset_rad = 0.0;  ///< theta = q + theta_offset
};

struct JointSpec {
  std::string name;
  double min_rad = 0.0;
  double max_rad = 0.0;
  double max_velocity_rad_s = 0.0;
  double max_acceleration_rad_s2 = 0.0;  ///< 0 = not limited (the safety layer's setpoint limits)
};

struct DhChain {
  std::string name;                 ///< "neck", "right_arm", ...: the YAML key
  Pose X_B0 = Pose::Identity();     ///< DH frame 0 in the pelvis frame B
  std::vector<DhLink> links;        ///< one per joint
  std::vector<JointSpec> joints;    ///< same size as links
  Pose X_nT = Pose::Identity();     ///< tool frame (C, G or F) in the last DH frame
  int size() const { return static_cast<int>(links.size()); }
};

struct RobotDescription {
  std::string name = "SURALP";
  DhChain neck;       ///< pan, tilt; tool = camera optical frame C (Table 6.1 + our mount)
  DhChain right_arm;  ///< shoulder roll 1, shoulder pitch, shoulder roll 2, elbow, wrist roll, wrist pitch; tool = G
  DhChain left_arm;   ///< mirror of the right arm; tool = G
  DhChain right_leg;  ///< hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll (Table 3.4); tool = F
  DhChain left_leg;
  JointSpec gripper;  ///< opening in metres (min_rad/max_rad hold metres here, max velocity m/s)
  JointSpec waist;    ///< not used by the kinematics (the pelvis frame is below the waist)

  // Links of Table 3.1 (also embedded in the DH parameters; kept for checks and planners).
  double upper_leg_m = 0.280;
  double lower_leg_m = 0.270;
  double sole_ankle_m = 0.124;
  double foot_length_m = 0.240;
  double foot_width_m = 0.150;
  double upper_arm_m = 0.219;
  double lower_arm_m = 0.255;

  double com_height_m = 0.70;  ///< LIPM constant CoM height z_c above the ground (ours)
  Vec3 p_BCoM = Vec3::Zero();  ///< CoM in the pelvis frame (ours: at the pelvis centre)
  double gravity_m_s2 = 9.81;

  /// Every problem found, each naming its key ("right_arm.joints[3].min_deg: ...");
  /// empty when the description is usable by the kinematics and IK in this library.
  std::vector<std::string> validate() const;
  /// Throws std::invalid_argument listing every problem of validate().
  void validate_or_throw() const;
};

/// The built-in SURALP description; the same numbers as config/robot/suralp.yaml.
RobotDescription suralp_description();

/// Degrees to radians and back.
constexpr double deg2rad(double deg) { return deg * 0.017453292519943295; }
constexpr double rad2deg(double rad) { return rad * 57.29577951308232; }

}  // namespace vgrasp::control

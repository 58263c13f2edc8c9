#pragma once
// Gaze control by image-based visual servoing (thesis ch. 5): keep the marker centre at
// the image centre with the 2-DoF neck (pan, tilt).
//  - Eq. (5.12): interaction matrix of an image point s = (x_n, y_n) (normalised camera
//    coordinates, x right, y down) at depth Z: s_dot = L(s, Z) V_C, V_C = (v, w) of the
//    camera in C.
//  - kThesis: the law of Eq. (5.17), w = -lambda L^-1 e with the constant L = [[0,-1],[1,0]],
//    w_x driving the tilt and w_y (negated) the pan, as on SURALP. Exact only at the image
//    centre and for a camera whose axes are aligned with the neck axes (ours is pitched 30 deg).
//  - kFullInteraction (ours): e_dot = L(s, Z) (J_C q_dot + V_body), so
//    q_dot = -(L J_C)^-1 (lambda e + L V_body), with the neck Jacobian J_C of the camera in C,
//    the measured depth Z, and (optionally) the feed-forward V_body of the camera twist caused
//    by the pelvis motion while walking (known from the walking reference).
// Saturation: q_dot is scaled (direction kept) to the joint velocity limits, and the next
// command is clamped to the joint limits (the law has no integrator, and the commanded
// position never runs past a limit, so nothing winds up).

#include <Eigen/Core>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

using Mat26 = Eigen::Matrix<double, 2, 6>;

/// Eq. (5.12). Throws std::invalid_argument for Z <= 0.
Mat26 point_interaction_matrix(double x_n, double y_n, double depth_m);

enum class GazeMode { kThesis, kFullInteraction };

struct GazeParams {
  GazeMode mode = GazeMode::kFullInteraction;
  double lambda_per_s = 3.0;      ///< convergence rate of the image error
  bool feed_forward = true;       ///< cancel the camera motion caused by the body (walking)
  double default_depth_m = 1.0;   ///< Z when no measured depth is given
  double limit_margin_rad = 0.0;  ///< stay this far inside the neck limits
  void validate() const;          ///< throws std::invalid_argument naming the key
};

struct GazeMeasurement {
  Vec2 s = Vec2::Zero();   ///< marker centre, normalised image coordinates (desired: 0, 0)
  double depth_m = 0.0;    ///< Z of the marker centre in C (from X_CO); <= 0: unknown
};

/// Pelvis motion in the world (from the walking reference or odometry), for feed-forward.
struct BodyMotion {
  Pose X_WB = Pose::Identity();
  Vec3 v_WB = Vec3::Zero();  ///< velocity of the pelvis origin, in W
  Vec3 w_WB = Vec3::Zero();  ///< angular velocity of the pelvis, in W
};

struct GazeCommand {
  Vec2 q_dot = Vec2::Zero();   ///< neck (pan, tilt) velocity after saturation, rad/s
  Vec2 q_next = Vec2::Zero();  ///< q + q_dot dt, inside the limits
  bool velocity_saturated = false;
  bool at_limit = false;
};

/// One control tick. `body` may be null (no feed-forward). dt > 0 (throws otherwise).
GazeCommand gaze_control(const RobotDescription& robot, const GazeParams& params, const Vec2& q_neck,
                         const GazeMeasurement& m, const BodyMotion* body, double dt);

/// Camera twist in C caused by the body motion alone (the feed-forward term), neck at q_neck.
Eigen::Matrix<double, 6, 1> camera_twist_from_body(const RobotDescription& robot, const Vec2& q_neck,
                                                   const BodyMotion& body);

}  // namespace vgrasp::control

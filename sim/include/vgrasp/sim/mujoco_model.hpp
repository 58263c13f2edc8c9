#pragma once
// A MuJoCo model and its state, loaded from an MJCF document in memory (MuJoCo 2.2's virtual
// file system): joints, sites and sensors by name, and the joint servo the simulated robot's
// drives run (PD on position targets with velocity feed-forward, each torque clamped to the
// actuator's range) at every physics step, as the robot's servo loop would.
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::sim {

class MujocoModel {
 public:
  /// Throws std::runtime_error with MuJoCo's message (and the document's line) when it does not compile.
  explicit MujocoModel(const std::string& mjcf);
  ~MujocoModel();
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;

  const mjModel* model() const { return m_; }
  mjData* data() { return d_; }
  const mjData* data() const { return d_; }

  /// Ids by name; each throws std::invalid_argument naming what was not found.
  int joint(const std::string& name) const;
  int site(const std::string& name) const;
  int body(const std::string& name) const;
  int actuator(const std::string& name) const;
  int sensor(const std::string& name) const;

  double qpos(int joint) const { return d_->qpos[m_->jnt_qposadr[joint]]; }
  double qvel(int joint) const { return d_->qvel[m_->jnt_dofadr[joint]]; }
  void set_qpos(int joint, double q) { d_->qpos[m_->jnt_qposadr[joint]] = q; }
  /// The free joint's pose (position, then w x y z).
  Pose free_pose(int joint) const;
  void set_free_pose(int joint, const Pose& X);
  Pose site_pose(int site) const;  ///< in the world, as of the last forward() or step()
  Pose body_pose(int body) const;
  /// A sensor's values (its dimension).
  std::vector<double> sensor_values(int sensor) const;
  /// A three-dimensional sensor's values (gyro, accelerometer, force, torque), not allocating.
  Vec3 sensor_vec3(int sensor) const;
  double total_mass_kg() const;
  double time() const { return d_->time; }

  /// Recomputes positions and sensors from qpos / qvel without advancing time.
  void forward() { mj_forward(m_, d_); }
  void step() { mj_step(m_, d_); }

 private:
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
};

/// The drives' joint servo: torque = kp (q* - q) + kd (qd* - qd), clamped to the actuator's
/// range; one entry per actuator.
struct JointServo {
  struct Axis {
    int actuator = -1, joint = -1;
    double kp = 0, kd = 0, target = 0, target_velocity = 0;
  };
  std::vector<Axis> axes;
  /// An axis per motor actuator of `model` (its joint), with gains for a settling time of
  /// about `settle_s` against the joint's own reflected inertia (armature) plus `load_kg_m2`.
  static JointServo for_model(const MujocoModel& model, double settle_s = 0.05, double load_kg_m2 = 0.5);
  Axis& axis(const MujocoModel& model, const std::string& joint);
  /// Writes the actuators' controls from the current state.
  void apply(MujocoModel& model) const;
};

}  // namespace vgrasp::sim

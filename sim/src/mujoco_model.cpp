// MuJoCo model wrapper and the joint servo (see mujoco_model.hpp).
#include "vgrasp/sim/mujoco_model.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace vgrasp::sim {

namespace {

int id_of(const mjModel* m, mjtObj type, const std::string& name, const char* what) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::invalid_argument(std::string("MuJoCo model: no ") + what + " named '" + name + "'");
  return id;
}

/// A pose from MuJoCo's position (3) and row-major rotation matrix (9).
Pose pose_of(const mjtNum* pos, const mjtNum* mat) {
  Pose X = Pose::Identity();
  X.translation() = Vec3(pos[0], pos[1], pos[2]);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = mat[3 * r + c];
  return X;
}

}  // namespace

MujocoModel::MujocoModel(const std::string& mjcf) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "vgrasp_model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(mjcf.size())) != 0)
    throw std::runtime_error("MuJoCo: cannot allocate the model in its virtual file system");
  const int index = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[index], mjcf.data(), mjcf.size());
  char error[1024] = {0};
  m_ = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!m_) throw std::runtime_error(std::string("MuJoCo: the generated MJCF does not compile: ") + error);
  d_ = mj_makeData(m_);
  mj_forward(m_, d_);
}

MujocoModel::~MujocoModel() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

int MujocoModel::joint(const std::string& name) const { return id_of(m_, mjOBJ_JOINT, name, "joint"); }
int MujocoModel::site(const std::string& name) const { return id_of(m_, mjOBJ_SITE, name, "site"); }
int MujocoModel::body(const std::string& name) const { return id_of(m_, mjOBJ_BODY, name, "body"); }
int MujocoModel::actuator(const std::string& name) const { return id_of(m_, mjOBJ_ACTUATOR, name, "actuator"); }
int MujocoModel::sensor(const std::string& name) const { return id_of(m_, mjOBJ_SENSOR, name, "sensor"); }

Pose MujocoModel::free_pose(int joint) const {
  const double* q = d_->qpos + m_->jnt_qposadr[joint];
  Pose X = Pose::Identity();
  X.translation() = Vec3(q[0], q[1], q[2]);
  X.linear() = Eigen::Quaterniond(q[3], q[4], q[5], q[6]).normalized().toRotationMatrix();
  return X;
}

void MujocoModel::set_free_pose(int joint, const Pose& X) {
  double* q = d_->qpos + m_->jnt_qposadr[joint];
  const Eigen::Quaterniond r(X.linear());
  q[0] = X.translation().x();
  q[1] = X.translation().y();
  q[2] = X.translation().z();
  q[3] = r.w();
  q[4] = r.x();
  q[5] = r.y();
  q[6] = r.z();
}

Pose MujocoModel::site_pose(int site) const { return pose_of(d_->site_xpos + 3 * site, d_->site_xmat + 9 * site); }

Pose MujocoModel::body_pose(int body) const { return pose_of(d_->xpos + 3 * body, d_->xmat + 9 * body); }

std::vector<double> MujocoModel::sensor_values(int sensor) const {
  const int a = m_->sensor_adr[sensor], n = m_->sensor_dim[sensor];
  return std::vector<double>(d_->sensordata + a, d_->sensordata + a + n);
}

Vec3 MujocoModel::sensor_vec3(int sensor) const {
  if (m_->sensor_dim[sensor] != 3) throw std::invalid_argument("MujocoModel::sensor_vec3: the sensor is not three-dimensional");
  const double* v = d_->sensordata + m_->sensor_adr[sensor];
  return Vec3(v[0], v[1], v[2]);
}

double MujocoModel::total_mass_kg() const {
  double m = 0;
  for (int b = 0; b < m_->nbody; ++b) m += m_->body_mass[b];
  return m;
}

JointServo JointServo::for_model(const MujocoModel& model, double settle_s, double load_kg_m2) {
  const mjModel* m = model.model();
  JointServo s;
  const double w = 4.0 / settle_s;  // natural frequency for a ~2 % settling time, critically damped
  for (int a = 0; a < m->nu; ++a) {
    if (m->actuator_trntype[a] != mjTRN_JOINT) continue;
    Axis x;
    x.actuator = a;
    x.joint = m->actuator_trnid[2 * a];
    const double inertia = m->dof_armature[m->jnt_dofadr[x.joint]] + load_kg_m2;
    x.kp = inertia * w * w;
    x.kd = 2.0 * inertia * w;
    x.target = model.qpos(x.joint);
    s.axes.push_back(x);
  }
  return s;
}

JointServo::Axis& JointServo::axis(const MujocoModel& model, const std::string& joint) {
  const int j = model.joint(joint);
  for (Axis& a : axes)
    if (a.joint == j) return a;
  throw std::invalid_argument("joint servo: no axis drives '" + joint + "'");
}

void JointServo::apply(MujocoModel& model) const {
  const mjModel* m = model.model();
  mjData* d = model.data();
  for (const Axis& a : axes) {
    const double u = a.kp * (a.target - model.qpos(a.joint)) + a.kd * (a.target_velocity - model.qvel(a.joint));
    d->ctrl[a.actuator] = std::clamp(u, m->actuator_ctrlrange[2 * a.actuator], m->actuator_ctrlrange[2 * a.actuator + 1]);
  }
}

}  // namespace vgrasp::sim

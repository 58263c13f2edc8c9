// Open-loop walking under physics (see physics_walk.hpp).
#include "vgrasp/sim/physics_walk.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/control/leg_ik.hpp"
#include "vgrasp/control/leg_odometry.hpp"
#include "vgrasp/sim/mjcf.hpp"
#include "vgrasp/sim/mujoco_model.hpp"

#include <opencv2/imgproc.hpp>

namespace vgrasp::sim {

control::SoleMeasurement sole_measurement(const MujocoModel& model, int force_sensor, int torque_sensor, const Pose& X_WF) {
  const auto f = model.sensor_values(force_sensor);
  const auto t = model.sensor_values(torque_sensor);
  control::SoleMeasurement s;
  s.fz_n = -f[2];
  if (s.fz_n > 1.0) s.cop_F = Vec2(t[1] / s.fz_n, -t[0] / s.fz_n);
  s.X_WF = X_WF;
  return s;
}

std::optional<Vec2> combined_cop(const std::array<control::SoleMeasurement, 2>& soles) {
  Vec2 cop = Vec2::Zero();
  double fz = 0;
  for (const auto& s : soles)
    if (s.fz_n > 10.0) {
      cop += s.fz_n * (s.X_WF * Vec3(s.cop_F.x(), s.cop_F.y(), 0.0)).head<2>();
      fz += s.fz_n;
    }
  if (fz <= 100.0) return std::nullopt;
  return Vec2(cop / fz);
}

double support_margin(const std::vector<Pose>& X_WF_soles, double length_m, double width_m, const Vec2& p_W) {
  if (X_WF_soles.empty()) return -std::numeric_limits<double>::infinity();
  std::vector<cv::Point2f> corners, hull;
  for (const Pose& X : X_WF_soles)
    for (const double sx : {-0.5, 0.5})
      for (const double sy : {-0.5, 0.5}) {
        const Vec3 c = X * Vec3(sx * length_m, sy * width_m, 0.0);
        corners.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
      }
  cv::convexHull(corners, hull);
  return cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(p_W.x()), static_cast<float>(p_W.y())), true);
}

LegPostures::LegPostures(const control::RobotDescription& robot, const std::string& mjcf, bool whole_body_com)
    : robot_(robot), whole_body_com_(whole_body_com), planner_(std::make_unique<MujocoModel>(mjcf)) {
  root_ = planner_->joint("root");
  pelvis_ = planner_->body("pelvis");
  const mjModel* m = planner_->model();
  own_qpos_.assign(static_cast<std::size_t>(m->nq), false);
  for (int i = 0; i < 7; ++i) own_qpos_[static_cast<std::size_t>(m->jnt_qposadr[root_] + i)] = true;
  for (const auto& j : robot.right_leg.joints) right_.push_back(planner_->joint(j.name));
  for (const auto& j : robot.left_leg.joints) left_.push_back(planner_->joint(j.name));
  for (const int j : right_) own_qpos_[static_cast<std::size_t>(m->jnt_qposadr[j])] = true;
  for (const int j : left_) own_qpos_[static_cast<std::size_t>(m->jnt_qposadr[j])] = true;
  // Other free bodies (the box) are not the robot's: left where the model put them.
  for (int j = 0; j < m->njnt; ++j)
    if (j != root_ && m->jnt_type[j] == mjJNT_FREE)
      for (int i = 0; i < 7; ++i) own_qpos_[static_cast<std::size_t>(m->jnt_qposadr[j] + i)] = true;
  q_right_ = Eigen::VectorXd(6);
  q_right_ << 0, 0, -0.3, 0.6, -0.3, 0;
  q_left_ = q_right_;
}

LegPostures::~LegPostures() = default;

const double* LegPostures::qpos() const { return planner_->data()->qpos; }

void LegPostures::sync(const MujocoModel& model) {
  if (model.model()->nq != planner_->model()->nq) throw std::invalid_argument("LegPostures::sync: another model");
  for (int i = 0; i < planner_->model()->nq; ++i)
    if (!own_qpos_[static_cast<std::size_t>(i)]) planner_->data()->qpos[i] = model.data()->qpos[i];
  for (int i = 0; i < 6; ++i) {
    q_right_[i] = model.qpos(right_[static_cast<std::size_t>(i)]);
    q_left_[i] = model.qpos(left_[static_cast<std::size_t>(i)]);
  }
  if (whole_body_com_) {
    // Where the whole body's CoM is against the pelvis now: the first guess of the next solve.
    const Pose X_WB = model.body_pose(pelvis_);
    const double* c = model.data()->subtree_com + 3 * pelvis_;
    offset_B_ = X_WB.linear().transpose() * (Vec3(c[0], c[1], c[2]) - X_WB.translation()) - robot_.p_BCoM;
  }
}

bool LegPostures::solve(const control::WalkingReference& w) {
  Pose X_WB = control::pelvis_pose_for(robot_, w);
  X_WB.translation() -= X_WB.linear() * offset_B_;
  Eigen::VectorXd qr = q_right_, ql = q_left_;
  // The whole body's CoM moves with the pelvis nearly one to one: a few fixed-point
  // iterations put it at the reference to a fraction of a millimetre.
  const int iterations = whole_body_com_ ? 4 : 1;
  for (int it = 0; it < iterations; ++it) {
    const Pose X_BW = X_WB.inverse();
    const auto rr = control::solve_leg_ik(robot_.right_leg, X_BW * w.X_WF_right, qr);
    const auto ll = control::solve_leg_ik(robot_.left_leg, X_BW * w.X_WF_left, ql);
    if (rr.status != control::IkStatus::kSolved || ll.status != control::IkStatus::kSolved) return false;
    qr = rr.q.head(6);
    ql = ll.q.head(6);
    planner_->set_free_pose(root_, X_WB);
    for (int i = 0; i < 6; ++i) {
      planner_->set_qpos(right_[static_cast<std::size_t>(i)], qr[i]);
      planner_->set_qpos(left_[static_cast<std::size_t>(i)], ql[i]);
    }
    if (!whole_body_com_) break;
    mj_kinematics(planner_->model(), planner_->data());
    mj_comPos(planner_->model(), planner_->data());
    const double* c = planner_->data()->subtree_com + 3 * pelvis_;
    X_WB.translation() += w.p_W_com - Vec3(c[0], c[1], c[2]);
  }
  if (whole_body_com_) offset_B_ = X_WB.linear().transpose() * (w.p_W_com - X_WB.translation()) - robot_.p_BCoM;
  X_WB_ = X_WB;
  q_right_ = qr;
  q_left_ = ql;
  return true;
}

std::vector<Vec2> multibody_zmp(MujocoModel& model, int root_body, const std::vector<std::vector<double>>& qpos, double dt) {
  const mjModel* m = model.model();
  mjData* d = model.data();
  const std::size_t n = qpos.size();
  std::vector<Vec2> out(n, Vec2::Zero());
  if (n < 3) return out;
  double mass = 0;
  for (int b = 0; b < m->nbody; ++b)
    if (b == root_body || m->body_rootid[b] == root_body) mass += m->body_mass[b];
  std::vector<Vec3> c(n), L(n);
  std::vector<double> qvel(static_cast<std::size_t>(m->nv));
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? k : k + 1;
    mj_differentiatePos(m, qvel.data(), dt * static_cast<double>(b - a), qpos[a].data(), qpos[b].data());
    std::copy(qpos[k].begin(), qpos[k].end(), d->qpos);
    std::copy(qvel.begin(), qvel.end(), d->qvel);
    mj_kinematics(m, d);
    mj_comPos(m, d);
    mj_comVel(m, d);
    mj_subtreeVel(m, d);
    c[k] = Vec3(d->subtree_com[3 * root_body], d->subtree_com[3 * root_body + 1], d->subtree_com[3 * root_body + 2]);
    L[k] = Vec3(d->subtree_angmom[3 * root_body], d->subtree_angmom[3 * root_body + 1], d->subtree_angmom[3 * root_body + 2]);
  }
  const double g = -m->opt.gravity[2];
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const Vec3 c_dd = (c[k + 1] - 2.0 * c[k] + c[k - 1]) / (dt * dt);
    const Vec3 L_d = (L[k + 1] - L[k - 1]) / (2.0 * dt);
    const Vec3 F = mass * (c_dd + Vec3(0, 0, g));  // the ground's force on the robot
    out[k] = Vec2(c[k].x() - (L_d.y() + c[k].z() * F.x()) / F.z(), c[k].y() + (L_d.x() - c[k].z() * F.y()) / F.z());
  }
  out[0] = out[1];
  out[n - 1] = out[n - 2];
  return out;
}

void hold_standing(MujocoModel& m, JointServo& servo, const control::RobotDescription& robot, const Pose& X_WB) {
  m.set_free_pose(m.joint("root"), X_WB * Pose(Eigen::Translation3d(0, 0, 0.002)));
  for (const control::DhChain* leg : {&robot.right_leg, &robot.left_leg}) {
    Pose X_BF = Pose::Identity();
    X_BF.translation() = Vec3(0.0, leg->X_B0.translation().y(), -X_WB.translation().z());
    Eigen::VectorXd seed = Eigen::VectorXd::Zero(6);
    seed << 0, 0, -0.3, 0.6, -0.3, 0;
    const auto r = control::solve_leg_ik(*leg, X_BF, seed);
    if (r.status != control::IkStatus::kSolved)
      throw std::runtime_error("hold_standing: no posture of " + leg->name + " for a pelvis " +
                               std::to_string(X_WB.translation().z()) + " m above the floor");
    for (int i = 0; i < 6; ++i) {
      m.set_qpos(m.joint(leg->joints[i].name), r.q[i]);
      servo.axis(m, leg->joints[i].name).target = r.q[i];
    }
  }
  m.forward();
}

PhysicsWalkResult walk_under_physics(const control::RobotDescription& robot, const PhysicsWalkOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  PhysicsWalkResult r;
  MjcfWorld world;
  world.pelvis_height_m = robot.com_height_m;
  MujocoModel m(make_mjcf(robot, world));
  std::unique_ptr<control::WalkingPatternGenerator> gen;
  if (o.generator == "fourier") gen = std::make_unique<control::FourierWalkingGenerator>();
  else gen = std::make_unique<control::PreviewWalkingGenerator>();
  const control::PathMap path =
      std::isfinite(o.turn_radius_m) ? control::PathMap::arc(o.turn_radius_m) : control::PathMap();
  control::WalkingParams walking = o.walking;
  if (o.whole_body_com) {
    // z_c is the whole body's CoM height standing with the pelvis where the kinematic robot
    // has it (as MujocoRobot walks).
    JointServo standing = JointServo::for_model(m, o.servo_settle_s);
    hold_standing(m, standing, robot, Pose(Eigen::Translation3d(0.0, 0.0, robot.com_height_m - robot.p_BCoM.z())));
    walking.com_height_m = m.data()->subtree_com[3 * m.body("pelvis") + 2] - 0.002;
  }
  gen->reset(control::make_footstep_plan(walking, o.swings, path));
  r.duration_s = gen->duration_s();

  control::WalkingReference ref;
  if (!gen->next(ref)) {
    r.reason = "empty plan";
    return r;
  }
  LegPostures legs(robot, make_mjcf(robot, world), o.whole_body_com);
  if (o.whole_body_com) legs.sync(m);  // standing: where the CoM is against the pelvis
  MujocoModel& planner = legs.model();
  const int planner_pelvis = legs.root_body();
  Pose X_WB_cmd = Pose::Identity();
  Eigen::VectorXd q_right, q_left;
  std::vector<std::vector<double>> planned_qpos;  // the commanded motion, one per tick
  auto posture_for = [&](const control::WalkingReference& w) {
    if (!legs.solve(w)) return false;
    X_WB_cmd = legs.X_WB();
    q_right = legs.q_right();
    q_left = legs.q_left();
    planned_qpos.emplace_back(legs.qpos(), legs.qpos() + planner.model()->nq);
    return true;
  };
  if (!posture_for(ref)) {
    r.reason = "leg IK failed at t = 0";
    return r;
  }
  const int root = m.joint("root");
  m.set_free_pose(root, X_WB_cmd * Pose(Eigen::Translation3d(0, 0, 0.002)));
  JointServo servo = JointServo::for_model(m, o.servo_settle_s);
  auto set_targets = [&](const Eigen::VectorXd& qr, const Eigen::VectorXd& ql, double dt) {
    for (int i = 0; i < 6; ++i) {
      auto& a = servo.axis(m, robot.right_leg.joints[i].name);
      auto& b = servo.axis(m, robot.left_leg.joints[i].name);
      a.target_velocity = dt > 0 ? (qr[i] - a.target) / dt : 0.0;
      b.target_velocity = dt > 0 ? (ql[i] - b.target) / dt : 0.0;
      a.target = qr[i];
      b.target = ql[i];
    }
  };
  for (int i = 0; i < 6; ++i) {
    m.set_qpos(m.joint(robot.right_leg.joints[i].name), q_right[i]);
    m.set_qpos(m.joint(robot.left_leg.joints[i].name), q_left[i]);
  }
  set_targets(q_right, q_left, 0.0);
  m.forward();
  const int steps_per_tick = std::max(1, static_cast<int>(std::lround(o.walking.dt_s / m.model()->opt.timestep)));
  const int pelvis = m.body("pelvis");
  // The robot's own estimate, from its encoders, sole forces and gyro.
  control::LegOdometry odometry(robot);
  auto encoders = [&](const control::DhChain& leg) {
    control::Vec6d q;
    for (int i = 0; i < 6; ++i) q[i] = m.qpos(m.joint(leg.joints[i].name));
    return q;
  };
  odometry.reset(m.body_pose(pelvis), encoders(robot.right_leg), encoders(robot.left_leg));
  control::AttitudeFilter attitude(o.attitude);
  attitude.reset(m.body_pose(pelvis).linear());
  control::FallDetector fall_detector(o.fall);
  double tilt_err2 = 0;
  long n_tilt = 0;
  const int accel = m.sensor("imu_accel");
  const int gyro = m.sensor("imu_gyro"), f_right = m.sensor("r_ankle_force"), f_left = m.sensor("l_ankle_force");
  const int t_right = m.sensor("r_ankle_torque"), t_left = m.sensor("l_ankle_torque");
  double sum2 = 0, sensor2 = 0;
  Vec2 mean = Vec2::Zero();
  long n = 0, n_sensor = 0;
  std::optional<control::BalanceStabiliser> stabiliser;
  if (o.balance)
    stabiliser.emplace(walking.com_height_m, walking.gravity_m_s2, robot.foot_length_m, robot.foot_width_m, *o.balance);
  Vec2 desired_zmp = ref.p_W_zmp_ref;
  const int floor_geom = mj_name2id(m.model(), mjOBJ_GEOM, "floor");
  const int sole_geom[2] = {mj_name2id(m.model(), mjOBJ_GEOM, "r_sole"), mj_name2id(m.model(), mjOBJ_GEOM, "l_sole")};
  const int sole_site[2] = {m.site("r_sole"), m.site("l_sole")};
  r.trace.reserve(static_cast<std::size_t>(r.duration_s / o.walking.dt_s) + 2);
  Pose X_WB_last_ref = X_WB_cmd;
  for (;;) {
    for (int k = 0; k < steps_per_tick; ++k) {
      const bool pushing = m.time() >= o.push_at_s && m.time() < o.push_at_s + o.push_duration_s;
      for (int i = 0; i < 3; ++i) m.data()->xfrc_applied[6 * pelvis + i] = pushing ? o.push_n[i] : 0.0;
      servo.apply(m);
      m.step();
      // The IMU at the physics' rate: a gyro sampled at the control tick aliases the
      // servos' vibration into a drift (2 degrees in a few seconds here).
      attitude.update(m.sensor_vec3(gyro), m.sensor_vec3(accel), m.model()->opt.timestep, ref.a_W_com);
    }
    {
      const auto w = m.sensor_values(gyro);
      if (o.odometry_from_phase)
        odometry.update(encoders(robot.right_leg), encoders(robot.left_leg), ref.phase, Vec3(w[0], w[1], w[2]),
                        o.walking.dt_s);
      else
        odometry.update(encoders(robot.right_leg), encoders(robot.left_leg), -m.sensor_values(f_right)[2],
                        -m.sensor_values(f_left)[2], Vec3(w[0], w[1], w[2]), o.walking.dt_s);
      if (!fall_detector.fallen() && fall_detector.update(m.time(), attitude.down_B(), Vec3(w[0], w[1], w[2]))) {
        r.fall_detected_at_s = m.time();
        r.fall_detection = fall_detector.reason();
      }
    }
    const Pose X = m.body_pose(pelvis);
    const double tilt = std::acos(std::clamp(X.linear()(2, 2), -1.0, 1.0));
    r.max_tilt_rad = std::max(r.max_tilt_rad, tilt);
    const double tilt_error = std::abs(attitude.tilt_rad() - tilt);
    tilt_err2 += tilt_error * tilt_error;
    ++n_tilt;
    r.tilt_error_max_rad = std::max(r.tilt_error_max_rad, tilt_error);
    if (X.translation().z() < 0.45 || tilt > 0.52) {
      r.fell = true;
      r.fell_at_s = m.time();
      r.reason = X.translation().z() < 0.45 ? "the pelvis dropped below 0.45 m" : "the pelvis tilted beyond 30 deg";
      break;
    }
    // The measured ZMP (both soles' sensors at the soles' true poses) against the reference.
    const std::optional<Vec2> zmp = combined_cop(
        {sole_measurement(m, f_right, t_right, m.site_pose(sole_site[0])), sole_measurement(m, f_left, t_left, m.site_pose(sole_site[1]))});
    // The same from the contact forces themselves (what the sensors should agree with).
    Vec3 cop_contacts = Vec3::Zero();
    double fz_contacts = 0;
    bool in_contact[2] = {false, false};
    for (int c = 0; c < m.data()->ncon; ++c) {
      const mjContact& con = m.data()->contact[c];
      if (con.geom1 != floor_geom && con.geom2 != floor_geom) continue;
      const int other = con.geom1 == floor_geom ? con.geom2 : con.geom1;
      for (int k = 0; k < 2; ++k) in_contact[k] = in_contact[k] || other == sole_geom[k];
      mjtNum f6[6];
      mj_contactForce(m.model(), m.data(), c, f6);
      // Contact frame: rows of con.frame; the normal first. World z of the force on the robot:
      const double fz = std::abs(f6[0] * con.frame[2] + f6[1] * con.frame[5] + f6[2] * con.frame[8]);
      cop_contacts += fz * Vec3(con.pos[0], con.pos[1], con.pos[2]);
      fz_contacts += fz;
    }
    {
      PhysicsWalkSample& sample = r.trace.emplace_back();
      sample.t_s = ref.t_s;
      sample.phase = ref.phase;
      sample.tilt_rad = tilt;
      sample.tilt_estimated_rad = attitude.tilt_rad();
      sample.zmp_ref = ref.p_W_zmp_ref;
      sample.zmp_desired = desired_zmp;
      sample.com_ref = ref.p_W_com;
      const double* c = m.data()->subtree_com + 3 * pelvis;
      sample.com_true = Vec3(c[0], c[1], c[2]);
      sample.fz_right_n = -m.sensor_values(f_right)[2];
      sample.fz_left_n = -m.sensor_values(f_left)[2];
      if (zmp) sample.zmp_measured = *zmp;
      if (fz_contacts > 100.0) {
        sample.zmp_contacts = (cop_contacts / fz_contacts).head<2>();
        std::vector<Pose> soles;
        for (int k = 0; k < 2; ++k)
          if (in_contact[k]) soles.push_back(m.site_pose(sole_site[k]));
        sample.support_margin_m = support_margin(soles, robot.foot_length_m, robot.foot_width_m, sample.zmp_contacts);
      }
    }
    if (zmp) {
      const Vec2 e = *zmp - ref.p_W_zmp_ref;
      if (fz_contacts > 100.0) {
        const Vec2 ec = *zmp - (cop_contacts / fz_contacts).head<2>();
        sensor2 += ec.squaredNorm();
        ++n_sensor;
      }
      sum2 += e.squaredNorm();
      mean += e;
      ++n;
    }
    if (!gen->next(ref)) break;
    control::WalkingReference commanded = ref;
    if (stabiliser) {
      control::BalanceInput in;
      in.zmp_ref = ref.p_W_zmp_ref;
      in.phase = ref.phase;
      in.pelvis_error_m = (odometry.X_WB().translation() - X_WB_cmd.translation()).head<2>();
      for (int k = 0; k < 2; ++k) {
        const control::DhChain& leg = k == 0 ? robot.right_leg : robot.left_leg;
        in.soles[static_cast<std::size_t>(k)] = sole_measurement(m, k == 0 ? f_right : f_left, k == 0 ? t_right : t_left,
                                                                 odometry.X_WB() * control::forward_kinematics(leg, encoders(leg)));
      }
      const control::BalanceOutput& out = stabiliser->update(in, o.walking.dt_s);
      commanded.X_WF_right = control::BalanceStabiliser::adjusted(ref.X_WF_right, out.foot_tilt_rad[0], out.foot_dz_m[0]);
      commanded.X_WF_left = control::BalanceStabiliser::adjusted(ref.X_WF_left, out.foot_tilt_rad[1], out.foot_dz_m[1]);
      desired_zmp = out.zmp_desired;
    } else {
      desired_zmp = ref.p_W_zmp_ref;
    }
    if (!posture_for(commanded)) {
      r.reason = "leg IK failed at t = " + std::to_string(ref.t_s);
      break;
    }
    X_WB_last_ref = X_WB_cmd;
    set_targets(q_right, q_left, o.walking.dt_s);
  }
  {
    const std::vector<Vec2> zmp = multibody_zmp(planner, planner_pelvis, planned_qpos, o.walking.dt_s);
    double sum = 0;
    const std::size_t n_planned = std::min(zmp.size(), r.trace.size());
    for (std::size_t k = 0; k < n_planned; ++k) {
      r.trace[k].zmp_planned = zmp[k];
      sum += (zmp[k] - r.trace[k].zmp_ref).squaredNorm();
    }
    r.planned_vs_reference_rms_m = n_planned ? std::sqrt(sum / static_cast<double>(n_planned)) : 0.0;
  }
  {
    long inside = 0, counted = 0;
    for (const auto& x : r.trace)
      if (x.fz_right_n + x.fz_left_n > 100.0 && std::isfinite(x.support_margin_m)) {
        ++counted;
        inside += x.support_margin_m >= 0.015;
      }
    r.margin_15mm_share = counted ? static_cast<double>(inside) / static_cast<double>(counted) : 0.0;
  }
  r.simulated_s = m.time();
  r.tilt_error_rms_rad = n_tilt ? std::sqrt(tilt_err2 / static_cast<double>(n_tilt)) : 0.0;
  r.zmp_rms_m = n ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
  r.sensor_vs_contacts_rms_m = n_sensor ? std::sqrt(sensor2 / static_cast<double>(n_sensor)) : 0.0;
  if (n) r.zmp_mean_error_m = mean / static_cast<double>(n);
  const Pose X_end = m.body_pose(pelvis);
  if (!r.fell) r.final_position_error_m = (X_end.translation() - X_WB_last_ref.translation()).head<2>().norm();
  r.final_yaw_rad = std::atan2(X_end.linear()(1, 0), X_end.linear()(0, 0));
  const Pose& X_est = odometry.X_WB();
  r.odometry_position_error_m = (X_est.translation() - X_end.translation()).head<2>().norm();
  const double yaw_est = std::atan2(X_est.linear()(1, 0), X_est.linear()(0, 0));
  r.odometry_yaw_error_rad = std::abs(std::atan2(std::sin(yaw_est - r.final_yaw_rad), std::cos(yaw_est - r.final_yaw_rad)));
  r.odometry_support_changes = odometry.support_changes();
  r.planned_yaw_rad = std::atan2(X_WB_last_ref.linear()(1, 0), X_WB_last_ref.linear()(0, 0));
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

}  // namespace vgrasp::sim

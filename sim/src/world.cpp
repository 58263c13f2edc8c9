#include "vgrasp/sim/world.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vgrasp/control/kinematics.hpp"

namespace vgrasp::sim {

namespace {

std::string num(double v, int precision = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

void require(bool ok, const std::string& field, const std::string& expected, double got) {
  if (!ok) throw std::invalid_argument("world config: " + field + ": expected " + expected + ", got " + num(got, 6));
}

// Table top slab and footprint in O (see world.hpp).
constexpr double kTableXMin = World::kTableXMin, kTableXMax = World::kTableXMax, kTableZMin = World::kTableZMin,
                 kTableZMax = World::kTableZMax, kTableTopThickness = World::kTableTopThickness;

}  // namespace

const char* to_string(OutcomeKind k) {
  switch (k) {
    case OutcomeKind::kGrasped: return "grasped";
    case OutcomeKind::kNeverReached: return "never_reached";
    case OutcomeKind::kCollision: return "collision";
    case OutcomeKind::kDropped: return "dropped";
    case OutcomeKind::kUnreachable: return "unreachable";
    case OutcomeKind::kLostTarget: return "lost_target";
    case OutcomeKind::kTimeout: return "timeout";
    case OutcomeKind::kFell: return "fell";
    case OutcomeKind::kFailed: return "failed";
  }
  return "?";
}

void WorldConfig::validate() const {
  require(std::isfinite(placement.distance_m) && placement.distance_m >= 0.2 && placement.distance_m <= 6.0,
          "placement.distance_m", "0.2..6", placement.distance_m);
  require(std::abs(placement.bearing_rad) <= M_PI, "placement.bearing_rad", "|b| <= pi", placement.bearing_rad);
  require(std::abs(placement.yaw_rad) <= M_PI / 2, "placement.yaw_rad", "|yaw| <= pi/2", placement.yaw_rad);
  require(box_width_m > 0.01 && box_width_m < 0.5, "box_width_m", "0.01..0.5", box_width_m);
  require(box_height_m > 0.01 && box_height_m < 0.5, "box_height_m", "0.01..0.5", box_height_m);
  require(box_depth_m > 0.01 && box_depth_m < 0.5, "box_depth_m", "0.01..0.5", box_depth_m);
  require(marker_side_m > 0.005 && marker_side_m <= std::min(box_width_m, box_height_m), "marker_side_m",
          "0.005..min(box width, height)", marker_side_m);
  require(table_height_m > 0.2 && table_height_m < 1.5, "table_height_m", "0.2..1.5", table_height_m);
  require(pelvis_height_m > 0.2 && pelvis_height_m < 2.0, "pelvis_height_m", "0.2..2", pelvis_height_m);
  require(step_period_s > 0.05 && step_period_s < 5, "step_period_s", "0.05..5", step_period_s);
  require(double_support_s >= 0 && double_support_s < 5, "double_support_s", "0..5", double_support_s);
  require(head_oscillation_rad >= 0 && head_oscillation_rad < 0.5, "head_oscillation_rad", "0..0.5",
          head_oscillation_rad);
  require(head_oscillation_hz > 0 && head_oscillation_hz < 50, "head_oscillation_hz", "0..50", head_oscillation_hz);
  require(camera_fps > 0 && camera_fps <= 240, "camera_fps", "0..240", camera_fps);
  require(noise_sigma >= 0 && noise_sigma < 50, "noise_sigma", "0..50", noise_sigma);
  require(blur_sigma_px >= 0 && blur_sigma_px < 10, "blur_sigma_px", "0..10", blur_sigma_px);
  require(exposure_gain > 0.05 && exposure_gain < 5, "exposure_gain", "0.05..5", exposure_gain);
  require(exposure_drift >= 0 && exposure_drift < 0.9, "exposure_drift", "0..0.9", exposure_drift);
  require(supersample >= 1 && supersample <= 16, "supersample", "1..16", supersample);
  require(grasp_tol_m > 0 && grasp_tol_m < 0.2, "grasp_tol_m", "0..0.2", grasp_tol_m);
  require(lift_min_m > 0 && lift_min_m < 0.5, "lift_min_m", "0..0.5", lift_min_m);
  require(finger_length_m > 0 && finger_length_m < 0.2, "finger_length_m", "0..0.2", finger_length_m);
  require(time_limit_s > 0, "time_limit_s", "> 0", time_limit_s);
  if (physics != "kinematic" && physics != "mujoco")
    throw std::invalid_argument("world config: physics: expected kinematic or mujoco, got '" + physics + "'");
  const std::string cam = camera.validate();
  if (!cam.empty()) throw std::invalid_argument("world config: camera: " + cam);
}

MjcfWorld World::mjcf_world(const WorldConfig& c) {
  MjcfWorld w;
  const Pose X_WO = marker_in_world(c);
  // The table top's centre; its frame x along x_O, y along -z_O, z up (y_O).
  Pose X_OT = Pose::Identity();
  X_OT.linear().col(0) = Vec3::UnitX();
  X_OT.linear().col(1) = -Vec3::UnitZ();
  X_OT.linear().col(2) = Vec3::UnitY();
  X_OT.translation() = Vec3(0.5 * (kTableXMin + kTableXMax), -0.5 * c.box_height_m, 0.5 * (kTableZMin + kTableZMax));
  w.table_height_m = c.table_height_m;
  w.X_W_table_top = X_WO * X_OT;
  w.table_size_m = Vec3(kTableXMax - kTableXMin, kTableZMax - kTableZMin, kTableTopThickness);
  w.X_W_box = X_WO * Pose(Eigen::Translation3d(0.0, 0.0, -0.5 * c.box_depth_m));
  w.box_size_m = Vec3(c.box_width_m, c.box_height_m, c.box_depth_m);
  w.pelvis_height_m = c.pelvis_height_m;
  return w;
}

Pose World::marker_in_world(const WorldConfig& c) {
  const double b = c.placement.bearing_rad, d = c.placement.distance_m;
  const double phi = b + M_PI + c.placement.yaw_rad;  // direction the marked face looks at
  const Vec3 z_O(std::cos(phi), std::sin(phi), 0.0), y_O(0, 0, 1);
  const Vec3 x_O = y_O.cross(z_O);
  Pose X = Pose::Identity();
  X.linear().col(0) = x_O;
  X.linear().col(1) = y_O;
  X.linear().col(2) = z_O;
  const Vec3 p_WK(d * std::cos(b), d * std::sin(b), c.table_height_m + 0.5 * c.box_height_m);
  X.translation() = p_WK + 0.5 * c.box_depth_m * z_O;
  return X;
}

World::World(control::RobotDescription description, WorldConfig config)
    : description_(std::move(description)),
      config_((config.validate(), std::move(config))),
      robot_(description_,
             [this] {
               control::KinematicRobotOptions o;
               o.step_duration_s = 2.0 * config_.step_period_s;
               o.step_pause_s = config_.double_support_s;
               o.lipm_gait = config_.lipm_gait;
               o.walking.com_height_m = description_.com_height_m;
               o.walking.gravity_m_s2 = description_.gravity_m_s2;
               o.walking.step_period_s = config_.step_period_s;
               o.walking.double_support_s = config_.double_support_s;
               o.walking.start_time_s = 0.5;
               o.walking.stop_time_s = 0.5;
               o.walking.standing_before_s = 1.0;  // the transient's anticipation (trimmed where at rest)
               o.walking.standing_after_s = 1.0;
               o.contact_opening_m = [this](const control::RobotState& rs) { return contact_opening(rs); };
               return o;
             }(),
             Pose(Eigen::Translation3d(0.0, 0.0, config_.pelvis_height_m))),
      rng_(config_.seed) {
  X_WO0_ = marker_in_world(config_);
  X_WK0_ = X_WO0_ * Pose(Eigen::Translation3d(0.0, 0.0, -0.5 * config_.box_depth_m));
  scene_.marker_side_m = config_.marker_side_m;
  scene_.box_size_m = Vec3(config_.box_width_m, config_.box_height_m, config_.box_depth_m);
  scene_.table_height_m = config_.table_height_m;
  scene_.clutter = config_.clutter;
  scene_.red_clutter = config_.red_clutter;
  scene_.clutter_seed = config_.seed * 7919 + 7;
  render_.noise_sigma = config_.noise_sigma;
  render_.blur_sigma_px = config_.blur_sigma_px;
  render_.supersample = config_.supersample;
  render_.fast_noise = true;
  exposure_phase_ = std::uniform_real_distribution<double>(0.0, 2 * M_PI)(rng_);
  if (config_.physics == "mujoco") {
    MujocoRobotOptions o;
    o.walking.com_height_m = description_.com_height_m;
    o.walking.gravity_m_s2 = description_.gravity_m_s2;
    o.walking.step_period_s = config_.step_period_s;
    o.walking.double_support_s = config_.double_support_s;
    o.walking.start_time_s = o.walking.stop_time_s = 0.5;
    o.walking.standing_before_s = o.walking.standing_after_s = 0.5;
    o.step_pause_s = config_.double_support_s;
    o.world = mjcf_world(config_);
    physics_ = std::make_unique<MujocoRobot>(description_, o);
  }
}

Pose World::X_WK() const {
  if (physics_) return physics_->true_X_WK();
  return attached_ ? X_WG() * X_GK_ : X_WK0_;
}

Pose World::X_WO() const { return X_WK() * Pose(Eigen::Translation3d(0.0, 0.0, 0.5 * config_.box_depth_m)); }

Pose World::X_WG() const {
  if (physics_) return physics_->true_X_WG();
  const auto rs = robot_.read();
  return rs.X_WB * control::forward_kinematics(description_.right_arm, rs.q_arm);
}

Pose World::X_WC() const {
  if (physics_) return physics_->true_X_WC();
  const auto rs = robot_.read();
  Pose X_B_osc = Pose::Identity();
  if (config_.head_oscillation_rad > 0 && robot_.step_progress() >= 0) {
    const double w = 2 * M_PI * config_.head_oscillation_hz * rs.t_s;
    X_B_osc.linear() = (Eigen::AngleAxisd(config_.head_oscillation_rad * std::sin(w), Vec3::UnitX()) *
                        Eigen::AngleAxisd(0.5 * config_.head_oscillation_rad * std::sin(w + 1.0), Vec3::UnitY()))
                           .toRotationMatrix();
  }
  return rs.X_WB * X_B_osc * control::camera_in_pelvis(description_, rs.q_neck[0], rs.q_neck[1]);
}

bool World::point_in_box(const Pose& X_KW, const Vec3& p_W, double inflate_m) const {
  const Vec3 p = X_KW * p_W;  // box centre frame, axes of O
  return std::abs(p.x()) < 0.5 * config_.box_width_m + inflate_m &&
         std::abs(p.y()) < 0.5 * config_.box_height_m + inflate_m && std::abs(p.z()) < 0.5 * config_.box_depth_m + inflate_m;
}

double World::contact_opening(const control::RobotState& rs) {
  // The fingers stop on the box when it is between them: the gripper point inside the box
  // (within the tolerance along the closing axis) and the closing axis across the width.
  const Pose X_WG_now = rs.X_WB * control::forward_kinematics(description_.right_arm, rs.q_arm);
  const Pose X_KG = X_WK().inverse() * X_WG_now;
  const Vec3 p = X_KG.translation();
  const double across = std::abs(X_KG.linear().col(1).x());  // |y_G . x_O|
  const bool between = across >= std::cos(25.0 * M_PI / 180.0) && std::abs(p.x()) < config_.grasp_tol_m &&
                       std::abs(p.y()) < 0.5 * config_.box_height_m && std::abs(p.z()) < 0.5 * config_.box_depth_m + 0.01;
  // Only fingers that are open around the box stop on it (closed ones pushed into it collide).
  if (!between || rs.gripper_opening_m < config_.box_width_m - 1e-4) return 0.0;
  return config_.box_width_m / std::max(across, 0.9);
}

std::optional<std::string> World::arm_collision(const control::RobotState& rs, bool gripper) const {
  control::ChainFrames f;
  control::chain_frames(description_.right_arm, rs.q_arm, f);
  std::vector<Vec3> pts;
  pts.reserve(static_cast<std::size_t>(f.n) + 2);
  for (int i = 0; i <= f.n; ++i) pts.push_back(rs.X_WB * f.X_Bi[i].translation());
  const Vec3 p_W_tool = rs.X_WB * f.X_BT.translation();
  const Pose X_OW = X_WO0_.inverse();
  const Pose X_KW = X_WK().inverse();
  const double r = config_.arm_radius_m;
  // Links from the shoulder to the wrist: neither the table top nor the box.
  for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
    const Vec3 a = pts[k], b = pts[k + 1];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
    for (int s = 0; s <= n; ++s) {
      const Vec3 p_W = a + (b - a) * (static_cast<double>(s) / n);
      const Vec3 p_O = X_OW * p_W;
      const double y_top = -0.5 * config_.box_height_m;
      if (p_O.x() > kTableXMin - r && p_O.x() < kTableXMax + r && p_O.z() > kTableZMin - r && p_O.z() < kTableZMax + r &&
          p_O.y() < y_top + r && p_O.y() > y_top - kTableTopThickness - r)
        return "arm link " + std::to_string(k + 1) + " hit the table";
      // The fingers (the last finger_length_m before the gripper point) may surround the box.
      if ((p_W - p_W_tool).norm() >= config_.finger_length_m && point_in_box(X_KW, p_W, r * 0.5))
      {
        const Vec3 p_K = X_KW * p_W;
        return "arm link " + std::to_string(k + 1) + " hit the box (at " + num(p_K.x() * 100, 1) + ", " +
               num(p_K.y() * 100, 1) + ", " + num(p_K.z() * 100, 1) + " cm in the box frame, " +
               num((p_W - p_W_tool).norm() * 100, 1) + " cm from the gripper point)";
      }
    }
  }
  if (!gripper) return std::nullopt;
  // The gripper: its point may be inside the box only with the fingers open around it.
  if (!attached_ && point_in_box(X_KW, p_W_tool, -0.005)) {
    const Pose X_KG = X_KW * (rs.X_WB * f.X_BT);
    const double across = std::abs(X_KG.linear().col(1).x());
    if (across < std::cos(25.0 * M_PI / 180.0) || rs.gripper_opening_m + 1e-4 < config_.box_width_m / std::max(across, 0.9))
      return "the gripper hit the box (fingers not around it)";
  }
  const Vec3 p_O_tool = X_OW * p_W_tool;
  const double y_top = -0.5 * config_.box_height_m;
  if (p_O_tool.x() > kTableXMin && p_O_tool.x() < kTableXMax && p_O_tool.z() > kTableZMin && p_O_tool.z() < kTableZMax &&
      p_O_tool.y() < y_top + 0.005 && p_O_tool.y() > y_top - kTableTopThickness)
    return "the gripper hit the table";
  return std::nullopt;
}

void World::event(const std::string& kind, const std::string& detail) { events_.push_back({time(), kind, detail}); }

std::vector<WorldEvent> World::take_events() {
  std::vector<WorldEvent> out;
  out.swap(events_);
  return out;
}

void World::decide(OutcomeKind kind, const std::string& detail) {
  if (outcome_) return;
  Outcome o;
  o.kind = kind;
  o.detail = detail;
  o.t_s = time();
  o.steps = robot().read().steps_done;
  o.grasp_error_m = close_error_m_;
  const Vec3 d = X_WK0_.translation() - (physics_ ? physics_->true_X_WB() : robot_.read().X_WB).translation();
  o.final_distance_m = std::hypot(d.x(), d.y());
  if (physics_) {
    const auto [e, yaw] = odometry_error();
    o.odometry_error_m = e.norm();
    o.odometry_yaw_error_rad = std::abs(yaw);
    o.odometry_drift_per_step_m = odometry_drift_max_m_;
    o.odometry_yaw_drift_per_step_rad = odometry_yaw_drift_max_rad_;
  }
  outcome_ = o;
  event("outcome", std::string(to_string(kind)) + ": " + detail);
}

void World::step(double dt) {
  if (!(dt > 0 && dt <= 0.1)) throw std::invalid_argument("World::step: dt must be in (0, 0.1], got " + num(dt, 6));
  if (physics_) {
    physics_->step(dt);
    judge_physics();
    return;
  }
  robot_.step(dt);
  judge(dt);
}

void World::judge_physics_done() {
  const double held_s = held_since_s_ >= 0 ? time() - held_since_s_ : 0.0;
  if (held_since_s_ < 0) return decide(OutcomeKind::kDropped, "the box slipped out of the hand after DONE");
  if (held_s < 2.0) return;
  if (box_lift_m() >= config_.lift_min_m)
    decide(OutcomeKind::kGrasped, "box held " + num(held_s, 1) + " s by friction, lifted " + num(box_lift_m() * 100, 1) + " cm");
  else
    decide(OutcomeKind::kNeverReached, "the box is held but lifted only " + num(box_lift_m() * 100, 1) + " cm");
}

std::pair<Vec2, double> World::odometry_error() const {
  const Pose X_est = physics_->read().X_WB, X_true = physics_->true_X_WB();
  const Vec2 e = (X_est.translation() - X_true.translation()).head<2>();
  const double yaw_est = std::atan2(X_est.linear()(1, 0), X_est.linear()(0, 0));
  const double yaw_true = std::atan2(X_true.linear()(1, 0), X_true.linear()(0, 0));
  return {e, std::remainder(yaw_est - yaw_true, 2 * M_PI)};
}

void World::judge_physics() {
  const auto rs = physics_->read();
  if (rs.steps_done != last_steps_done_) {
    // The odometry's error against the truth, and how much this step added to it.
    const auto [e, yaw] = odometry_error();
    const double drift = (e - odometry_error_at_step_).norm(), yaw_drift = std::abs(yaw - odometry_yaw_error_at_step_);
    odometry_drift_max_m_ = std::max(odometry_drift_max_m_, drift);
    odometry_yaw_drift_max_rad_ = std::max(odometry_yaw_drift_max_rad_, yaw_drift);
    odometry_error_at_step_ = e;
    odometry_yaw_error_at_step_ = yaw;
    event("step_done", "step " + std::to_string(rs.steps_done) + " pelvis (its odometry) at " +
                           num(rs.X_WB.translation().x()) + ", " + num(rs.X_WB.translation().y()) + " m; odometry " +
                           num(e.norm() * 1000, 1) + " mm and " + num(yaw * 180 / M_PI, 2) + " deg off the truth (this step " +
                           num(drift * 1000, 1) + " mm, " + num(yaw_drift * 180 / M_PI, 2) + " deg)");
  }
  last_steps_done_ = rs.steps_done;
  const Pose X_WK_now = X_WK();
  scene_.X_OE = X_WO().inverse() * X_WO0_;
  const double lift = box_lift_m();
  const double to_gripper = (X_WK_now.translation() - X_WG().translation()).norm();
  const bool held = lift >= 0.01 && to_gripper < 0.03;
  if (held && held_since_s_ < 0) {
    held_since_s_ = rs.t_s;
    was_attached_ = true;
    close_error_m_ = to_gripper;
    event("held", "the box is off the table between the fingers, its centre " + num(to_gripper * 1000, 1) +
                      " mm from the gripper point");
  } else if (!held && held_since_s_ >= 0) {
    held_since_s_ = -1.0;
    event("released", "the box is " + num(lift * 100, 1) + " cm above the table, " + num(to_gripper * 100, 1) +
                          " cm from the gripper point");
    if (!outcome_ && (lift < 0.005 || to_gripper > 0.05)) decide(OutcomeKind::kDropped, "the box slipped out of the hand");
  }
  attached_ = held;
  if (outcome_) return;
  if (done_reported_) judge_physics_done();
  if (outcome_) return;
  if (physics_->fallen()) return decide(OutcomeKind::kFell, "the robot fell (pelvis tilted or below 0.45 m)");
  // The arm's links (MuJoCo does not collide them) judged as the kinematic world judges them,
  // on the true pelvis and the encoders; the fingers and the box are physics.
  control::RobotState truth = rs;
  truth.X_WB = physics_->true_X_WB();
  if (const auto hit = arm_collision(truth, /*gripper=*/false)) return decide(OutcomeKind::kCollision, *hit);
  judge_body_and_time(truth.X_WB.translation(), rs.t_s);
}

void World::judge(double /*dt*/) {
  const auto rs = robot_.read();
  // Walking bookkeeping for the log.
  const bool stepping = robot_.step_progress() >= 0;
  if (stepping && !was_stepping_)
    event("step_started", "step " + std::to_string(rs.steps_done + 1) + " length " + num(robot_.current_step().length_m) +
                              " m r_c " + num(robot_.current_step().turn_radius_m) + " m");
  if (rs.steps_done != last_steps_done_)
    event("step_done", "step " + std::to_string(rs.steps_done) + " pelvis at " + num(rs.X_WB.translation().x()) + ", " +
                           num(rs.X_WB.translation().y()) + " m");
  was_stepping_ = stepping;
  last_steps_done_ = rs.steps_done;

  // Grasp: attach when the fingers close on the box; release when they open again.
  const double contact = contact_opening(rs);
  if (!attached_ && contact > 0 && rs.gripper_opening_m <= contact + 1e-4) {
    attached_ = true;
    was_attached_ = true;
    X_GK_ = X_WG().inverse() * X_WK0_;
    close_error_m_ = X_GK_.translation().norm();
    event("attached", "fingers closed on the box, gripper point " + num(close_error_m_ * 1000, 1) + " mm from the box centre");
  } else if (attached_ && rs.gripper_opening_m > config_.box_width_m + 0.005) {
    attached_ = false;
    event("released", "the gripper opened to " + num(rs.gripper_opening_m * 1000, 1) + " mm");
    if (!outcome_) decide(OutcomeKind::kDropped, "the box was released after being grasped");
  }
  if (attached_) scene_.X_OE = X_WO().inverse() * X_WO0_;

  if (outcome_) return;
  if (const auto hit = arm_collision(rs)) return decide(OutcomeKind::kCollision, *hit);
  judge_body_and_time(rs.X_WB.translation(), rs.t_s);
}

void World::judge_body_and_time(const Vec3& p_W_pelvis, double t_s) {
  const Vec3 p_O = X_WO0_.inverse() * p_W_pelvis;
  const double r = config_.body_radius_m;
  if (p_O.x() > kTableXMin - r && p_O.x() < kTableXMax + r && p_O.z() > kTableZMin - r && p_O.z() < kTableZMax + r)
    return decide(OutcomeKind::kCollision, "the body walked into the table (pelvis " + num(p_O.z() * 100, 1) +
                                               " cm from its front edge)");
  if (t_s >= config_.time_limit_s)
    return decide(OutcomeKind::kTimeout, "no outcome within " + num(config_.time_limit_s, 0) + " s (behaviour in " +
                                             (behaviour_state_.empty() ? std::string("?") : behaviour_state_) + ")");
}

void World::report_behaviour(const std::string& state, const std::string& reason, bool final) {
  if (state != behaviour_state_) event("behaviour", state + (reason.empty() ? "" : ": " + reason));
  behaviour_state_ = state;
  if (!final || outcome_) return;
  if (state == "DONE" && physics_) {
    // Held now: the verdict waits until it has been held 2 s (judge_physics), or lost.
    if (held_since_s_ >= 0) {
      done_reported_ = true;
      judge_physics_done();
    } else if (was_attached_)
      decide(OutcomeKind::kDropped, "the box was held and then lost");
    else
      decide(OutcomeKind::kNeverReached, "the control client reported DONE but the box is not in the hand (gripper " +
                                             num((X_WG().translation() - X_WK().translation()).norm() * 100, 1) +
                                             " cm from the box centre)");
  } else if (state == "DONE") {
    if (attached_ && box_lift_m() >= config_.lift_min_m)
      decide(OutcomeKind::kGrasped, "box held " + num(close_error_m_ * 1000, 1) + " mm from its centre, lifted " +
                                        num(box_lift_m() * 100, 1) + " cm");
    else if (attached_)
      decide(OutcomeKind::kNeverReached, "the box is held but lifted only " + num(box_lift_m() * 100, 1) + " cm");
    else if (was_attached_)
      decide(OutcomeKind::kDropped, "the box was grasped and then lost");
    else
      decide(OutcomeKind::kNeverReached, "the control client reported DONE but the gripper never closed on the box "
                                         "(gripper " + num((X_WG().translation() - X_WK0_.translation()).norm() * 100, 1) +
                                             " cm from the box centre)");
  } else if (state == "UNREACHABLE") {
    decide(OutcomeKind::kUnreachable, reason);
  } else if (state == "LOST") {
    decide(OutcomeKind::kLostTarget, reason);
  } else {
    decide(OutcomeKind::kFailed, state + ": " + reason);
  }
}

void World::skip_camera_frame() {
  ++frame_sequence_;
  next_frame_t_ += 1.0 / config_.camera_fps;
  if (next_frame_t_ <= time()) next_frame_t_ = time() + 1.0 / config_.camera_fps;  // fell behind: from now on
}

CameraImage World::render_camera() {
  CameraImage img;
  img.t_s = time();
  skip_camera_frame();
  img.sequence = frame_sequence_;
  img.X_CO = X_WC().inverse() * X_WO();
  scene_.X_CO = img.X_CO;
  render_.seed = config_.seed * 1000003ULL + img.sequence;
  render_.exposure_gain =
      config_.exposure_gain * (1.0 + config_.exposure_drift * std::sin(2 * M_PI * img.t_s / 7.0 + exposure_phase_));
  auto r = vision::render_marker_scene(config_.camera, scene_, render_, workspace_);
  img.bgr = std::move(r.image);
  img.marker_in_view = r.corners_in_image;
  return img;
}

}  // namespace vgrasp::sim

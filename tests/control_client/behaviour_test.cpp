// The reach-and-grasp behaviour in closed loop with the KinematicRobot and a fake vision
// server that renders X_CO from the known object pose and the robot's camera pose
// (X_WC = X_WB X_BC(q_neck)), with a field of view, a range limit, 30 Hz and optional noise.
#include "vgrasp/control_client/behaviour.hpp"

#include <cmath>
#include <functional>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/control_client/plot_data.hpp"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

namespace vgrasp::control_client {
namespace {

using control::deg2rad;

constexpr double kPelvisHeight = 0.67;

/// Marker pose in W for a box whose marked face (normal z_O) faces `facing_yaw` + pi
/// (towards the robot at the origin when facing_yaw = bearing), centre at p_W_box.
Pose marker_in_world(const Vec3& p_W_box, double facing_yaw, const control::BoxDimensions& box) {
  const Vec3 z_O(-std::cos(facing_yaw), -std::sin(facing_yaw), 0.0);  // out of the face, towards the robot
  const Vec3 y_O(0, 0, 1);
  const Vec3 x_O = y_O.cross(z_O);
  Pose X = Pose::Identity();
  X.linear().col(0) = x_O;
  X.linear().col(1) = y_O;
  X.linear().col(2) = z_O;
  X.translation() = p_W_box + 0.5 * box.depth_m * z_O;
  return X;
}

struct FakeVision {
  Pose X_WO;
  double noise_m = 0.0, noise_rad = 0.0;
  double max_range_m = 2.0;
  bool blind = false;
  /// The square seen is 1 / scale of the marker's size: its pose estimate at the marker's
  /// size lies scale times as far along the ray (a smaller red square taken for the marker).
  double scale = 1.0;
  std::mt19937 rng{42};
  std::uint64_t seq = 0;
  /// The observation the camera would report now, if it sees the marker.
  std::optional<Observation> observe(const control::RobotDescription& d, const RobotState& rs) {
    if (blind) return std::nullopt;
    const Pose X_WC = rs.X_WB * control::camera_in_pelvis(d, rs.q_neck[0], rs.q_neck[1]);
    Pose X_CO = X_WC.inverse() * X_WO;
    const Vec3 p = X_CO.translation();
    if (p.z() < 0.1 || p.norm() > max_range_m) return std::nullopt;
    if (std::abs(p.x() / p.z()) > std::tan(deg2rad(30)) || std::abs(p.y() / p.z()) > std::tan(deg2rad(23))) return std::nullopt;
    if (X_CO.linear().col(2).dot(-p) <= 0) return std::nullopt;  // seen from behind
    if (noise_m > 0) {
      std::normal_distribution<double> n(0.0, 1.0);
      X_CO.translation() += noise_m * Vec3(n(rng), n(rng), n(rng));
      X_CO.linear() = X_CO.linear() * rotation_exp(noise_rad * Vec3(n(rng), n(rng), n(rng)));
    }
    X_CO.translation() *= scale;
    return Observation{rs.t_s, X_CO, ++seq};
  }
};

struct Sim {
  control::RobotDescription desc = control::suralp_description();
  ClientConfig cfg;
  std::unique_ptr<KinematicRobot> robot;
  FakeVision vision;
  std::ostringstream log_text;
  RunLog run_log{&log_text};
  std::unique_ptr<Behaviour> behaviour;
  Vec3 p_W_box = Vec3::Zero();
  bool attached = false;
  bool lipm_gait = false;  ///< the kinematic robot walks the LIPM's references and reports them

  void start(const Vec3& box_centre_W, double facing_yaw, const Pose& X_WB0 = Pose(Eigen::Translation3d(0, 0, kPelvisHeight))) {
    p_W_box = box_centre_W;
    KinematicRobotOptions o;
    o.lipm_gait = lipm_gait;
    o.contact_opening_m = [this](const RobotState& rs) {
      // Fingers stop on the box when the gripper point is within 2 cm of the box centre;
      // once they touch it the box stays in the hand (it is lifted with it).
      const Vec3 p_W_G = rs.X_WB * control::forward_kinematics(desc.right_arm, rs.q_arm).translation();
      if ((p_W_G - p_W_box).norm() < 0.02 && rs.gripper_opening_m <= cfg.box.width_m + 1e-4) attached = true;
      return attached || (p_W_G - p_W_box).norm() < 0.02 ? cfg.box.width_m : 0.0;
    };
    robot = std::make_unique<KinematicRobot>(desc, o, X_WB0);
    vision.X_WO = marker_in_world(box_centre_W, facing_yaw, cfg.box);
    behaviour = std::make_unique<Behaviour>(desc, cfg, *robot, &run_log);
  }
  /// Runs until the behaviour ends or `max_s`; `each` runs every tick before the behaviour.
  void run(double max_s, const std::function<void(double)>& each = {}) {
    const double dt = 1.0 / cfg.behaviour.tick_hz;
    double next_frame = 0.0;
    while (!behaviour->finished() && robot->read().t_s < max_s) {
      robot->step(dt);
      const RobotState rs = robot->read();
      if (each) each(rs.t_s);
      if (rs.t_s >= next_frame) {
        next_frame += 1.0 / 30.0;
        if (auto obs = vision.observe(desc, rs)) behaviour->on_observation(*obs);
      }
      behaviour->tick(rs.t_s);
    }
  }
  Vec3 gripper_in_world() const {
    const RobotState rs = robot->read();
    return rs.X_WB * control::forward_kinematics(desc.right_arm, rs.q_arm).translation();
  }
  std::vector<nlohmann::json> log_lines() const {
    std::vector<nlohmann::json> out;
    std::istringstream in(log_text.str());
    for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
    return out;
  }
};

[[maybe_unused]] Vec3 box_at(double distance, double bearing_deg, double z_W) {
  return Vec3(distance * std::cos(deg2rad(bearing_deg)), distance * std::sin(deg2rad(bearing_deg)), z_W);
}


constexpr double kTableZ = kPelvisHeight + 0.15;  // box centre 0.15 m above the pelvis: in the arm's workspace

void expect_grasped(Sim& sim, double close_error_m) {
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
  EXPECT_TRUE(sim.behaviour->gripper_closed_commanded());
  EXPECT_NEAR(sim.robot->read().gripper_opening_m, sim.cfg.box.width_m, sim.cfg.grasp.grip_tol_m);
  EXPECT_LT(close_error_m, 0.015) << "gripper at close vs true box centre";
  // Lifted with the object: the gripper is lift_height above the box's original centre.
  EXPECT_NEAR((sim.gripper_in_world() - (sim.p_W_box + Vec3(0, 0, sim.cfg.grasp.lift_height_m))).norm(), 0.0, 0.02);
}

/// Runs and records where the gripper was when CLOSE began.
double run_recording_close(Sim& sim, double max_s) {
  double close_error = 1e9;
  bool seen = false;
  sim.run(max_s, [&](double) {
    if (!seen && sim.behaviour->state() == BehaviourState::kClose) {
      seen = true;
      close_error = (sim.gripper_in_world() - sim.p_W_box).norm();
    }
  });
  if (sim.behaviour->state() == BehaviourState::kClose && !seen) close_error = (sim.gripper_in_world() - sim.p_W_box).norm();
  return close_error;
}

TEST(Behaviour, ReachableStartEndsDoneWithGripperClosedAtGraspPoint) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  const double err = run_recording_close(sim, 300.0);
  expect_grasped(sim, err);
  std::printf("single step: %d steps, %.1f s, close error %.4f m, %llu log lines\n", sim.behaviour->steps_commanded(),
              sim.robot->read().t_s, err, static_cast<unsigned long long>(sim.run_log.lines()));
  // The run log: every line is JSON with t and type; one "state" line per state change.
  int states = 0;
  for (const auto& j : sim.log_lines()) {
    ASSERT_TRUE(j.contains("t") && j.contains("type"));
    if (j["type"] == "state") ++states;
  }
  EXPECT_GE(states, 6);  // WAIT_TARGET->TRACK->APPROACH->REACH->CLOSE->LIFT->DONE
}

TEST(Behaviour, ReachableWithNoisyVisionStillGrasps) {
  Sim sim;
  sim.vision.noise_m = 0.003;
  sim.vision.noise_rad = deg2rad(0.5);
  sim.start(box_at(1.2, -15.0, kTableZ), deg2rad(-5.0));
  const double err = run_recording_close(sim, 300.0);
  expect_grasped(sim, err);
  std::printf("noisy: %d steps, %.1f s, close error %.4f m\n", sim.behaviour->steps_commanded(), sim.robot->read().t_s, err);
}

TEST(Behaviour, AnotherRedObjectFarFromTheEstimateIsIgnored) {
  // Every 0.2 s the "vision" also reports a marker 0.8 m beside the box (a smaller red
  // object seen while the target is out of view would look like that): the jump gate
  // ignores it and the grasp still succeeds.
  Sim sim;
  sim.start(box_at(1.2, 10.0, kTableZ), deg2rad(10.0));
  Pose X_WO_other = sim.vision.X_WO;
  X_WO_other.translation() += Vec3(0.0, 0.8, 0.0);
  double next = 1.0;
  sim.run(300.0, [&](double t) {
    if (t < next) return;
    next += 0.2;
    const RobotState rs = sim.robot->read();
    const Pose X_WC = rs.X_WB * control::camera_in_pelvis(sim.desc, rs.q_neck[0], rs.q_neck[1]);
    sim.behaviour->on_observation({t, X_WC.inverse() * X_WO_other, 0});
  });
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
  EXPECT_GT(sim.behaviour->jumps_rejected(), 10u);
  ASSERT_TRUE(sim.behaviour->X_WO_estimate());
  EXPECT_LT((sim.behaviour->X_WO_estimate()->translation() - sim.vision.X_WO.translation()).norm(), 0.1);
}

/// Reports another red square at X_WO_other when it is in the camera's view (30 x 23 deg).
void see_other_object(Sim& sim, const Pose& X_WO_other, double t) {
  const RobotState rs = sim.robot->read();
  const Pose X_WC = rs.X_WB * control::camera_in_pelvis(sim.desc, rs.q_neck[0], rs.q_neck[1]);
  const Pose X_CO = X_WC.inverse() * X_WO_other;
  const Vec3 p = X_CO.translation();
  if (p.z() > 0.1 && std::abs(p.x() / p.z()) < std::tan(deg2rad(30)) && std::abs(p.y() / p.z()) < std::tan(deg2rad(23)))
    sim.behaviour->on_observation({t, X_CO, 0});
}

/// Runs until `blind_now` says so (checked each tick on the robot's state), then blinds the
/// vision for good and, from 4 s later (past jump_reset_s), shows another red square at
/// X_WO_other every 0.1 s while it is in view. `each` runs every tick from the blinding on.
/// Returns when the vision was blinded (< 0: never).
double blind_then_show_another(Sim& sim, const Pose& X_WO_other, double max_s,
                               const std::function<bool(const RobotState&)>& blind_now,
                               const std::function<void(const RobotState&)>& each = {}) {
  double blind_from = -1.0, next = 0.0;
  sim.run(max_s, [&](double t) {
    const RobotState rs = sim.robot->read();
    if (blind_from < 0 && blind_now(rs)) blind_from = t;
    if (blind_from < 0) return;
    if (each) each(rs);
    sim.vision.blind = true;
    if (t < blind_from + 4.0 || t < next) return;
    next = t + 0.1;
    see_other_object(sim, X_WO_other, t);
  });
  return blind_from;
}

// After two steps the true marker goes out of view for good and, 4 s later (past
// jump_reset_s), another red object 1.5 m beside the box is seen steadily: the robot, which
// has walked towards its estimate, does not take it (it ends LOST, never walking to it);
// with jump_reset_after_walking (the rule for targets that may be moved) it does.
double walk_towards_decoy_after_search(bool reset_after_walking, Sim& sim) {
  sim.cfg.behaviour.jump_reset_after_walking = reset_after_walking;
  sim.start(box_at(1.5, 0.0, kTableZ), 0.0);
  Pose X_WO_other = sim.vision.X_WO;
  X_WO_other.translation() += Vec3(0.0, 1.5, 0.0);
  const double blind_from = blind_then_show_another(sim, X_WO_other, 120.0, [&](const RobotState& rs) {
    return sim.behaviour->steps_commanded() >= 2 && rs.standing_still;
  });
  EXPECT_GT(blind_from, 0.0);
  // How far the pelvis went towards the other object (its y), from where it stood when blinded.
  return sim.robot->read().X_WB.translation().y();
}

TEST(Behaviour, AfterWalkingAFarSightingAfterASearchIsNotTakenForTheTarget) {
  Sim sim;
  const double y = walk_towards_decoy_after_search(false, sim);
  EXPECT_LT(std::abs(y), 0.05) << "walked towards the other red object";
  EXPECT_GT(sim.behaviour->jumps_rejected(), 10u);
  ASSERT_TRUE(sim.behaviour->X_WO_estimate());
  EXPECT_LT((sim.behaviour->X_WO_estimate()->translation() - sim.vision.X_WO.translation()).norm(), 0.1);
  EXPECT_NE(sim.behaviour->state(), BehaviourState::kDone);
}

TEST(Behaviour, WithJumpResetAfterWalkingAFarSightingAfterASearchIsTaken) {
  Sim sim;
  const double y = walk_towards_decoy_after_search(true, sim);
  ASSERT_TRUE(sim.behaviour->X_WO_estimate());
  EXPECT_GT(sim.behaviour->X_WO_estimate()->translation().y(), 1.0) << "the estimate moved to the other object";
  EXPECT_GT(y, 0.05) << "walked towards the other object";
}

// A red square half the marker's side, seen as if it were the marker, lies twice as far
// along its ray: looked at from the head, below the table it stands on. The height check
// ignores it before the robot takes a step; with the check off the robot walks towards it.
int steps_towards_a_smaller_square(bool height_check, Sim& sim) {
  if (!height_check) sim.cfg.behaviour.target_min_height_m = sim.cfg.behaviour.target_max_height_m = 0.0;
  sim.vision.scale = 2.0;
  sim.start(box_at(1.0, 0.0, kTableZ), 0.0);
  sim.run(20.0);
  return sim.behaviour->steps_commanded();
}

TEST(Behaviour, ASmallerRedSquareIsIgnoredForTheHeightItsPoseWouldHave) {
  Sim checked, unchecked;
  EXPECT_EQ(steps_towards_a_smaller_square(true, checked), 0) << checked.behaviour->reason();
  EXPECT_GT(checked.behaviour->heights_rejected(), 10u);
  EXPECT_FALSE(checked.behaviour->X_WO_estimate());
  EXPECT_GT(steps_towards_a_smaller_square(false, unchecked), 0);
  EXPECT_EQ(unchecked.behaviour->heights_rejected(), 0u);
}

// The robot walks to within 0.75 m of the box; then the marker is out of view for good, and
// 4 s later another red square beyond the box's table is seen steadily. The jump reset
// takes it (jump_reset_after_walking, the default), but the table the first target stood on
// is remembered: no step brings the body within walking.min_face_distance_m of it.
TEST(Behaviour, AfterTheEstimateJumpsTheEarlierTargetsTableIsKeptClearOf) {
  Sim sim;
  sim.start(box_at(1.3, 0.0, kTableZ), 0.0);
  Pose X_WO_other = sim.vision.X_WO;
  X_WO_other.translation() += Vec3(1.5, 0.3, 0.0);
  const double x_face = sim.vision.X_WO.translation().x();
  double nearest_to_face = 1e9;
  const double blind_from = blind_then_show_another(
      sim, X_WO_other, 200.0,
      [&](const RobotState& rs) {
        return rs.standing_still && sim.behaviour->steps_commanded() > 0 &&
               (sim.p_W_box - rs.X_WB.translation()).head<2>().norm() < 0.75;
      },
      [&](const RobotState& rs) { nearest_to_face = std::min(nearest_to_face, x_face - rs.X_WB.translation().x()); });
  ASSERT_GT(blind_from, 0.0);
  ASSERT_TRUE(sim.behaviour->X_WO_estimate());
  EXPECT_GT(sim.behaviour->X_WO_estimate()->translation().x(), x_face + 1.0) << "the estimate moved to the other square";
  ASSERT_EQ(sim.behaviour->remembered_tables_W().size(), 1u);
  EXPECT_NEAR(sim.behaviour->remembered_tables_W()[0].translation().x(), x_face, 0.01);
  EXPECT_GE(nearest_to_face, sim.cfg.walk.min_face_distance_m - 0.01) << "walked into the first target's table";
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kUnreachable) << sim.behaviour->reason();
  EXPECT_TRUE(sim.robot->read().standing_still);
}

TEST(Behaviour, ContinuousModeReplansAtStepBoundariesAndGrasps) {
  Sim single, cont;
  cont.cfg.walk.mode = WalkMode::kContinuous;
  single.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  cont.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  run_recording_close(single, 300.0);
  const double err = run_recording_close(cont, 300.0);
  expect_grasped(cont, err);
  std::printf("continuous: %.1f s vs single step %.1f s\n", cont.robot->read().t_s, single.robot->read().t_s);
  EXPECT_LT(cont.robot->read().t_s, single.robot->read().t_s);
}

void expect_unreachable_in_front(Sim& sim) {
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kUnreachable) << sim.behaviour->reason();
  EXPECT_FALSE(sim.behaviour->gripper_closed_commanded());
  const RobotState rs = sim.robot->read();
  EXPECT_TRUE(rs.standing_still);
  const Vec3 p_B_box = rs.X_WB.inverse() * sim.p_W_box;
  EXPECT_GT(p_B_box.x(), 0.15) << "box ahead";
  EXPECT_LT(p_B_box.head<2>().norm(), 0.7) << "standing in front of it";
  std::printf("unreachable: box in B [%.3f %.3f %.3f] after %d steps: %s\n", p_B_box.x(), p_B_box.y(), p_B_box.z(),
              sim.behaviour->steps_commanded(), sim.behaviour->reason().c_str());
}

/// Starts the robot at the stand point of a box 1 m ahead (position exact) but turned
/// `off_deg` from the stand heading, and runs it; returns the turning steps it commanded.
int turning_steps_from_the_stand_point_turned_by(double off_deg, Sim& sim, double* nearest_to_face_m = nullptr) {
  const double facing = deg2rad(10.0);
  const Vec3 p_box = box_at(1.0, 0.0, kTableZ);
  const Eigen::Rotation2Dd R(facing);
  const Vec2 p_stand = p_box.head<2>() - R * Vec2(sim.cfg.grasp.stand_x_m, sim.cfg.grasp.stand_y_m);
  Pose X_WB0 = Pose::Identity();
  X_WB0.linear() = Eigen::AngleAxisd(facing + deg2rad(off_deg), Vec3::UnitZ()).toRotationMatrix();
  X_WB0.translation() = Vec3(p_stand.x(), p_stand.y(), kPelvisHeight);
  sim.start(p_box, facing, X_WB0);
  // The pelvis's distance to the face plane (z_O points out of the face, towards the robot).
  const Pose X_OW = sim.vision.X_WO.inverse();
  double nearest = 1e9;
  sim.run(300.0, [&](double) { nearest = std::min(nearest, (X_OW * sim.robot->read().X_WB.translation()).z()); });
  if (nearest_to_face_m) *nearest_to_face_m = nearest;
  int turning = 0;
  for (const auto& j : sim.log_lines())
    if (j["type"] == "command" && j.value("why", std::string()).find("turning step") != std::string::npos) ++turning;
  return turning;
}

TEST(Behaviour, AtTheStandPointButTurnedAwayItTurnsWithTwoArcsAndGrasps) {
  // Turned left the arm still reaches the box (it is further to the right); turned right it
  // is ahead of the body and out of reach from 35 degrees on.
  for (const double off : {-35.0, -40.0}) {
    SCOPED_TRACE(fmt::format("{} deg off", off));
    // Arrival by position only (a heading tolerance wider than the error): standing at the
    // stand point, the arm cannot reach the box turned this far.
    Sim by_position;
    by_position.cfg.grasp.arrive_tol_rad = deg2rad(60.0);
    EXPECT_EQ(turning_steps_from_the_stand_point_turned_by(off, by_position), 0);
    expect_unreachable_in_front(by_position);
    EXPECT_NE(by_position.behaviour->reason().find("at the stand point"), std::string::npos) << by_position.behaviour->reason();
    // With the heading in the arrival test: turning steps, then the grasp.
    // The stand point is 30 cm from the face: a 10 cm forward arc first would end within
    // walking.min_face_distance_m (22 cm) of it; the turn must start backwards.
    Sim sim;
    double nearest_to_face = 0.0;
    const int turning = turning_steps_from_the_stand_point_turned_by(off, sim, &nearest_to_face);
    EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
    EXPECT_GE(nearest_to_face, sim.cfg.walk.min_face_distance_m - 0.005) << "turned into the table";
    EXPECT_GE(turning, 2) << "a turn on the spot is two arcs (one forward, one back)";
    EXPECT_LE(turning, sim.cfg.walk.max_fine_steps);
    std::printf("%.0f deg off: %d turning steps of %d steps, %.1f s, pelvis at least %.3f m from the face\n", off, turning,
                sim.behaviour->steps_commanded(), sim.robot->read().t_s, nearest_to_face);
  }
}

TEST(Behaviour, AtTheStandPointTurnedAwayWithNoTurningStepLeftItSaysSo) {
  Sim sim;
  sim.cfg.walk.max_fine_steps = 0;
  EXPECT_EQ(turning_steps_from_the_stand_point_turned_by(-40.0, sim), 0);
  expect_unreachable_in_front(sim);
  EXPECT_NE(sim.behaviour->reason().find("off its heading, and no turning step left"), std::string::npos)
      << sim.behaviour->reason();
}

TEST(Behaviour, BoxAboveTheHeadEndsUnreachableStandingInFront) {
  Sim sim;
  sim.cfg.behaviour.target_max_height_m = 2.0;  // a lab whose boxes may be up there
  sim.start(box_at(1.2, 20.0, kPelvisHeight + 0.62 + 0.3), deg2rad(20.0));
  sim.run(300.0);
  expect_unreachable_in_front(sim);
}

TEST(Behaviour, BoxTooLowEndsUnreachableStandingInFront) {
  Sim sim;
  sim.cfg.behaviour.target_min_height_m = 0.2;  // a lab whose boxes may be down there
  sim.start(box_at(1.2, 20.0, kPelvisHeight - 0.35), deg2rad(20.0));
  sim.run(300.0);
  expect_unreachable_in_front(sim);
}

TEST(Behaviour, TargetLostMidApproachStopsHoldsAndResumes) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  double blind_from = -1, blind_until = -1;
  int steps_at_stop = -1;
  bool walked_while_blind = false, searched = false;
  Pose X_WB_hold = Pose::Identity();
  sim.run(300.0, [&](double t) {
    const RobotState rs = sim.robot->read();
    if (blind_from < 0 && rs.steps_done >= 2 && !rs.standing_still) {  // mid-step
      blind_from = t;
      blind_until = t + 5.0;
      sim.vision.blind = true;
    }
    if (sim.vision.blind && t > blind_from + 1.5) {  // the step in progress has finished by now
      if (steps_at_stop < 0) {
        steps_at_stop = sim.behaviour->steps_commanded();
        X_WB_hold = rs.X_WB;
      }
      walked_while_blind |= !rs.standing_still || sim.behaviour->steps_commanded() != steps_at_stop ||
                            !X_WB_hold.isApprox(rs.X_WB, 1e-12);
      searched |= sim.behaviour->state() == BehaviourState::kSearch;
    }
    if (sim.vision.blind && t >= blind_until) sim.vision.blind = false;
  });
  ASSERT_GT(blind_from, 0);
  EXPECT_TRUE(searched);
  EXPECT_FALSE(walked_while_blind);
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
}

TEST(Behaviour, OperatorHoldStopsWalkingUntilResumeThenGrasps) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  double held_at = -1;
  int steps_at_hold = -1;
  bool walked_while_held = false, gaze_while_held = false;
  Pose X_WB_hold = Pose::Identity();
  std::string resume_error;
  sim.run(300.0, [&](double t) {
    const RobotState rs = sim.robot->read();
    if (held_at < 0 && rs.steps_done >= 2 && !rs.standing_still) {  // mid-step
      ASSERT_EQ(sim.behaviour->hold("test"), "");
      EXPECT_EQ(sim.behaviour->state(), BehaviourState::kHeld);
      EXPECT_EQ(sim.behaviour->hold("again"), "already held");
      EXPECT_TRUE(sim.behaviour->planned_steps().empty());
      held_at = t;
    }
    if (held_at > 0 && sim.behaviour->state() == BehaviourState::kHeld && t > held_at + 1.5) {
      // The step in progress has finished; nothing more is commanded, the gaze still tracks.
      if (steps_at_hold < 0) {
        steps_at_hold = sim.behaviour->steps_commanded();
        X_WB_hold = rs.X_WB;
      }
      walked_while_held |= !rs.standing_still || sim.behaviour->steps_commanded() != steps_at_hold ||
                           !X_WB_hold.isApprox(rs.X_WB, 1e-12);
      gaze_while_held |= sim.behaviour->gaze_error().has_value();
      if (t > held_at + 20.0) resume_error = sim.behaviour->resume("test over");  // longer than search.timeout_s
    }
  });
  ASSERT_GT(held_at, 0);
  EXPECT_EQ(resume_error, "");
  EXPECT_FALSE(walked_while_held);
  EXPECT_TRUE(gaze_while_held);
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
  EXPECT_NE(sim.behaviour->resume("late"), "") << "resume without a hold";
}

TEST(Behaviour, OperatorAbortEndsTheRunWithoutFurtherCommands) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  int steps_at_abort = -1;
  sim.run(300.0, [&](double) {
    const RobotState rs = sim.robot->read();
    if (steps_at_abort < 0 && rs.steps_done >= 1 && !rs.standing_still) {
      EXPECT_EQ(sim.behaviour->abort("test"), "");
      steps_at_abort = sim.behaviour->steps_commanded();
    }
  });
  ASSERT_GE(steps_at_abort, 0);
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kAborted);
  EXPECT_TRUE(sim.behaviour->finished());
  EXPECT_EQ(sim.behaviour->steps_commanded(), steps_at_abort);
  EXPECT_FALSE(sim.behaviour->gripper_closed_commanded());
  for (int i = 0; i < 400; ++i) {  // the step in progress finishes; the robot then stands
    sim.robot->step(0.01);
    sim.behaviour->tick(sim.robot->read().t_s);
  }
  EXPECT_TRUE(sim.robot->read().standing_still);
  EXPECT_EQ(sim.behaviour->steps_commanded(), steps_at_abort);
  EXPECT_NE(sim.behaviour->hold("after the end"), "");
  EXPECT_NE(sim.behaviour->abort("twice"), "");
}

// A robot whose layer below reports a fault (the safety layer's safe stop on a fall).
class FaultingRobot final : public RobotInterface {
 public:
  explicit FaultingRobot(RobotInterface& r) : r_(r) {}
  std::string why;
  int commands_after_fault = 0;
  RobotState read() const override { return r_.read(); }
  void command_neck(const Vec2& q, const Vec2& qd) override { count(), r_.command_neck(q, qd); }
  void command_arm(const control::Vec6d& q) override { count(), r_.command_arm(q); }
  void command_gripper(double o) override { count(), r_.command_gripper(o); }
  void command_steps(const std::vector<control::StepCommand>& s) override { count(), r_.command_steps(s); }
  void stop_walking() override { r_.stop_walking(); }
  std::string fault() const override { return why; }

 private:
  void count() { commands_after_fault += why.empty() ? 0 : 1; }
  RobotInterface& r_;
};

TEST(Behaviour, AFaultBelowEndsItFailedAndItCommandsNothingMore) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  FaultingRobot faulting(*sim.robot);
  Behaviour b(sim.desc, sim.cfg, faulting);
  const double dt = 1.0 / sim.cfg.behaviour.tick_hz;
  double next_frame = 0.0;
  int steps_at_fault = -1;
  while (!b.finished() && sim.robot->read().t_s < 60.0) {
    sim.robot->step(dt);
    const RobotState rs = sim.robot->read();
    if (steps_at_fault < 0 && rs.steps_done >= 1 && !rs.standing_still) {
      faulting.why = "fall detected at t = 1.000 s: pelvis tilted 12.5 deg (limit 12.0)";
      steps_at_fault = b.steps_commanded();
    }
    if (rs.t_s >= next_frame) {
      next_frame += 1.0 / 30.0;
      if (auto obs = sim.vision.observe(sim.desc, rs)) b.on_observation(*obs);
    }
    b.tick(rs.t_s);
  }
  ASSERT_GE(steps_at_fault, 0) << "walked";
  EXPECT_EQ(b.state(), BehaviourState::kFailed);
  EXPECT_NE(b.reason().find("safe stop: fall detected"), std::string::npos) << b.reason();
  EXPECT_EQ(b.steps_commanded(), steps_at_fault);
  for (int i = 0; i < 100; ++i) {
    sim.robot->step(dt);
    b.tick(sim.robot->read().t_s);
  }
  EXPECT_EQ(faulting.commands_after_fault, 0);
}

TEST(Behaviour, ASmallerRedSquareTakenForTheMarkerIsFoundByItsSizeAndIgnored) {
  // Only a square 0.65 of the marker's side in view, 1.0 m away (it looks 1.54 m away):
  // walking towards it, its estimates recede; the scale check stops the walk, drops it and
  // ignores it from then on. The marker itself (scale 1) never trips the check.
  for (const double scale : {1.0 / 0.65, 1.0}) {
    SCOPED_TRACE(scale);
    Sim sim;
    sim.vision.scale = scale;
    sim.vision.max_range_m = 3.0;
    sim.start(box_at(1.0, 10.0, kTableZ), deg2rad(10.0));
    int steps_at_detection = -1;
    sim.run(120.0, [&](double) {
      if (steps_at_detection < 0 && sim.behaviour->decoys_found() > 0) steps_at_detection = sim.behaviour->steps_commanded();
    });
    if (scale == 1.0) {
      EXPECT_EQ(sim.behaviour->decoys_found(), 0);
      EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
      continue;
    }
    ASSERT_EQ(sim.behaviour->decoys_found(), 1) << sim.behaviour->reason();
    // Nothing else in view: LOST after the search's timeout, not waiting for ever.
    EXPECT_EQ(sim.behaviour->state(), BehaviourState::kLost) << sim.behaviour->reason();
    EXPECT_FALSE(sim.behaviour->gripper_closed_commanded());
    EXPECT_GT(sim.behaviour->decoy_observations(), 0u) << "seen again, ignored";
    EXPECT_EQ(sim.behaviour->steps_commanded(), steps_at_detection) << "no step towards it after";
    bool logged = false;
    for (const auto& j : sim.log_lines())
      if (j.value("type", "") == "decoy") {
        logged = true;
        EXPECT_NEAR(j["scale"].get<double>(), scale, 0.1);
      }
    EXPECT_TRUE(logged);
  }
}

TEST(Behaviour, GripperNeverClosesWhenTheArmDoesNotReachTheVerifiedGrasp) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  sim.robot->set_arm_stuck(true);
  sim.run(300.0);
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kFailed) << sim.behaviour->reason();
  EXPECT_FALSE(sim.behaviour->gripper_closed_commanded());
  for (const auto& j : sim.log_lines()) {
    if (j["type"] == "command" && j["command"] == "gripper") {
      EXPECT_GT(j["opening_m"].get<double>(), sim.cfg.box.width_m);
    }
  }
}

TEST(Behaviour, GripperNeverClosesWhenDecideGraspDidNotVerify) {
  // Below the arm's workspace wherever the robot stands: it walks but must never reach or close.
  Sim sim;
  sim.cfg.behaviour.target_min_height_m = 0.2;  // a lab whose boxes may be down there
  sim.start(box_at(1.0, -10.0, kPelvisHeight - 0.30), deg2rad(-10.0));
  bool reached = false;
  sim.run(300.0, [&](double) { reached |= sim.behaviour->state() == BehaviourState::kReach; });
  EXPECT_FALSE(reached);
  EXPECT_FALSE(sim.behaviour->gripper_closed_commanded());
  EXPECT_TRUE(is_final(sim.behaviour->state()));
}

TEST(Behaviour, NoObservationWaitsForTheTarget) {
  Sim sim;
  sim.vision.blind = true;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  sim.run(5.0);
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kWaitTarget);
  EXPECT_EQ(sim.behaviour->steps_commanded(), 0);
  EXPECT_TRUE(sim.robot->read().standing_still);
}

double max_image_error_while_walking(bool feed_forward) {
  Sim sim;
  sim.cfg.gaze.feed_forward = feed_forward;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  double worst = 0.0;
  sim.run(300.0, [&](double t) {
    auto& tr = sim.behaviour->trace();
    if (t > 3.0 && !sim.robot->read().standing_still && !tr.image_error.empty())
      worst = std::max(worst, tr.image_error.back().norm());
  });
  EXPECT_EQ(sim.behaviour->state(), BehaviourState::kDone);
  return worst;
}

TEST(Behaviour, GazeFeedForwardReducesTheImageErrorWhileWalking) {
  const double with_ff = max_image_error_while_walking(true), without = max_image_error_while_walking(false);
  std::printf("max |s| while walking: %.4f with feed-forward, %.4f without\n", with_ff, without);
  EXPECT_LT(with_ff, without);
}

TEST(PlotData, HoldsTheRobotsOwnWalkWhereItReportsOne) {
  for (const bool reports : {false, true}) {
    Sim sim;
    sim.lipm_gait = reports;
    sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
    sim.run(300.0);
    ASSERT_EQ(sim.behaviour->state(), BehaviourState::kDone) << sim.behaviour->reason();
    const nlohmann::json j = plot_data(sim.behaviour->trace(), sim.cfg, sim.desc, sim.behaviour->X_WO_estimate());
    EXPECT_EQ(j.contains("robot_walking"), reports);
    if (!reports) continue;
    const auto& w = j.at("robot_walking");
    const std::size_t n = w.at("t_s").size();
    EXPECT_EQ(n, sim.behaviour->trace().t_s.size()) << "one sample per tick";
    for (const char* k : {"com_ref_x_m", "com_ref_y_m", "zmp_ref_x_m", "zmp_ref_y_m", "zmp_x_m", "zmp_y_m", "tilt_rad"})
      ASSERT_EQ(w.at(k).size(), n) << k;
    // The kinematic model's "measured" ZMP is its motion's cart-table ZMP: near the reference
    // (its report's own test bounds it); no IMU, so no tilt.
    double sq = 0;
    int measured = 0;
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_TRUE(w["tilt_rad"][i].is_null());
      if (w["zmp_y_m"][i].is_null()) continue;
      sq += std::pow(w["zmp_y_m"][i].get<double>() - w["zmp_ref_y_m"][i].get<double>(), 2);
      ++measured;
    }
    ASSERT_GT(measured, 100);
    EXPECT_LT(std::sqrt(sq / measured), 0.02);
    // The CoM reference ends near the pelvis's end (the robot walked it).
    EXPECT_LT(std::hypot(w["com_ref_x_m"].back().get<double>() - j["pelvis"]["x_m"].back().get<double>(),
                         w["com_ref_y_m"].back().get<double>() - j["pelvis"]["y_m"].back().get<double>()),
              0.1);
  }
}

TEST(PlotData, HoldsTheWalkingReferencesTheGazeWithItsSearchGapsAndThePelvisPath) {
  Sim sim;
  sim.start(box_at(1.2, 20.0, kTableZ), deg2rad(20.0));
  sim.run(300.0, [&](double t) { sim.vision.blind = t < 3.0; });  // nothing seen for the first 3 s: it searches
  ASSERT_EQ(sim.behaviour->state(), BehaviourState::kDone);
  const auto X_WO = sim.behaviour->X_WO_estimate();
  ASSERT_TRUE(X_WO.has_value());
  const std::string dir = (std::filesystem::temp_directory_path() / "vgrasp_plot_data_test").string();
  const std::string file = write_plot_data(dir, sim.behaviour->trace(), sim.cfg, sim.desc, X_WO);
  std::ifstream in(file);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("format"), "vgrasp.plot_data/1");

  // Walking: the ZMP of the generator's CoM follows the ZMP reference (preview control).
  const auto& w = j.at("walking");
  const std::size_t n = w.at("t_s").size();
  ASSERT_GT(n, 100u);
  double sq = 0;
  for (const char* k : {"com_x_m", "com_y_m", "zmp_ref_x_m", "zmp_ref_y_m", "zmp_of_com_x_m", "zmp_of_com_y_m"})
    ASSERT_EQ(w.at(k).size(), n) << k;
  for (std::size_t i = 0; i < n; ++i)
    sq += std::pow(w["zmp_of_com_y_m"][i].get<double>() - w["zmp_ref_y_m"][i].get<double>(), 2);
  EXPECT_LT(std::sqrt(sq / n), 0.005);
  EXPECT_EQ(w.at("swings").get<int>(), std::max(2, 2 * static_cast<int>(sim.behaviour->trace().steps.size())));

  // Gaze: an error where it servoed, none where it searched, and both kinds present.
  const auto& g = j.at("gaze");
  const std::size_t m = g.at("t_s").size();
  ASSERT_GT(m, 10u);
  int searching = 0, servoing = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const bool s = g["searching"][i].get<bool>();
    EXPECT_EQ(g["error_x"][i].is_null(), s) << i;
    s ? ++searching : ++servoing;
  }
  EXPECT_GT(searching, 0);
  EXPECT_GT(servoing, 0);

  // Pelvis: the path starts at the origin and ends within the arm's reach of the object,
  // which the run began 1.2 m away from.
  const auto& p = j.at("pelvis");
  EXPECT_NEAR(p["x_m"][0].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(p["y_m"][0].get<double>(), 0.0, 1e-6);
  const double dx = j["object_estimate_m"][0].get<double>() - p["x_m"].back().get<double>();
  const double dy = j["object_estimate_m"][1].get<double>() - p["y_m"].back().get<double>();
  EXPECT_LT(std::hypot(dx, dy), 0.6);
}

TEST(BehaviourProbe, DISABLED_PrintArmWorkspace) {
  const auto d = control::suralp_description();
  control::BoxDimensions box;
  for (double z = -0.2; z <= 0.6; z += 0.05) {
    std::string row = fmt::format("z {:+.2f}: ", z);
    for (double x = 0.1; x <= 0.6; x += 0.05)
      for (double y : {-0.3, -0.2, -0.1}) {
        Pose X_BO = marker_in_world(Vec3(x, y, z), 0.0, box);
        row += control::decide_grasp(d, X_BO, box, Vec6d::Zero()).graspable ? '#' : '.';
        if (y == -0.1) row += ' ';
      }
    std::printf("%s\n", row.c_str());
  }
}

}  // namespace
}  // namespace vgrasp::control_client

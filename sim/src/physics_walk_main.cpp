// physics_walk: the walking generator's gait under MuJoCo physics, open loop (no balance
// stabiliser yet): does the robot of the description fall, and how far is the measured ZMP
// from the reference? See sim/include/vgrasp/sim/physics_walk.hpp.
#include <fstream>
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/sim/physics_walk.hpp"

using namespace vgrasp;

int main(int argc, char** argv) {
  CLI::App app{"physics_walk: the walking generator's gait under MuJoCo, open loop"};
  sim::PhysicsWalkOptions o;
  std::string description_file;
  app.add_option("--robot-description", description_file, "robot description YAML (default: built-in SURALP)");
  app.add_option("--swings", o.swings, "swings of the plan")->capture_default_str();
  app.add_option("--generator", o.generator, "preview | fourier")->capture_default_str();
  app.add_option("--step-length", o.walking.step_length_m, "B (m)")->capture_default_str();
  app.add_option("--period", o.walking.step_period_s, "T (s)")->capture_default_str();
  app.add_option("--double-support", o.walking.double_support_s, "tau (s)")->capture_default_str();
  app.add_option("--lateral", o.walking.foot_lateral_m, "A (m)")->capture_default_str();
  app.add_option("--turn-radius", o.turn_radius_m, "r_c (m; default straight)");
  app.add_flag("!--odometry-from-forces", o.odometry_from_phase,
               "the leg odometry's support foot from the soles' forces (default: from the gait's phase)");
  app.add_flag("--whole-body-com", o.whole_body_com, "the whole body's CoM follows the reference, not the pelvis point");
  std::vector<double> push;
  app.add_option("--push", push, "a push on the pelvis: FX FY (N, world) for 0.1 s at --push-at")->expected(2);
  app.add_option("--push-at", o.push_at_s, "when to push (s)")->capture_default_str();
  app.add_option("--servo-settle", o.servo_settle_s, "the joint servo's settling time (s)")->capture_default_str();
  bool balance = false;
  control::BalanceOptions bo;
  app.add_flag("--balance", balance, "run the balance stabiliser (DCM feedback, ZMP distribution, foot damping)");
  app.add_option("--dcm-gain", bo.dcm_gain_per_s, "its DCM gain k (1/s)")->capture_default_str();
  app.add_option("--foot-damping", bo.damping_n_m_s, "its foot damping D (N m s/rad; 0: off)")->capture_default_str();
  app.add_option("--foot-recovery", bo.recovery_time_s, "its foot recovery time (s)")->capture_default_str();
  app.add_option("--force-gain", bo.force_gain_m_per_n_s, "its foot force difference gain K (m/(N s); 0: off)")->capture_default_str();
  std::string csv;
  app.add_option("--csv", csv, "write one line per control tick (references, measured ZMP, CoM, forces, margin) to FILE");
  CLI11_PARSE(app, argc, argv);
  if (push.size() == 2) o.push_n = Vec3(push[0], push[1], 0.0);
  if (balance) o.balance = bo;
  try {
    const control::RobotDescription robot =
        description_file.empty() ? control::suralp_description() : io::load_robot_description(description_file);
    o.walking.com_height_m = robot.com_height_m;
    o.walking.gravity_m_s2 = robot.gravity_m_s2;
    const auto r = sim::walk_under_physics(robot, o);
    std::cout << fmt::format(
        "physics_walk: {} generator, {} swings of {:.2f} m, T = {:.2f} s, tau = {:.2f} s, A = {:.2f} m: {}; "
        "{:.2f} s of {:.2f} s simulated in {:.2f} s wall ({:.1f}x real time); ZMP measured vs reference {:.1f} mm "
        "rms (the sensors' ZMP against the contact forces' centre of pressure: {:.1f} mm rms); largest pelvis tilt {:.1f} deg{}\n",
        o.generator, o.swings, o.walking.step_length_m, o.walking.step_period_s, o.walking.double_support_s,
        o.walking.foot_lateral_m, r.fell ? fmt::format("FELL at t = {:.2f} s ({})", r.fell_at_s, r.reason) : r.reason.empty() ? "did not fall" : r.reason,
        r.simulated_s, r.duration_s, r.wall_s, r.simulated_s / std::max(1e-9, r.wall_s), r.zmp_rms_m * 1e3, r.sensor_vs_contacts_rms_m * 1e3,
        r.max_tilt_rad * 57.2958,
        r.fell ? "" : fmt::format("; pelvis {:.0f} mm from the plan's end, heading {:.1f} deg (planned {:.1f}); leg "
                                  "odometry off the truth by {:.1f} mm and {:.2f} deg after {} support changes",
                                  r.final_position_error_m * 1e3, r.final_yaw_rad * 57.2958, r.planned_yaw_rad * 57.2958,
                                  r.odometry_position_error_m * 1e3, r.odometry_yaw_error_rad * 57.2958,
                                  r.odometry_support_changes));
    std::cout << fmt::format("physics_walk: contact ZMP at least 15 mm inside the support polygon in {:.1f} % of the ticks on the feet\n",
                             100.0 * r.margin_15mm_share);
    if (!csv.empty()) {
      std::ofstream f(csv);
      if (!f) throw std::runtime_error("cannot write " + csv);
      f << "t_s,phase,zmp_ref_x,zmp_ref_y,zmp_x,zmp_y,zmp_contacts_x,zmp_contacts_y,com_ref_x,com_ref_y,com_ref_z,com_x,com_y,com_z,"
           "fz_right_n,fz_left_n,support_margin_m,zmp_planned_x,zmp_planned_y,zmp_desired_x,zmp_desired_y\n";
      for (const auto& x : r.trace)
        f << fmt::format("{:.3f},{},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.1f},{:.1f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f}\n",
                         x.t_s, static_cast<int>(x.phase), x.zmp_ref.x(), x.zmp_ref.y(), x.zmp_measured.x(), x.zmp_measured.y(),
                         x.zmp_contacts.x(), x.zmp_contacts.y(), x.com_ref.x(), x.com_ref.y(), x.com_ref.z(), x.com_true.x(),
                         x.com_true.y(), x.com_true.z(), x.fz_right_n, x.fz_left_n, x.support_margin_m, x.zmp_planned.x(), x.zmp_planned.y(), x.zmp_desired.x(), x.zmp_desired.y());
    }
    return r.fell ? 3 : 0;
  } catch (const std::exception& e) {
    std::cerr << "physics_walk: " << e.what() << "\n";
    return 2;
  }
}

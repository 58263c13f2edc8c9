// physics_walk: the walking generator's gait under MuJoCo physics, with the balance
// stabiliser (or --open-loop): does the robot of the description fall, how far is the
// measured ZMP from the reference, and does the IMU's fall detector see a fall coming?
// See sim/include/vgrasp/sim/physics_walk.hpp.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "vgrasp/io/robot_description_yaml.hpp"
#include "vgrasp/sim/physics_walk.hpp"

using namespace vgrasp;

namespace {

// Random plans until `swings` swings: falls, the pooled ZMP error and support margin.
int run_mixed(const control::RobotDescription& robot, const sim::PhysicsWalkOptions& base, int swings, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  struct Gait {
    double period_s, double_support_s;
  };
  const Gait gaits[] = {{1.0, 0.2}, {0.7, 0.15}, {0.5, 0.1}};
  int walked = 0, plans = 0, falls = 0, failed = 0, detected = 0, false_alarms = 0;
  std::vector<double> lead_s;  // detection before the fall (s)
  double tilt_err2 = 0, tilt_err_max = 0, tilt_ticks = 0, upright_max_tilt = 0;
  double sum2 = 0, margin_ticks = 0, ticks = 0, sim_s = 0, wall_s = 0, worst = 0;
  std::string worst_args;
  while (walked < swings) {
    sim::PhysicsWalkOptions o = base;
    o.swings = 2 + static_cast<int>(U(rng) * 7);
    o.walking.step_length_m = 0.05 + 0.20 * U(rng);
    const Gait& g = gaits[static_cast<int>(U(rng) * 3) % 3];
    o.walking.step_period_s = g.period_s;
    o.walking.double_support_s = g.double_support_s;
    const double kind = U(rng);
    const double radius = (0.5 + 1.5 * U(rng)) * (U(rng) < 0.5 ? -1.0 : 1.0);
    o.turn_radius_m = kind < 1.0 / 3 ? std::numeric_limits<double>::infinity() : radius;
    const std::string args = fmt::format("--swings {} --step-length {:.3f} --period {} --double-support {}{}", o.swings,
                                         o.walking.step_length_m, g.period_s, g.double_support_s,
                                         std::isfinite(o.turn_radius_m) ? fmt::format(" --turn-radius {:.3f}", o.turn_radius_m) : "");
    const auto r = sim::walk_under_physics(robot, o);
    ++plans;
    walked += o.swings;
    sim_s += r.simulated_s;
    wall_s += r.wall_s;
    const double n_r = static_cast<double>(r.trace.size());
    tilt_err2 += r.tilt_error_rms_rad * r.tilt_error_rms_rad * n_r;
    tilt_ticks += n_r;
    tilt_err_max = std::max(tilt_err_max, r.tilt_error_max_rad);
    if (r.fall_detected_at_s >= 0) ++detected;
    if (r.fell && r.fall_detected_at_s >= 0) lead_s.push_back(r.fell_at_s - r.fall_detected_at_s);
    if (!r.fell) upright_max_tilt = std::max(upright_max_tilt, r.max_tilt_rad);
    if (!r.fell && r.fall_detected_at_s >= 0) {
      ++false_alarms;
      std::cout << "physics_walk: fall detected (" << r.fall_detection << ") but it did not fall: build/sim/physics_walk " << args
                << "\n";
    }
    if (r.fell) {
      ++falls;
      std::cout << "physics_walk: FELL (" << r.reason << ")"
                << (r.fall_detected_at_s >= 0 ? fmt::format(", detected {:.2f} s before ({})", r.fell_at_s - r.fall_detected_at_s,
                                                            r.fall_detection)
                                              : std::string(", not detected"))
                << ": build/sim/physics_walk " << args << "\n";
    } else if (!r.reason.empty()) {
      ++failed;
      std::cout << "physics_walk: " << r.reason << ": build/sim/physics_walk " << args << "\n";
    }
    long n_feet = 0;
    for (const auto& x : r.trace)
      if (x.fz_right_n + x.fz_left_n > 100.0) ++n_feet;
    sum2 += r.zmp_rms_m * r.zmp_rms_m * static_cast<double>(n_feet);
    margin_ticks += r.margin_15mm_share * static_cast<double>(n_feet);
    ticks += static_cast<double>(n_feet);
    if (r.zmp_rms_m > worst) {
      worst = r.zmp_rms_m;
      worst_args = args;
    }
  }
  std::cout << fmt::format(
      "physics_walk: {} swings in {} random plans (seed {}), {}: {} falls, {} plans the leg IK could not follow; ZMP "
      "measured vs reference {:.1f} mm rms over all ticks on the feet (worst plan {:.1f} mm: build/sim/physics_walk {}); "
      "contact ZMP >= 15 mm inside the support polygon in {:.2f} % of them; {:.0f} s simulated in {:.0f} s wall\n",
      walked, plans, seed, base.balance ? "with the stabiliser" : "open loop", falls, failed,
      ticks > 0 ? 1e3 * std::sqrt(sum2 / ticks) : 0.0, worst * 1e3, worst_args, ticks > 0 ? 100.0 * margin_ticks / ticks : 0.0,
      sim_s, wall_s);
  std::sort(lead_s.begin(), lead_s.end());
  std::cout << fmt::format(
      "physics_walk: fall detector (IMU attitude filter): {} of {} falls detected{}, {} false alarms on the {} plans that "
      "did not fall (their largest pelvis tilt {:.2f} deg); the filter's tilt against the truth {:.3f} deg rms, worst {:.2f} deg\n",
      lead_s.size(), falls,
      lead_s.empty() ? std::string()
                     : fmt::format(" {:.2f}-{:.2f} s before the pelvis was down or past 30 deg (median {:.2f} s)", lead_s.front(),
                                   lead_s.back(), lead_s[lead_s.size() / 2]),
      false_alarms, plans - falls, upright_max_tilt * 57.2958, tilt_ticks > 0 ? std::sqrt(tilt_err2 / tilt_ticks) * 57.2958 : 0.0,
      tilt_err_max * 57.2958);
  return 0;  // the falls are the measurement, not an error
}

// Pushes at the pelvis while walking the given plan: 600-1500 N for 0.1 s, forward,
// backward and to either side, at six instants 0.3 s apart from 1.6 s: which fall, and
// whether and how early the fall detector saw them coming.
int run_push_sweep(const control::RobotDescription& robot, const sim::PhysicsWalkOptions& base) {
  int runs = 0, falls = 0, missed = 0, alarms_upright = 0;
  std::vector<double> lead_s;
  double upright_max_tilt = 0;
  for (const double force : {600.0, 800.0, 1000.0, 1200.0, 1500.0})
    for (int k = 0; k < 6; ++k)
      for (const Vec3& dir : {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0)}) {
        sim::PhysicsWalkOptions o = base;
        o.push_n = force * dir;
        o.push_at_s = 1.6 + 0.3 * k;
        const auto r = sim::walk_under_physics(robot, o);
        ++runs;
        const std::string args = fmt::format("--push {:.0f} {:.0f} --push-at {:.1f}", o.push_n.x(), o.push_n.y(), o.push_at_s);
        if (r.fell) {
          ++falls;
          if (r.fall_detected_at_s < 0) {
            ++missed;
            std::cout << "physics_walk: FELL, not detected: build/sim/physics_walk " << args << "\n";
          } else {
            lead_s.push_back(r.fell_at_s - r.fall_detected_at_s);
          }
        } else {
          upright_max_tilt = std::max(upright_max_tilt, r.max_tilt_rad);
          if (r.fall_detected_at_s >= 0) {
            ++alarms_upright;
            std::cout << fmt::format("physics_walk: fall detected but it did not fall (pelvis tilted up to {:.1f} deg, ended {:.0f} mm "
                                     "off the plan): build/sim/physics_walk {}\n",
                                     r.max_tilt_rad * 57.2958, r.final_position_error_m * 1e3, args);
          }
        }
      }
  std::sort(lead_s.begin(), lead_s.end());
  std::cout << fmt::format(
      "physics_walk: {} pushes of 600-1500 N for 0.1 s while walking: {} falls, {} of them detected{}; {} detections on the {} "
      "that stayed on their feet (their largest pelvis tilt {:.1f} deg)\n",
      runs, falls, falls - missed,
      lead_s.empty() ? std::string()
                     : fmt::format(" {:.2f}-{:.2f} s before the pelvis was down or past 30 deg (median {:.2f} s)", lead_s.front(),
                                   lead_s.back(), lead_s[lead_s.size() / 2]),
      alarms_upright, runs - falls, upright_max_tilt * 57.2958);
  return 0;  // the falls are the measurement
}

}  // namespace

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
  bool pelvis_com = false, open_loop = false;
  app.add_flag("--pelvis-com", pelvis_com, "the pelvis point p_BCoM follows the CoM reference (default: the whole body's CoM, as the robot walks)");
  std::vector<double> push;
  app.add_option("--push", push, "a push on the pelvis: FX FY (N, world) for 0.1 s at --push-at")->expected(2);
  app.add_option("--push-at", o.push_at_s, "when to push (s)")->capture_default_str();
  app.add_option("--servo-settle", o.servo_settle_s, "the joint servo's settling time (s)")->capture_default_str();
  app.add_option("--imu-gain", o.attitude.gravity_gain_per_s, "the attitude filter's gravity gain k_P (1/s)")->capture_default_str();
  control::BalanceOptions bo;
  app.add_flag("--open-loop", open_loop, "without the balance stabiliser (default: with it, as the robot walks)");
  app.add_option("--dcm-gain", bo.dcm_gain_per_s, "its DCM gain k (1/s)")->capture_default_str();
  app.add_option("--foot-damping", bo.damping_n_m_s, "its foot damping D (N m s/rad; 0: off)")->capture_default_str();
  app.add_option("--foot-recovery", bo.recovery_time_s, "its foot recovery time (s)")->capture_default_str();
  app.add_option("--force-gain", bo.force_gain_m_per_n_s, "its foot force difference gain K (m/(N s); 0: off)")->capture_default_str();
  int mixed = 0;
  std::uint64_t seed = 1;
  app.add_option("--mixed-swings", mixed,
                 "walk random plans (2-8 swings of 0.05-0.25 m, straight or arcs of 0.5-2 m either way, three gait "
                 "speeds, each from standing to standing) until this many swings, and count the falls")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--seed", seed, "of --mixed-swings")->capture_default_str();
  bool push_sweep = false;
  app.add_flag("--push-sweep", push_sweep,
               "push the walking plan 600-1500 N for 0.1 s in four directions at six instants: falls and the fall detector's lead");
  std::string csv;
  app.add_option("--csv", csv, "write one line per control tick (references, measured ZMP, CoM, forces, margin) to FILE");
  CLI11_PARSE(app, argc, argv);
  if (push.size() == 2) o.push_n = Vec3(push[0], push[1], 0.0);
  o.whole_body_com = !pelvis_com;
  if (!open_loop) o.balance = bo;
  try {
    const control::RobotDescription robot =
        description_file.empty() ? control::suralp_description() : io::load_robot_description(description_file);
    o.walking.com_height_m = robot.com_height_m;
    o.walking.gravity_m_s2 = robot.gravity_m_s2;
    if (mixed > 0) return run_mixed(robot, o, mixed, seed);
    if (push_sweep) return run_push_sweep(robot, o);
    const auto r = sim::walk_under_physics(robot, o);
    std::cout << fmt::format(
        "physics_walk: {} generator, {} swings of {:.2f} m, T = {:.2f} s, tau = {:.2f} s, A = {:.2f} m: {}; "
        "{:.2f} s of {:.2f} s simulated in {:.2f} s wall ({:.1f}x real time); ZMP measured vs reference {:.1f} mm "
        "rms (the sensors' ZMP against the contact forces' centre of pressure: {:.1f} mm rms); largest pelvis tilt {:.1f} deg{}\n",
        o.generator, o.swings, o.walking.step_length_m, o.walking.step_period_s, o.walking.double_support_s,
        o.walking.foot_lateral_m, r.fell ? fmt::format("FELL at t = {:.2f} s ({})", r.fell_at_s, r.reason) : r.reason.empty() ? "did not fall" : r.reason,
        r.simulated_s, r.duration_s, r.wall_s, r.simulated_s / std::max(1e-9, r.wall_s), r.zmp_rms_m * 1e3, r.sensor_vs_contacts_rms_m * 1e3,
        r.max_tilt_rad * 57.2958,
        (r.fall_detected_at_s >= 0 ? fmt::format("; fall detected at t = {:.2f} s ({})", r.fall_detected_at_s, r.fall_detection)
                                   : std::string("; no fall detected")) +
        fmt::format("; IMU tilt {:.3f} deg rms from the truth (worst {:.2f})", r.tilt_error_rms_rad * 57.2958,
                    r.tilt_error_max_rad * 57.2958) +
        (r.fell ? "" : fmt::format("; pelvis {:.0f} mm from the plan's end, heading {:.1f} deg (planned {:.1f}); leg "
                                  "odometry off the truth by {:.1f} mm and {:.2f} deg after {} support changes",
                                  r.final_position_error_m * 1e3, r.final_yaw_rad * 57.2958, r.planned_yaw_rad * 57.2958,
                                  r.odometry_position_error_m * 1e3, r.odometry_yaw_error_rad * 57.2958,
                                  r.odometry_support_changes)));
    std::cout << fmt::format("physics_walk: contact ZMP at least 15 mm inside the support polygon in {:.1f} % of the ticks on the feet\n",
                             100.0 * r.margin_15mm_share);
    if (!csv.empty()) {
      std::ofstream f(csv);
      if (!f) throw std::runtime_error("cannot write " + csv);
      f << "t_s,phase,zmp_ref_x,zmp_ref_y,zmp_x,zmp_y,zmp_contacts_x,zmp_contacts_y,com_ref_x,com_ref_y,com_ref_z,com_x,com_y,com_z,"
           "fz_right_n,fz_left_n,support_margin_m,zmp_planned_x,zmp_planned_y,zmp_desired_x,zmp_desired_y,tilt_deg,tilt_imu_deg\n";
      for (const auto& x : r.trace)
        f << fmt::format("{:.3f},{},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.1f},{:.1f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.3f},{:.3f}\n",
                         x.t_s, static_cast<int>(x.phase), x.zmp_ref.x(), x.zmp_ref.y(), x.zmp_measured.x(), x.zmp_measured.y(),
                         x.zmp_contacts.x(), x.zmp_contacts.y(), x.com_ref.x(), x.com_ref.y(), x.com_ref.z(), x.com_true.x(),
                         x.com_true.y(), x.com_true.z(), x.fz_right_n, x.fz_left_n, x.support_margin_m, x.zmp_planned.x(), x.zmp_planned.y(), x.zmp_desired.x(), x.zmp_desired.y(),
                         x.tilt_rad * 57.2958, x.tilt_estimated_rad * 57.2958);
    }
    return r.fell ? 3 : 0;
  } catch (const std::exception& e) {
    std::cerr << "physics_walk: " << e.what() << "\n";
    return 2;
  }
}

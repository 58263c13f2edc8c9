// sim_trials: N seeded random placements of the box (distance 0.5-2.5 m, bearing +-40 deg,
// box yaw +-30 deg, lighting and noise varied), each run in the fast deterministic mode
// with the kinematic robot or (--physics mujoco) the robot under MuJoCo physics
// (trial.hpp) with the camera, and once more with perfect perception to decide whether the
// placement is feasible at all (the oracle grasps it). Prints a progress bar, writes one
// JSON line per run (trials.jsonl) and a summary (summary.txt, summary.json) into --out;
// scripts/plot-trials draws the map of the outcomes over the placements from trials.jsonl.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "vgrasp/control/kinematics.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/sim/camera_calibration.hpp"
#include "vgrasp/trials/trial.hpp"

using namespace vgrasp;
using nlohmann::json;

namespace {

struct Job {
  int index = 0;
  control_client::WalkMode mode = control_client::WalkMode::kSingleStep;
  sim::WorldConfig world;
};

struct Done {
  Job job;
  sim::TrialResult oracle, camera;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp sim_trials: seeded random placements in the fast mode, with a summary and a map"};
  int n = 200, jobs = 1;
  std::uint64_t seed = 1;
  std::string mode = "both", out = "reports/trials";
  double camera_fps = 10.0;
  app.add_option("N", n, "number of placements")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--mode", mode, "single_step | continuous | both")
      ->check(CLI::IsMember({"single_step", "continuous", "both"}))
      ->capture_default_str();
  app.add_option("--seed", seed, "placement seed")->capture_default_str();
  app.add_option("--jobs", jobs, "trials run in parallel (threads)")->capture_default_str()->check(CLI::Range(1, 64));
  app.add_option("--camera-fps", camera_fps, "simulated camera rate")->capture_default_str();
  app.add_option("--out", out, "output folder")->capture_default_str();
  double freshness_s = 0.0;
  app.add_option("--freshness", freshness_s,
                 "behaviour.freshness_s for the control client (0 = the configuration's default, 0.3 s)");
  int only = -1;
  bool verbose = false;
  app.add_option("--only", only, "run only placement K of the N (to reproduce one trial)");
  app.add_flag("--verbose", verbose, "log the behaviour's decisions (info)");
  bool ideal_calibration = false, ideal = false;
  app.add_flag("--ideal-calibration", ideal_calibration,
               "detect with the renderer's own intrinsics instead of a calibration from rendered chessboard views");
  sim::ObservationLatency latency;
  double latency_ms = 1e3 * latency.mean_s, jitter_ms = 1e3 * latency.jitter_s;
  app.add_option("--latency-ms", latency_ms, "mean delay from capture to the control client")->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--jitter-ms", jitter_ms, "its standard deviation")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  app.add_option("--drop", latency.drop_probability, "share of observations that never arrive")->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--ideal", ideal, "the kind world: exact intrinsics, no latency, nothing dropped");
  std::string physics = "kinematic";
  app.add_option("--physics", physics, "the robot: kinematic (the model) or mujoco (under physics; the oracle too)")
      ->check(CLI::IsMember({"kinematic", "mujoco"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  latency.mean_s = 1e-3 * latency_ms;
  latency.jitter_s = 1e-3 * jitter_ms;
  if (ideal) {
    ideal_calibration = true;
    latency = sim::ObservationLatency{0, 0, 0};
  }
  // What a replay needs besides N, seed, mode and placement.
  std::string conditions;
  if (ideal) conditions = " --ideal";
  else {
    if (ideal_calibration) conditions += " --ideal-calibration";
    const sim::ObservationLatency d;
    if (latency.mean_s != d.mean_s) conditions += fmt::format(" --latency-ms {}", latency_ms);
    if (latency.jitter_s != d.jitter_s) conditions += fmt::format(" --jitter-ms {}", jitter_ms);
    if (latency.drop_probability != d.drop_probability) conditions += fmt::format(" --drop {}", latency.drop_probability);
  }
  if (physics != "kinematic") conditions += " --physics " + physics;
  try {
    log::setup_logging("sim_trials", verbose ? "info" : "warn");  // the behaviour logs every decision at info
    std::filesystem::create_directories(out);
    std::vector<control_client::WalkMode> modes;
    if (mode != "continuous") modes.push_back(control_client::WalkMode::kSingleStep);
    if (mode != "single_step") modes.push_back(control_client::WalkMode::kContinuous);
    std::vector<Job> work;
    for (int i = 0; i < n; ++i)
      if (only < 0 || i == only)
        for (auto m : modes) {
          work.push_back({i, m, sim::trial_world(seed, i, camera_fps)});
          work.back().world.physics = physics;
        }
    if (work.empty()) throw std::runtime_error("--only " + std::to_string(only) + ": no such placement among " + std::to_string(n));

    // The vision side's camera: calibrated once per run, as on a real robot, from chessboard
    // views rendered through the true head camera (seeded by the run's seed).
    std::optional<vision::CameraIntrinsics> vision_camera;
    std::string calibration_text = "ideal (the renderer's intrinsics)";
    if (!ideal_calibration) {
      const vision::CameraIntrinsics& truth = work.front().world.camera;
      sim::CalibrationViewsOptions co;
      co.seed = seed;
      const vision::CalibrationResult cal = sim::calibrate_simulated_camera(truth, co);
      if (!cal.ok) throw std::runtime_error("calibrating the simulated head camera: " + cal.error);
      vision_camera = cal.camera;
      calibration_text = fmt::format(
          "from {} rendered chessboard views, rms {:.3f} px: fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} k1 {:+.4f} (true "
          "{:.2f} {:.2f} {:.2f} {:.2f} {:+.4f})",
          cal.images_used, cal.rms_px, cal.camera.fx, cal.camera.fy, cal.camera.cx, cal.camera.cy,
          cal.camera.distortion[0], truth.fx, truth.fy, truth.cx, truth.cy, truth.distortion.empty() ? 0.0 : truth.distortion[0]);
    }
    std::cerr << "sim_trials: head camera calibration " << calibration_text << std::endl;
    const auto description = control::suralp_description();
    const double freshness =
        freshness_s > 0 ? freshness_s : control_client::BehaviourConfig{}.freshness_s;
    std::vector<Done> done(work.size());
    std::atomic<std::size_t> next{0}, finished{0};
    std::mutex m;
    std::string first_error;
    auto worker = [&] {
      for (std::size_t k; (k = next.fetch_add(1)) < work.size();) {
        try {
          sim::TrialSpec spec;
          spec.world = work[k].world;
          spec.client.walk.mode = work[k].mode;
          spec.client.behaviour.freshness_s = freshness;
          spec.perception = sim::Perception::kPerfect;
          done[k].oracle = sim::run_trial(description, spec);
          spec.perception = sim::Perception::kCamera;
          spec.vision_camera = vision_camera;
          spec.latency = latency;
          done[k].camera = sim::run_trial(description, spec);
          done[k].job = work[k];
        } catch (const std::exception& e) {
          std::lock_guard lock(m);
          if (first_error.empty()) first_error = "trial " + std::to_string(work[k].index) + ": " + e.what();
        }
        ++finished;
      }
    };
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
    // A bar on a terminal; in a log, one line every 10 s.
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    double last_line_s = 0;
    while (finished < work.size()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const std::size_t f = finished;
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (tty) {
        const int width = 40, filled = static_cast<int>(width * f / work.size());
        std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << f << "/"
                  << work.size() << "  " << std::fixed << std::setprecision(0) << el << " s" << std::flush;
      } else if (el - last_line_s >= 10) {
        last_line_s = el;
        std::cerr << "sim_trials: " << f << "/" << work.size() << " trials done, " << std::fixed << std::setprecision(0)
                  << el << " s" << std::endl;
      }
    }
    for (auto& t : threads) t.join();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (tty) std::cerr << "\n";
    if (!first_error.empty()) throw std::runtime_error(first_error);

    std::ofstream lines(std::filesystem::path(out) / "trials.jsonl");
    for (const auto& d : done) {
      const auto& pl = d.job.world.placement;
      lines << json{{"placement", d.job.index},
                    {"mode", control_client::to_string(d.job.mode)},
                    {"distance_m", pl.distance_m},
                    {"bearing_deg", control::rad2deg(pl.bearing_rad)},
                    {"yaw_deg", control::rad2deg(pl.yaw_rad)},
                    {"noise_sigma", d.job.world.noise_sigma},
                    {"exposure_gain", d.job.world.exposure_gain},
                    {"feasible", d.oracle.outcome.success()},
                    {"oracle_outcome", sim::to_string(d.oracle.outcome.kind)},
                    {"outcome", sim::to_string(d.camera.outcome.kind)},
                    {"detail", d.camera.outcome.detail},
                    {"final_state", d.camera.final_state},
                    {"claimed_grasp", d.camera.behaviour_claimed_grasp},
                    {"t_s", d.camera.outcome.t_s},
                    {"steps", d.camera.outcome.steps},
                    {"grasp_error_m", d.camera.outcome.grasp_error_m},
                    {"final_distance_m", d.camera.outcome.final_distance_m},
                    {"frames", d.camera.frames},
                    {"frames_found", d.camera.frames_found},
                    {"observations_delivered", d.camera.observations_delivered},
                    {"observations_dropped", d.camera.observations_dropped},
                    {"mean_delay_s", d.camera.mean_delay_s},
                    {"decoys_found", d.camera.decoys_found},
                    {"odometry_error_m", d.camera.outcome.odometry_error_m},
                    {"odometry_yaw_error_deg", control::rad2deg(d.camera.outcome.odometry_yaw_error_rad)},
                    {"odometry_drift_per_step_m", d.camera.outcome.odometry_drift_per_step_m},
                    {"wall_s", d.camera.wall_time_s}}
                   .dump()
            << "\n";
    }

    std::ostringstream summary;
    json js;
    summary << "sim_trials: " << n << " placements, seed " << seed << ", " << physics << " robot, camera " << camera_fps << " Hz, freshness "
            << freshness << " s, " << jobs << " thread(s), " << std::fixed << std::setprecision(1) << wall << " s wall\n"
            << "head camera calibration " << calibration_text << "\n"
            << fmt::format("observation latency {:.0f} ± {:.0f} ms, {:.1f} % dropped", 1e3 * latency.mean_s,
                           1e3 * latency.jitter_s, 100 * latency.drop_probability)
            << "\n";
    for (auto md : modes) {
      std::uint64_t feasible = 0, ok = 0, infeasible = 0, clean = 0, false_claims = 0, falls = 0, drops = 0;
      int decoys = 0, decoy_trials = 0, decoy_trials_grasped = 0;
      std::map<std::string, int> counts, infeasible_counts;
      std::vector<double> t_grasp, steps, odo_err, odo_yaw, odo_step;
      double sim_s = 0, wall_s = 0;
      for (const auto& d : done) {
        if (d.job.mode != md) continue;
        const auto& c = d.camera;
        ++counts[sim::to_string(c.outcome.kind)];
        sim_s += c.sim_time_s;
        wall_s += c.wall_time_s;
        if (c.behaviour_claimed_grasp && !c.outcome.success()) ++false_claims;
        falls += c.outcome.kind == sim::OutcomeKind::kFell;
        drops += c.outcome.kind == sim::OutcomeKind::kDropped;
        decoys += c.decoys_found;
        decoy_trials += c.decoys_found > 0;
        decoy_trials_grasped += c.decoys_found > 0 && c.outcome.success();
        if (c.outcome.odometry_error_m >= 0 && c.outcome.steps > 0) {
          odo_err.push_back(c.outcome.odometry_error_m);
          odo_yaw.push_back(c.outcome.odometry_yaw_error_rad);
          odo_step.push_back(c.outcome.odometry_drift_per_step_m);
        }
        if (c.outcome.success()) {
          t_grasp.push_back(c.outcome.t_s);
          steps.push_back(static_cast<double>(c.outcome.steps));
        }
        if (d.oracle.outcome.success()) {
          ++feasible;
          if (c.outcome.success()) ++ok;
        } else {
          ++infeasible;
          ++infeasible_counts[sim::to_string(c.outcome.kind)];
          if (c.outcome.kind == sim::OutcomeKind::kUnreachable || c.outcome.kind == sim::OutcomeKind::kLostTarget) ++clean;
        }
      }
      const auto [lo, hi] = sim::wilson_interval(ok, feasible);
      const double rate = feasible ? static_cast<double>(ok) / feasible : 0.0;
      summary << "\n" << control_client::to_string(md) << " walking\n"
              << "  success over feasible placements: " << ok << "/" << feasible << " = " << std::setprecision(1)
              << 100 * rate << " % (95 % interval " << 100 * lo << "-" << 100 * hi << " %)\n"
              << "  infeasible placements: " << infeasible << ", ended cleanly (unreachable/lost): " << clean << "\n"
              << "  grasps claimed by the behaviour but not judged: " << false_claims << "\n"
              << "  falls: " << falls << ", boxes dropped: " << drops << "\n"
              << "  targets found not to be the marker by their size (the scale check): " << decoys << " in " << decoy_trials
              << " trials, " << decoy_trials_grasped << " of those grasped after\n"
              << (odo_err.empty()
                      ? std::string()
                      : fmt::format("  odometry against the truth at the end: median {:.1f} mm and {:.2f} deg, worst {:.1f} mm "
                                    "and {:.2f} deg; the most one step added: median {:.1f} mm, worst {:.1f} mm\n",
                                    1e3 * median(odo_err), control::rad2deg(median(odo_yaw)),
                                    1e3 * *std::max_element(odo_err.begin(), odo_err.end()),
                                    control::rad2deg(*std::max_element(odo_yaw.begin(), odo_yaw.end())),
                                    1e3 * median(odo_step), 1e3 * *std::max_element(odo_step.begin(), odo_step.end())))
              << "  median time to grasp " << std::setprecision(1) << median(t_grasp) << " s, median steps "
              << std::setprecision(0) << median(steps) << "\n"
              << "  fast mode: " << std::setprecision(1) << sim_s << " s simulated in " << wall_s << " s of run time = "
              << (wall_s > 0 ? sim_s / wall_s : 0) << "x real time per trial\n"
              << "  outcomes:";
      for (const auto& [k, v] : counts) summary << " " << k << " " << v;
      summary << "\n  outcomes of infeasible placements:";
      for (const auto& [k, v] : infeasible_counts) summary << " " << k << " " << v;
      summary << "\n";
      // Every failure on a feasible placement, by category, each with the command that replays it.
      std::map<std::string, std::vector<const Done*>> failures;
      for (const auto& d : done)
        if (d.job.mode == md && d.oracle.outcome.success() && !d.camera.outcome.success())
          failures[sim::to_string(d.camera.outcome.kind)].push_back(&d);
      for (const auto& [kind, list] : failures) {
        summary << "  failed feasible placements, " << kind << " (" << list.size() << "):\n";
        for (std::size_t k = 0; k < list.size() && k < 10; ++k)
          summary << "    build/trials/sim_trials " << n << " --seed " << seed << " --mode " << control_client::to_string(md)
                  << " --only " << list[k]->job.index << conditions << "   # "
                  << list[k]->camera.outcome.detail << "\n";
        if (list.size() > 10) summary << "    ... and " << list.size() - 10 << " more in trials.jsonl\n";
      }
      js[control_client::to_string(md)] = json{{"feasible", feasible},
                                               {"grasped_feasible", ok},
                                               {"success_rate", rate},
                                               {"ci95", {lo, hi}},
                                               {"infeasible", infeasible},
                                               {"infeasible_clean", clean},
                                               {"false_grasp_claims", false_claims},
                                               {"falls", falls},
                                               {"dropped", drops},
                                               {"decoys_found", decoys},
                                               {"median_odometry_error_m", odo_err.empty() ? -1.0 : median(odo_err)},
                                               {"median_time_to_grasp_s", median(t_grasp)},
                                               {"median_steps", median(steps)},
                                               {"realtime_factor", wall_s > 0 ? sim_s / wall_s : 0},
                                               {"outcomes", counts}};
    }
    js["placements"] = n;
    js["physics"] = physics;
    js["seed"] = seed;
    js["camera_fps"] = camera_fps;
    js["head_camera_calibration"] = calibration_text;
    js["observation_latency"] = {{"mean_s", latency.mean_s}, {"jitter_s", latency.jitter_s},
                                 {"drop_probability", latency.drop_probability}};
    js["freshness_s"] = freshness;
    js["wall_s"] = wall;
    std::cout << summary.str();
    std::ofstream(std::filesystem::path(out) / "summary.txt") << summary.str();
    std::ofstream(std::filesystem::path(out) / "summary.json") << js.dump(2) << "\n";
    std::cout << "\nwritten: " << out << "/trials.jsonl, summary.txt, summary.json (scripts/plot-trials " << out
              << " draws map.png)\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "sim_trials: error: " << e.what() << "\n";
    return 2;
  }
}

#include "vgrasp/trials/trial.hpp"

#include <algorithm>
#include <chrono>
#include <deque>
#include <cmath>
#include <random>

#include "vgrasp/control_client/behaviour.hpp"
#include "vgrasp/control_client/vision_link.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/pose_lm.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::sim {

std::pair<double, double> wilson_interval(std::uint64_t k, std::uint64_t n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959964, p = static_cast<double>(k) / static_cast<double>(n), nn = static_cast<double>(n);
  const double centre = (p + z * z / (2 * nn)) / (1 + z * z / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / (1 + z * z / nn);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

TrialResult run_trial(const control::RobotDescription& description, const TrialSpec& spec) {
  const auto wall0 = std::chrono::steady_clock::now();
  WorldConfig wc = spec.world;
  wc.step_period_s = spec.client.walk.step_period_s;  // the robot walks as the client plans
  wc.double_support_s = spec.client.walk.double_support_s;
  World world(description, wc);
  // The same components as the control client: the behaviour commands through the safety layer.
  control::SafetyFilter safety(world.robot(), description, spec.client.safety);
  control_client::Behaviour behaviour(description, spec.client, safety);

  vision::MarkerDetectorConfig detector;
  detector.marker_side_m = wc.marker_side_m;
  vision::MarkerWorkspace workspace;
  vision::MarkerDetection detection;
  const vision::CameraIntrinsics& camera = wc.camera;  // the truth, rendered through
  const vision::CameraIntrinsics& vision_camera = spec.vision_camera ? *spec.vision_camera : wc.camera;  // detected with

  TrialResult r;
  const double dt = 1.0 / spec.client.behaviour.tick_hz;
  std::string reported;
  std::uint64_t sequence = 0;
  // Observations on their way to the client, in capture (= delivery) order.
  struct InFlight {
    double deliver_s, capture_s;
    v1::MarkerObservation obs;
  };
  std::deque<InFlight> in_flight;
  std::mt19937_64 latency_rng(wc.seed * 7919 + 17);
  std::normal_distribution<double> delay(spec.latency.mean_s, spec.latency.jitter_s);
  std::uniform_real_distribution<double> unit(0, 1);
  double last_delivery_s = 0, delay_sum_s = 0;
  auto deliver_due = [&] {
    while (!in_flight.empty() && in_flight.front().deliver_s <= world.time() + 1e-9) {
      const InFlight& f = in_flight.front();
      ++r.observations_delivered;
      delay_sum_s += world.time() - f.capture_s;
      control_client::observe(behaviour, safety, description, control_client::to_observation(f.obs, f.capture_s),
                              proto::observation_sigma(f.obs, vision_camera.fx, vision_camera.fy));
      in_flight.pop_front();
    }
  };
  while (!world.outcome()) {
    world.step(dt);
    if (world.camera_due()) {
      ++r.frames;
      if (spec.perception == Perception::kPerfect) {
        // Ground truth whenever the marker would be in the image; no rendering.
        const Pose X_CO = world.X_WC().inverse() * world.X_WO();
        const Vec3 p = X_CO.translation();
        bool visible = p.z() > 0.1 && X_CO.linear().col(2).dot(-p) > 0;
        if (visible)
          for (const auto& c : vision::marker_corners_O(wc.marker_side_m)) {
            const Vec2 uv = vision::project_point_px(camera, X_CO * c);
            visible = visible && uv.x() >= 0 && uv.y() >= 0 && uv.x() <= camera.width - 1 && uv.y() <= camera.height - 1;
          }
        world.skip_camera_frame();
        if (visible) {
          ++r.frames_found;
          // Exact: the detector's own floor as its uncertainty.
          const Mat6 floor = vision::square_pose_covariance_floor(X_CO, wc.marker_side_m, camera.fx, camera.fy);
          control_client::observe(behaviour, safety, description, {world.time(), X_CO, ++sequence},
                                  {std::sqrt(floor.topLeftCorner<3, 3>().trace()),
                                   std::sqrt(floor.bottomRightCorner<3, 3>().trace())});
        }
      } else {
        const CameraImage img = world.render_camera();
        vision::detect_marker(img.bgr, vision_camera, detector, workspace, detection);
        // The observation's wire form and the control client's check, as over TCP.
        v1::MarkerObservation obs;
        proto::to_proto(detection, wc.marker_side_m, obs);
        obs.set_frame_sequence(++sequence);
        obs.set_capture_time_ns(1);
        obs.set_publish_time_ns(1);
        obs.set_source_time_s(img.t_s);
        if (control_client::usable_for_control(obs) && proto::validate(obs).empty()) {
          r.frames_found += obs.status() == v1::FOUND;
          if (spec.latency.drop_probability > 0 && unit(latency_rng) < spec.latency.drop_probability) {
            ++r.observations_dropped;
          } else {
            const double d = spec.latency.mean_s > 0 || spec.latency.jitter_s > 0 ? std::max(0.0, delay(latency_rng)) : 0.0;
            last_delivery_s = std::max(last_delivery_s, img.t_s + d);
            in_flight.push_back({last_delivery_s, img.t_s, std::move(obs)});
          }
        }
      }
    }
    deliver_due();
    safety.check(world.time());
    behaviour.tick(world.time());
    const std::string state = control_client::to_string(behaviour.state());
    if (state != reported) {
      reported = state;
      world.report_behaviour(state, behaviour.reason(), behaviour.finished());
    }
  }
  r.mean_delay_s = r.observations_delivered ? delay_sum_s / static_cast<double>(r.observations_delivered) : 0.0;
  r.outcome = *world.outcome();
  r.final_state = control_client::to_string(behaviour.state());
  r.decoys_found = behaviour.decoys_found();
  r.behaviour_claimed_grasp = behaviour.state() == control_client::BehaviourState::kDone;
  r.sim_time_s = world.time();
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

WorldConfig trial_world(std::uint64_t seed, int index, double camera_fps) {
  std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(index));
  std::uniform_real_distribution<double> U(0.0, 1.0);
  WorldConfig w;
  w.placement.distance_m = 0.5 + 2.0 * U(rng);
  w.placement.bearing_rad = control::deg2rad(-40.0 + 80.0 * U(rng));
  w.placement.yaw_rad = control::deg2rad(-30.0 + 60.0 * U(rng));
  w.noise_sigma = 1.0 + 3.0 * U(rng);
  w.exposure_gain = 0.7 + 0.6 * U(rng);
  w.exposure_drift = 0.1 * U(rng);
  w.blur_sigma_px = 0.4 + 0.6 * U(rng);
  w.camera_fps = camera_fps;
  w.seed = seed * 7919ULL + static_cast<std::uint64_t>(index);
  return w;
}

}  // namespace vgrasp::sim

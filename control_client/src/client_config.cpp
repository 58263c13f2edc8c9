// Loader of config/control_client.yaml (see client_config.hpp).
#include "vgrasp/control_client/client_config.hpp"

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace vgrasp::control_client {

const char* to_string(WalkMode m) { return m == WalkMode::kSingleStep ? "single_step" : "continuous"; }
const char* to_string(GeneratorKind g) { return g == GeneratorKind::kPreview ? "preview" : "fourier"; }

control::WalkingParams WalkConfig::walking_params(double com_height_m, double gravity_m_s2) const {
  control::WalkingParams p;
  p.com_height_m = com_height_m;
  p.gravity_m_s2 = gravity_m_s2;
  p.step_length_m = max_step_m;
  p.foot_lateral_m = foot_lateral_m;
  p.step_period_s = step_period_s;
  p.double_support_s = double_support_s;
  p.zmp_forward_m = zmp_forward_m;
  p.step_height_m = step_height_m;
  return p;
}

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& what) {
  throw std::runtime_error(fmt::format("{}: {}: {}", source, key, what));
}

std::string show(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

/// One section's readers: key -> function(node, full key). Unknown keys are errors.
using Readers = std::map<std::string, std::function<void(const YAML::Node&, const std::string&)>>;

struct Parser {
  std::string source;

  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(source, key, fmt::format("expected a number, got '{}'", show(n)));
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) throw YAML::Exception(YAML::Mark(), "");
      return v;
    } catch (const YAML::Exception&) {
      fail(source, key, fmt::format("expected a number, got '{}'", show(n)));
    }
  }
  double positive(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v > 0)) fail(source, key, fmt::format("expected a number > 0, got {}", show(n)));
    return v;
  }
  double non_negative(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v >= 0)) fail(source, key, fmt::format("expected a number >= 0, got {}", show(n)));
    return v;
  }
  bool boolean(const YAML::Node& n, const std::string& key) const {
    try {
      if (n.IsScalar()) return n.as<bool>();
    } catch (const YAML::Exception&) {
    }
    fail(source, key, fmt::format("expected true or false, got '{}'", show(n)));
  }
  int integer(const YAML::Node& n, const std::string& key, int min) const {
    try {
      if (n.IsScalar()) {
        const int v = n.as<int>();
        if (v >= min) return v;
      }
    } catch (const YAML::Exception&) {
    }
    fail(source, key, fmt::format("expected an integer >= {}, got '{}'", min, show(n)));
  }
  std::string choice(const YAML::Node& n, const std::string& key, std::initializer_list<const char*> options) const {
    std::string list;
    for (const char* o : options) {
      if (n.IsScalar() && n.Scalar() == o) return o;
      list += list.empty() ? std::string(o) : std::string(" | ") + o;
    }
    fail(source, key, fmt::format("expected one of {}, got '{}'", list, show(n)));
  }
  Vec3 vec3(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(source, key, fmt::format("expected [x, y, z], got '{}'", show(n)));
    return Vec3(number(n[0], key + "[0]"), number(n[1], key + "[1]"), number(n[2], key + "[2]"));
  }
  void section(const YAML::Node& n, const std::string& prefix, const Readers& readers) const {
    if (!n.IsMap()) fail(source, prefix.empty() ? "(top level)" : prefix, fmt::format("expected a map of keys, got '{}'", show(n)));
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      const std::string full = prefix.empty() ? k : prefix + "." + k;
      const auto it = readers.find(k);
      if (it == readers.end()) {
        std::string known;
        for (const auto& [name, _] : readers) known += (known.empty() ? "" : ", ") + name;
        fail(source, full, fmt::format("unknown key (known here: {})", known));
      }
      it->second(kv.second, full);
    }
  }
};

}  // namespace

void ClientConfig::validate(const std::string& source) const {
  const auto need = [&](bool ok, const char* key, double v, const char* what) {
    if (!ok) fail(source, key, fmt::format("expected {}, got {}", what, v));
  };
  if (const std::string e = safety.validate(); !e.empty()) fail(source, "safety." + e.substr(0, e.find(':')), e.substr(e.find(':') + 2));
  need(safety.max_step_length_m >= walk.max_step_m, "safety.max_step_length_m", safety.max_step_length_m,
       "a number >= walking.max_step_m (the safety layer would refuse every full step)");
  need(safety.max_back_step_m >= walk.max_back_step_m, "safety.max_back_step_m", safety.max_back_step_m,
       "a number >= walking.max_back_step_m (the safety layer would refuse the behaviour's back steps)");
  need(safety.max_side_step_m >= walk.max_side_step_m, "safety.max_side_step_m", safety.max_side_step_m,
       "a number >= walking.max_side_step_m (the safety layer would refuse the behaviour's side steps)");
  need(gaze.lambda_per_s > 0, "gaze.lambda_per_s", gaze.lambda_per_s, "a number > 0");
  need(gaze.default_depth_m > 0, "gaze.default_depth_m", gaze.default_depth_m, "a number > 0");
  need(walk.max_step_m > 0 && walk.max_step_m <= 0.3, "walking.max_step_m", walk.max_step_m, "a number in (0, 0.3]");
  need(walk.min_step_m >= 0 && walk.min_step_m < walk.max_step_m, "walking.min_step_m", walk.min_step_m,
       "a number in [0, walking.max_step_m)");
  need(walk.min_turn_radius_m > 0, "walking.min_turn_radius_m", walk.min_turn_radius_m, "a number > 0");
  need(walk.double_support_s < walk.step_period_s, "walking.double_support_s", walk.double_support_s,
       "a number < walking.step_period_s");
  need(grasp.stand_x_m > 0, "grasp.stand_x_m", grasp.stand_x_m, "a number > 0");
  need(behaviour.tick_hz >= 10 && behaviour.tick_hz <= 2000, "behaviour.tick_hz", behaviour.tick_hz,
       "a number in [10, 2000]");
  if (!(behaviour.target_max_height_m > behaviour.target_min_height_m ||
        (behaviour.target_max_height_m == 0 && behaviour.target_min_height_m == 0)))
    fail(source, "behaviour.target_min_height_m",
         fmt::format("expected a number below behaviour.target_max_height_m, got {} and {} (both 0 turn the height "
                     "check off)", behaviour.target_min_height_m, behaviour.target_max_height_m));
  need(grasp.squeeze_m < box.width_m, "grasp.squeeze_m", grasp.squeeze_m, "a number < box.width_m");
  need(box.width_m + grasp.options.finger_clearance_m <= 0.080, "box.width_m", box.width_m,
       "a box that fits the gripper (width + grasp.finger_clearance_m <= 0.080 m)");
  try {
    gaze.validate();
    walk.walking_params(0.7, 9.81).validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format("{}: {}", source, e.what()));
  }
}

ClientConfig parse_client_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}: not valid YAML: {}", source, e.what()));
  }
  ClientConfig c;
  if (root.IsNull()) return c;
  const Parser p{source};
  using N = const YAML::Node&;
  using K = const std::string&;
  const auto deg = [&](N n, K k, double& out) { out = control::deg2rad(p.number(n, k)); };
  const auto deg_nonneg = [&](N n, K k, double& out) { out = control::deg2rad(p.non_negative(n, k)); };

  Readers gaze{
      {"mode", [&](N n, K k) { c.gaze.mode = p.choice(n, k, {"full", "thesis"}) == std::string("full") ? control::GazeMode::kFullInteraction : control::GazeMode::kThesis; }},
      {"lambda_per_s", [&](N n, K k) { c.gaze.lambda_per_s = p.positive(n, k); }},
      {"feed_forward", [&](N n, K k) { c.gaze.feed_forward = p.boolean(n, k); }},
      {"default_depth_m", [&](N n, K k) { c.gaze.default_depth_m = p.positive(n, k); }},
      {"limit_margin_deg", [&](N n, K k) { deg_nonneg(n, k, c.gaze.limit_margin_rad); }},
  };
  Readers search{
      {"pan_amplitude_deg", [&](N n, K k) { deg_nonneg(n, k, c.search.pan_amplitude_rad); }},
      {"pan_speed_deg_s", [&](N n, K k) { c.search.pan_speed_rad_s = control::deg2rad(p.positive(n, k)); }},
      {"tilt_deg", [&](N n, K k) { deg(n, k, c.search.tilt_rad); }},
      {"timeout_s", [&](N n, K k) { c.search.timeout_s = p.positive(n, k); }},
      {"survey", [&](N n, K k) { c.search.survey = p.boolean(n, k); }},
      {"survey_tilt_speed_deg_s", [&](N n, K k) { c.search.survey_tilt_speed_rad_s = control::deg2rad(p.positive(n, k)); }},
      {"survey_return_timeout_s", [&](N n, K k) { c.search.survey_return_timeout_s = p.positive(n, k); }},
  };
  Readers walking{
      {"mode", [&](N n, K k) { c.walk.mode = p.choice(n, k, {"single_step", "continuous"}) == std::string("single_step") ? WalkMode::kSingleStep : WalkMode::kContinuous; }},
      {"generator", [&](N n, K k) { c.walk.generator = p.choice(n, k, {"preview", "fourier"}) == std::string("preview") ? GeneratorKind::kPreview : GeneratorKind::kFourier; }},
      {"max_step_m", [&](N n, K k) { c.walk.max_step_m = p.positive(n, k); }},
      {"min_step_m", [&](N n, K k) { c.walk.min_step_m = p.non_negative(n, k); }},
      {"min_turn_radius_m", [&](N n, K k) { c.walk.min_turn_radius_m = p.positive(n, k); }},
      {"max_back_step_m", [&](N n, K k) { c.walk.max_back_step_m = p.non_negative(n, k); }},
      {"max_side_step_m", [&](N n, K k) { c.walk.max_side_step_m = p.non_negative(n, k); }},
      {"max_fine_steps", [&](N n, K k) { c.walk.max_fine_steps = p.integer(n, k, 0); }},
      {"fine_zone_m", [&](N n, K k) { c.walk.fine_zone_m = p.non_negative(n, k); }},
      {"step_period_s", [&](N n, K k) { c.walk.step_period_s = p.positive(n, k); }},
      {"double_support_s", [&](N n, K k) { c.walk.double_support_s = p.non_negative(n, k); }},
      {"step_height_m", [&](N n, K k) { c.walk.step_height_m = p.non_negative(n, k); }},
      {"foot_lateral_m", [&](N n, K k) { c.walk.foot_lateral_m = p.positive(n, k); }},
      {"zmp_forward_m", [&](N n, K k) { c.walk.zmp_forward_m = p.non_negative(n, k); }},
      {"max_steps", [&](N n, K k) { c.walk.max_steps = p.integer(n, k, 1); }},
      {"normal_trust_near_m", [&](N n, K k) { c.walk.normal_trust_near_m = p.non_negative(n, k); }},
      {"normal_trust_far_m", [&](N n, K k) { c.walk.normal_trust_far_m = p.non_negative(n, k); }},
      {"min_face_distance_m", [&](N n, K k) { c.walk.min_face_distance_m = p.non_negative(n, k); }},
      {"table_half_width_m", [&](N n, K k) { c.walk.table_half_width_m = p.non_negative(n, k); }},
  };
  Readers grasp{
      {"approach", [&](N n, K k) { c.grasp.options.approach = p.choice(n, k, {"front", "top"}) == std::string("front") ? control::GraspApproach::kFront : control::GraspApproach::kTop; }},
      {"pregrasp_distance_m", [&](N n, K k) { c.grasp.options.pregrasp_distance_m = p.non_negative(n, k); }},
      {"finger_clearance_m", [&](N n, K k) { c.grasp.options.finger_clearance_m = p.non_negative(n, k); }},
      {"limit_margin_deg", [&](N n, K k) { deg_nonneg(n, k, c.grasp.options.limit_margin_rad); }},
      {"stand_x_m", [&](N n, K k) { c.grasp.stand_x_m = p.number(n, k); }},
      {"stand_y_m", [&](N n, K k) { c.grasp.stand_y_m = p.number(n, k); }},
      {"arrive_tol_m", [&](N n, K k) { c.grasp.arrive_tol_m = p.positive(n, k); }},
      {"arrive_tol_deg", [&](N n, K k) { c.grasp.arrive_tol_rad = control::deg2rad(p.positive(n, k)); }},
      {"arm_tol_deg", [&](N n, K k) { c.grasp.arm_tol_rad = control::deg2rad(p.positive(n, k)); }},
      {"position_tol_m", [&](N n, K k) { c.grasp.position_tol_m = p.positive(n, k); }},
      {"squeeze_m", [&](N n, K k) { c.grasp.squeeze_m = p.non_negative(n, k); }},
      {"grip_tol_m", [&](N n, K k) { c.grasp.grip_tol_m = p.positive(n, k); }},
      {"lift_height_m", [&](N n, K k) { c.grasp.lift_height_m = p.non_negative(n, k); }},
      {"table_clearance_m", [&](N n, K k) { c.grasp.table_clearance_m = p.non_negative(n, k); }},
      {"box_clearance_m", [&](N n, K k) { c.grasp.box_clearance_m = p.non_negative(n, k); }},
      {"finger_length_m", [&](N n, K k) { c.grasp.finger_length_m = p.non_negative(n, k); }},
      {"phase_timeout_s", [&](N n, K k) { c.grasp.phase_timeout_s = p.positive(n, k); }},
  };
  Readers behaviour{
      {"tick_hz", [&](N n, K k) { c.behaviour.tick_hz = p.positive(n, k); }},
      {"settle_s", [&](N n, K k) { c.behaviour.settle_s = p.non_negative(n, k); }},
      {"observations_per_decision", [&](N n, K k) { c.behaviour.observations_per_decision = p.integer(n, k, 1); }},
      {"freshness_s", [&](N n, K k) { c.behaviour.freshness_s = p.positive(n, k); }},
      {"centred_tol", [&](N n, K k) { c.behaviour.centred_tol = p.positive(n, k); }},
      {"track_max_s", [&](N n, K k) { c.behaviour.track_max_s = p.positive(n, k); }},
      {"jump_gate_m", [&](N n, K k) { c.behaviour.jump_gate_m = p.positive(n, k); }},
      {"jump_reset_s", [&](N n, K k) { c.behaviour.jump_reset_s = p.positive(n, k); }},
      {"jump_reset_after_walking", [&](N n, K k) { c.behaviour.jump_reset_after_walking = p.boolean(n, k); }},
      {"scale_min_spread_m", [&](N n, K k) { c.behaviour.scale_min_spread_m = p.positive(n, k); }},
      {"scale_tolerance", [&](N n, K k) { c.behaviour.scale_tolerance = p.non_negative(n, k); }},
      {"target_min_height_m", [&](N n, K k) { c.behaviour.target_min_height_m = p.non_negative(n, k); }},
      {"target_max_height_m", [&](N n, K k) { c.behaviour.target_max_height_m = p.non_negative(n, k); }},
  };
  Readers safety{
      {"joint_margin_deg", [&](N n, K k) { c.safety.joint_margin_rad = control::deg2rad(p.non_negative(n, k)); }},
      {"max_step_length_m", [&](N n, K k) { c.safety.max_step_length_m = p.positive(n, k); }},
      {"max_back_step_m", [&](N n, K k) { c.safety.max_back_step_m = p.non_negative(n, k); }},
      {"max_side_step_m", [&](N n, K k) { c.safety.max_side_step_m = p.non_negative(n, k); }},
      {"min_turn_radius_m", [&](N n, K k) { c.safety.min_turn_radius_m = p.non_negative(n, k); }},
      {"pose_freshness_s", [&](N n, K k) { c.safety.pose_freshness_s = p.positive(n, k); }},
      {"max_position_sigma_m", [&](N n, K k) { c.safety.max_position_sigma_m = p.positive(n, k); }},
      {"max_object_speed_m_s", [&](N n, K k) { c.safety.max_object_speed_m_s = p.positive(n, k); }},
      {"max_object_turn_rate_deg_s",
       [&](N n, K k) { c.safety.max_object_turn_rate_rad_s = control::deg2rad(p.positive(n, k)); }},
      {"motion_noise_sigmas", [&](N n, K k) { c.safety.motion_noise_sigmas = p.non_negative(n, k); }},
      {"motion_window_s", [&](N n, K k) { c.safety.motion_window_s = p.positive(n, k); }},
      {"max_clock_lead_s", [&](N n, K k) { c.safety.max_clock_lead_s = p.non_negative(n, k); }},
      {"min_position_sigma_m", [&](N n, K k) { c.safety.min_position_sigma_m = p.non_negative(n, k); }},
      {"min_rotation_sigma_deg",
       [&](N n, K k) { c.safety.min_rotation_sigma_rad = control::deg2rad(p.non_negative(n, k)); }},
      {"jump_settle_observations", [&](N n, K k) { c.safety.jump_settle_observations = p.integer(n, k, 1); }},
      {"grasp_arm_tolerance_deg", [&](N n, K k) { c.safety.grasp_arm_tolerance_rad = control::deg2rad(p.positive(n, k)); }},
      {"fall_max_tilt_deg", [&](N n, K k) { c.safety.fall.max_tilt_rad = control::deg2rad(p.positive(n, k)); }},
      {"fall_onset_tilt_deg", [&](N n, K k) { c.safety.fall.onset_tilt_rad = control::deg2rad(p.positive(n, k)); }},
      {"fall_onset_rate_deg_s", [&](N n, K k) { c.safety.fall.onset_rate_rad_s = control::deg2rad(p.positive(n, k)); }},
  };
  Readers box{
      {"width_m", [&](N n, K k) { c.box.width_m = p.positive(n, k); }},
      {"height_m", [&](N n, K k) { c.box.height_m = p.positive(n, k); }},
      {"depth_m", [&](N n, K k) { c.box.depth_m = p.positive(n, k); }},
  };
  Readers marker{
      {"p_OF_face_m", [&](N n, K k) { c.p_OF_face = p.vec3(n, k); }},
  };
  const Readers top{
      {"gaze", [&](N n, K k) { p.section(n, k, gaze); }},
      {"search", [&](N n, K k) { p.section(n, k, search); }},
      {"walking", [&](N n, K k) { p.section(n, k, walking); }},
      {"grasp", [&](N n, K k) { p.section(n, k, grasp); }},
      {"behaviour", [&](N n, K k) { p.section(n, k, behaviour); }},
      {"safety", [&](N n, K k) { p.section(n, k, safety); }},
      {"box", [&](N n, K k) { p.section(n, k, box); }},
      {"marker", [&](N n, K k) { p.section(n, k, marker); }},
  };
  p.section(root, "", top);
  c.validate(source);
  return c;
}

ClientConfig load_client_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open the control client configuration", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_client_config(ss.str(), path);
}

}  // namespace vgrasp::control_client

#include "vgrasp/vision_server/model_answer.hpp"

#include <chrono>
#include <map>

#include <Eigen/Geometry>

#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/scene_export.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/stereo/modelling.hpp"

namespace vgrasp::vision_server {
v1::Envelope model_error(std::uint64_t id, v1::ErrorCode code, const std::string& msg) {
  v1::Envelope e;
  e.mutable_error()->set_code(code);
  e.mutable_error()->set_message("ModelRequest: " + msg);
  e.mutable_error()->set_request_id(id);
  return e;
}

namespace {

void fill(const std::vector<std::pair<std::string, double>>& in,
          google::protobuf::RepeatedPtrField<v1::NamedValue>* out) {
  for (const auto& [k, v] : in) {
    auto* nv = out->Add();
    nv->set_name(k);
    nv->set_value(v);
  }
}

}  // namespace

v1::Envelope answer_model_request(const v1::ModelRequest& req, const std::optional<stereo::StereoRig>& default_rig,
                                  const io::ImageLimits& limits) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t id = req.request_id();
  if (const std::string e = proto::validate(req); !e.empty()) return model_error(id, v1::INVALID_ARGUMENT, e);
  stereo::OperatorScript script;
  try {
    script = io::parse_operator_script(req.operator_script_yaml(), "operator_script_yaml");
  } catch (const std::exception& e) {
    return model_error(id, v1::INVALID_ARGUMENT, e.what());
  }
  std::map<std::string, std::string> files;
  for (const auto& f : req.files()) files[f.name()] = f.content();
  std::optional<stereo::StereoRig> rig;
  if (auto it = files.find(script.calibration); it != files.end()) {
    try {
      rig = io::parse_stereo_calibration(it->second, "files['" + script.calibration + "']");
    } catch (const std::exception& e) {
      return model_error(id, v1::INVALID_ARGUMENT, e.what());
    }
  } else if (default_rig) {
    rig = default_rig;
  } else {
    return model_error(id, v1::NOT_AVAILABLE,
                       "the request does not carry '" + script.calibration +
                           "' and this server has no --stereo-calibration");
  }
  std::vector<stereo::ViewImages> images;
  try {
    images = io::decode_view_images(script, files, limits);
  } catch (const io::LimitExceeded& e) {
    return model_error(id, v1::RESOURCE_EXHAUSTED, e.what());
  }
  files.clear();
  const stereo::Scene scene = stereo::build_scene(script, images, *rig);
  v1::Envelope out;
  v1::ModelResult& r = *out.mutable_model_result();
  r.set_request_id(id);
  for (const auto& o : scene.objects) {
    auto* mo = r.add_objects();
    mo->set_name(o.name);
    mo->set_type(stereo::to_string(o.type));
    mo->set_ok(o.ok);
    mo->set_error(o.error);
    for (const auto& v : o.seen_in_views) mo->add_seen_in_views(v);
    for (const auto& p : o.primitives) {
      auto* mp = mo->add_primitives();
      mp->set_name(p.name);
      mp->set_kind(stereo::primitive_kind(p));
      proto::to_proto(p.X_WO(), *mp->mutable_x_scene_object());
      fill(p.dimensions_m, mp->mutable_dimensions_m());
      fill(p.residuals, mp->mutable_residuals());
    }
  }
  for (const auto& e : scene.errors) r.add_errors(e);
  r.set_scene_json(io::scene_to_json(scene, *rig).dump());
  r.set_scene_glb(io::glb_bytes(scene.name, stereo::scene_meshes(scene), io::viewer_rotation(*rig)));
  r.set_compute_time_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return out;
}

}  // namespace vgrasp::vision_server

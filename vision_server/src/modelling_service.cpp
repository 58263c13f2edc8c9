#include "vgrasp/vision_server/modelling_service.hpp"

#include <chrono>
#include <map>

#include <Eigen/Geometry>

#include "vgrasp/io/log.hpp"
#include "vgrasp/io/model_inputs.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/scene_export.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/stereo/modelling.hpp"

namespace vgrasp::vision_server {
namespace {

v1::Envelope error_reply(std::uint64_t id, v1::ErrorCode code, const std::string& msg) {
  v1::Envelope e;
  e.mutable_error()->set_code(code);
  e.mutable_error()->set_message("ModelRequest: " + msg);
  e.mutable_error()->set_request_id(id);
  return e;
}

void fill(const std::vector<std::pair<std::string, double>>& in,
          google::protobuf::RepeatedPtrField<v1::NamedValue>* out) {
  for (const auto& [k, v] : in) {
    auto* nv = out->Add();
    nv->set_name(k);
    nv->set_value(v);
  }
}

}  // namespace

ModellingService::ModellingService(net::asio::io_context& io, std::optional<stereo::StereoRig> default_rig,
                                   std::size_t max_pending)
    : io_(io), default_rig_(std::move(default_rig)), max_pending_(max_pending), worker_([this] { worker_loop(); }) {}

ModellingService::~ModellingService() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  worker_.join();
}

void ModellingService::submit(const net::Session::Ptr& session, const v1::ModelRequest& request) {
  if (const std::string e = proto::validate(request); !e.empty()) {
    log::warn("client {}: ModelRequest rejected: {}", session->peer(), e);
    session->send(error_reply(request.request_id(), v1::INVALID_ARGUMENT, e));
    return;
  }
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= max_pending_) {
      session->send(error_reply(request.request_id(), v1::NOT_AVAILABLE,
                                "busy: " + std::to_string(queue_.size()) + " requests already waiting"));
      return;
    }
    queue_.push_back(Job{session, request});
  }
  cv_.notify_one();
}

void ModellingService::worker_loop() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    v1::Envelope reply;
    try {
      reply = answer(job.request, default_rig_);
    } catch (const std::exception& e) {  // never let a request take the server down
      reply = error_reply(job.request.request_id(), v1::INTERNAL, e.what());
    }
    net::asio::post(io_, [session = job.session, reply = std::move(reply)] {
      if (auto s = session.lock()) s->send(reply);
    });
  }
}

v1::Envelope ModellingService::answer(const v1::ModelRequest& req, const std::optional<stereo::StereoRig>& default_rig) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t id = req.request_id();
  if (const std::string e = proto::validate(req); !e.empty()) return error_reply(id, v1::INVALID_ARGUMENT, e);
  stereo::OperatorScript script;
  try {
    script = io::parse_operator_script(req.operator_script_yaml(), "operator_script_yaml");
  } catch (const std::exception& e) {
    return error_reply(id, v1::INVALID_ARGUMENT, e.what());
  }
  std::map<std::string, std::string> files;
  for (const auto& f : req.files()) files[f.name()] = f.content();
  std::optional<stereo::StereoRig> rig;
  if (auto it = files.find(script.calibration); it != files.end()) {
    try {
      rig = io::parse_stereo_calibration(it->second, "files['" + script.calibration + "']");
    } catch (const std::exception& e) {
      return error_reply(id, v1::INVALID_ARGUMENT, e.what());
    }
  } else if (default_rig) {
    rig = default_rig;
  } else {
    return error_reply(id, v1::NOT_AVAILABLE,
                       "the request does not carry '" + script.calibration +
                           "' and this server has no --stereo-calibration");
  }
  const auto images = io::decode_view_images(script, files);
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
  r.set_compute_time_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return out;
}

}  // namespace vgrasp::vision_server

#include "vgrasp/vision_server/modelling_service.hpp"

#include "vgrasp/io/log.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision_server/model_answer.hpp"

namespace vgrasp::vision_server {

ModellingService::ModellingService(net::asio::io_context& io, std::optional<stereo::StereoRig> default_rig,
                                   std::size_t max_pending, io::ImageLimits limits)
    : io_(io),
      default_rig_(std::move(default_rig)),
      max_pending_(max_pending),
      limits_(limits),
      worker_([this] { worker_loop(); }) {}

ModellingService::~ModellingService() {
  *alive_ = false;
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
    session->send(model_error(request.request_id(), v1::INVALID_ARGUMENT, e));
    return;
  }
  if (busy_.count(session)) {
    log::warn("client {}: ModelRequest refused: its previous request is still being answered", session->peer());
    session->send(model_error(request.request_id(), v1::RESOURCE_EXHAUSTED,
                              "one request at a time per client: the previous one is still being answered"));
    return;
  }
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= max_pending_) {
      session->send(model_error(request.request_id(), v1::RESOURCE_EXHAUSTED,
                                "busy: " + std::to_string(queue_.size()) + " requests already waiting (limit " +
                                    std::to_string(max_pending_) + ")"));
      return;
    }
    queue_.push_back(Job{session, request});
  }
  busy_.insert(session);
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
      reply = answer(job.request, default_rig_, limits_);
    } catch (const std::exception& e) {  // never let a request take the server down
      reply = model_error(job.request.request_id(), v1::INTERNAL, e.what());
    }
    job.request.Clear();  // the request's bytes go now, not when the reply is sent
    net::asio::post(io_, [this, alive = alive_, session = job.session, reply = std::move(reply)] {
      if (!*alive) return;
      busy_.erase(session);
      if (auto s = session.lock()) s->send(reply);
    });
  }
}

v1::Envelope ModellingService::answer(const v1::ModelRequest& req, const std::optional<stereo::StereoRig>& default_rig,
                                      const io::ImageLimits& limits) {
  return answer_model_request(req, default_rig, limits);
}

}  // namespace vgrasp::vision_server

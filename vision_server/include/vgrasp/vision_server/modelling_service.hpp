#pragma once
// The vision server's modelling service (issue 6; the paper's PC → workstation
// link): answers ModelRequest with ModelResult by running the same pipeline as
// `model run` (operator script → scene) on a worker thread of its own, so the
// marker stream is never blocked. One request is computed at a time and at most
// `max_pending` wait; beyond that a request gets Error NOT_AVAILABLE. Requests
// that cannot be used at all (validation, unreadable script or calibration) get
// Error INVALID_ARGUMENT naming the field; measurement failures are per object
// inside the ModelResult.
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "vgrasp/net/server.hpp"
#include "vgrasp/proto/codec.hpp"
#include "vgrasp/stereo/stereo_rig.hpp"

namespace vgrasp::vision_server {

class ModellingService {
 public:
  /// `default_rig`: the server's own stereo calibration, used when a request
  /// does not carry the file its script names.
  ModellingService(net::asio::io_context& io, std::optional<stereo::StereoRig> default_rig, std::size_t max_pending = 2);
  ~ModellingService();
  ModellingService(const ModellingService&) = delete;
  ModellingService& operator=(const ModellingService&) = delete;

  /// Call on the io thread. The reply is sent on the io thread later.
  void submit(const net::Session::Ptr& session, const v1::ModelRequest& request);

  /// The computation itself (no threads, no sockets): a ModelResult, or an
  /// Error envelope when the request is unusable.
  static v1::Envelope answer(const v1::ModelRequest& request, const std::optional<stereo::StereoRig>& default_rig);

 private:
  void worker_loop();
  struct Job {
    std::weak_ptr<net::Session> session;
    v1::ModelRequest request;
  };
  net::asio::io_context& io_;
  std::optional<stereo::StereoRig> default_rig_;
  std::size_t max_pending_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace vgrasp::vision_server

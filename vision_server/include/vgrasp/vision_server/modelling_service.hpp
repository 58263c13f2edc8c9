#pragma once
// The vision server's modelling service (issue 6; the paper's PC → workstation
// link): answers ModelRequest with ModelResult by running the same pipeline as
// `model run` (operator script → scene) on a worker thread of its own, so the
// marker stream is never blocked. Limits, each answered by an Error naming it:
//  * one request at a time per client (queued or running): Error RESOURCE_EXHAUSTED;
//  * one request is computed at a time and at most `max_pending` wait, over all
//    clients: Error RESOURCE_EXHAUSTED ("busy");
//  * images: PNG or JPEG only, views, distinct images, pixels per image and in all
//    (io::ImageLimits), checked from the image headers before anything is decoded;
//    each image is decoded once: Error RESOURCE_EXHAUSTED.
// Requests that cannot be used at all (validation, unreadable script or calibration)
// get Error INVALID_ARGUMENT naming the field; measurement failures are per object
// inside the ModelResult.
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "vgrasp/io/model_inputs.hpp"
#include "vgrasp/net/server.hpp"
#include "vgrasp/proto/codec.hpp"
#include "vgrasp/stereo/stereo_rig.hpp"

namespace vgrasp::vision_server {

class ModellingService {
 public:
  /// `default_rig`: the server's own stereo calibration, used when a request
  /// does not carry the file its script names.
  ModellingService(net::asio::io_context& io, std::optional<stereo::StereoRig> default_rig, std::size_t max_pending = 2,
                   io::ImageLimits limits = {});
  ~ModellingService();
  ModellingService(const ModellingService&) = delete;
  ModellingService& operator=(const ModellingService&) = delete;

  /// Call on the io thread. The reply is sent on the io thread later.
  void submit(const net::Session::Ptr& session, const v1::ModelRequest& request);

  /// The computation itself (no threads, no sockets): a ModelResult, or an
  /// Error envelope when the request is unusable.
  static v1::Envelope answer(const v1::ModelRequest& request, const std::optional<stereo::StereoRig>& default_rig,
                             const io::ImageLimits& limits = {});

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
  io::ImageLimits limits_;
  /// Clients with a request queued or running (io thread only; by owner, so a new
  /// session never inherits a closed one's entry).
  std::set<std::weak_ptr<net::Session>, std::owner_less<std::weak_ptr<net::Session>>> busy_;
  bool stopping_ = false;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);  ///< replies posted after destruction do nothing
  std::thread worker_;
};

}  // namespace vgrasp::vision_server

#pragma once
// Runs a real VisionServer (synthetic source) on an ephemeral loopback port on a
// background io thread, for the integration tests.

#include <future>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "vgrasp/vision_server/vision_server.hpp"

namespace vgrasp::testing {

class LiveServer {
 public:
  LiveServer() : LiveServer(defaults(60)) {}
  explicit LiveServer(vision_server::VisionServerOptions o) {
    server_ = std::make_unique<vision_server::VisionServer>(io_, o);
    server_->start();
    thread_ = std::thread([this] {
      auto guard = net::asio::make_work_guard(io_);
      io_.run();
    });
  }
  ~LiveServer() { shutdown(); }

  static vision_server::VisionServerOptions defaults(double fps) {
    vision_server::VisionServerOptions o;
    o.source = "synthetic";
    o.source_options.fps = fps;
    o.server.port = 0;
    o.server.session.heartbeat_period = std::chrono::milliseconds(200);
    return o;
  }

  std::uint16_t port() const { return server_->port(); }
  vision_server::VisionServer& server() { return *server_; }

  /// Runs `fn` on the io thread and waits for its result.
  template <typename F>
  auto on_io(F fn) {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto fut = task.get_future();
    net::asio::post(io_, [&task] { task(); });
    return fut.get();
  }

  void shutdown() {
    if (!thread_.joinable()) return;
    net::asio::post(io_, [this] {
      server_->stop();
      io_.stop();
    });
    thread_.join();
  }

 private:
  net::asio::io_context io_;
  std::unique_ptr<vision_server::VisionServer> server_;
  std::thread thread_;
};

}  // namespace vgrasp::testing

#pragma once
// The control client's VisionLink on its own io thread, recording its target-state
// transitions, for the loopback integration tests.
#include <chrono>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "vgrasp/control_client/vision_link.hpp"

namespace vgrasp::testing {

using control_client::TargetState;

// Runs the control client's VisionLink on its own io thread.
class LinkRunner {
 public:
  explicit LinkRunner(std::uint16_t port, std::chrono::milliseconds watchdog) {
    control_client::VisionLinkOptions o;
    o.client.server = {"127.0.0.1", port};
    o.watchdog = watchdog;
    link_ = std::make_unique<control_client::VisionLink>(
        io_, o,
        control_client::VisionLink::Handlers{{}, {}, [this](TargetState, TargetState to, const std::string&) {
                                               std::lock_guard lock(m_);
                                               states_.push_back({to, std::chrono::steady_clock::now()});
                                             }, {}});
    link_->start();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~LinkRunner() {
    net::asio::post(io_, [this] {
      link_->stop();
      io_.stop();
    });
    thread_.join();
  }
  // Waits until the link enters `s`; returns when it did (or nullopt).
  std::optional<std::chrono::steady_clock::time_point> wait_for(TargetState s, std::size_t after_index,
                                                                std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard lock(m_);
        for (std::size_t i = after_index; i < states_.size(); ++i)
          if (states_[i].first == s) return states_[i].second;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }
  std::size_t transitions() {
    std::lock_guard lock(m_);
    return states_.size();
  }
  std::uint64_t connections() { return stats().connections; }
  control_client::VisionLinkStats stats() {
    std::packaged_task<control_client::VisionLinkStats()> t([this] { return link_->stats(); });
    auto f = t.get_future();
    net::asio::post(io_, [&t] { t(); });
    return f.get();
  }

 private:
  net::asio::io_context io_;
  std::unique_ptr<control_client::VisionLink> link_;
  std::thread thread_;
  std::mutex m_;
  std::vector<std::pair<TargetState, std::chrono::steady_clock::time_point>> states_;
};

}  // namespace vgrasp::testing

#include <gtest/gtest.h>

#include "../support/server_fixture.hpp"
#include "vgrasp/control_client/vision_link.hpp"

namespace vgrasp::testing {
namespace {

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
  std::uint64_t connections() {
    std::packaged_task<std::uint64_t()> t([this] { return link_->stats().connections; });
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

TEST(ControlClientLink, LosesTargetWhenServerDiesAndResumesWhenItReturns) {
  const auto watchdog = std::chrono::milliseconds(300);
  auto server = std::make_unique<LiveServer>();
  const std::uint16_t port = server->port();
  LinkRunner link(port, watchdog);
  ASSERT_TRUE(link.wait_for(TargetState::kFound, 0, std::chrono::seconds(5)));

  const std::size_t mark = link.transitions();
  const auto killed = std::chrono::steady_clock::now();
  server.reset();  // the server goes away
  auto lost = link.wait_for(TargetState::kLost, mark, std::chrono::seconds(3));
  ASSERT_TRUE(lost);
  EXPECT_LE(*lost - killed, watchdog + std::chrono::milliseconds(200));

  // Back on the same port: the client reconnects (backoff ≤ 500 ms) and finds the target again.
  auto options = LiveServer::defaults(60);
  options.server.port = port;
  const std::size_t mark2 = link.transitions();
  const auto restarted = std::chrono::steady_clock::now();
  server = std::make_unique<LiveServer>(options);
  auto found = link.wait_for(TargetState::kFound, mark2, std::chrono::seconds(5));
  ASSERT_TRUE(found);
  EXPECT_LE(*found - restarted, std::chrono::milliseconds(1500));
  EXPECT_EQ(link.connections(), 2u);
}

TEST(ControlClientLink, RetriesUntilTheServerComesUp) {
  // Find a free port, then start the client before the server exists.
  std::uint16_t port;
  {
    LiveServer probe;
    port = probe.port();
  }
  LinkRunner link(port, std::chrono::milliseconds(300));
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  auto options = LiveServer::defaults(60);
  options.server.port = port;
  LiveServer server(options);
  EXPECT_TRUE(link.wait_for(TargetState::kFound, 0, std::chrono::seconds(5)));
}

}  // namespace
}  // namespace vgrasp::testing

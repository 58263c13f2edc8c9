#include <gtest/gtest.h>

#include "../support/link_runner.hpp"
#include "../support/server_fixture.hpp"

namespace vgrasp::testing {
namespace {

using control_client::TargetState;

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

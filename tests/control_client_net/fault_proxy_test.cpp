// The control client's vision link through a fault-injecting proxy (issue 7):
// fragmentation, latency and jitter are invisible; connections reset in the
// middle of a message are never turned into a (partial) observation and are
// reconnected; a server that comes back is found again within a second.
#include <gtest/gtest.h>

#include "../support/fault_proxy.hpp"
#include "../support/link_runner.hpp"
#include "../support/server_fixture.hpp"

namespace vgrasp::testing {
namespace {

constexpr auto kWatchdog = std::chrono::milliseconds(500);

// Waits (bounded) until `pred` holds, polling; false on timeout.
template <typename P>
bool eventually(P pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

TEST(FaultProxy, FragmentationLatencyAndJitterAreInvisible) {
  LiveServer server;
  FaultOptions f;
  f.chunk_max = 3;  // every message arrives in pieces of 1–3 bytes
  f.delay = std::chrono::microseconds(300);
  f.jitter = std::chrono::microseconds(300);
  FaultProxy proxy(server.port(), f);
  LinkRunner link(proxy.port(), kWatchdog);
  ASSERT_TRUE(link.wait_for(TargetState::kFound, 0, std::chrono::seconds(5)));
  ASSERT_TRUE(eventually([&] { return link.stats().observations >= 20; }, std::chrono::seconds(20)));
  const auto s = link.stats();
  EXPECT_EQ(s.invalid, 0u);
  EXPECT_EQ(s.out_of_order, 0u);
  EXPECT_EQ(s.connections, 1u) << "fragmentation must not look like a broken connection";
  EXPECT_EQ(s.watchdog_trips, 0u);
}

TEST(FaultProxy, ResetsInTheMiddleOfMessagesNeverDeliverAPartialOne) {
  LiveServer server;
  FaultOptions f;
  f.chunk_max = 700;
  f.cut_min = 300;  // the Hello and CameraInfo are ~150 bytes; observations ~500: cuts land mid-message
  f.cut_max = 4000;
  FaultProxy proxy(server.port(), f);
  LinkRunner link(proxy.port(), kWatchdog);
  ASSERT_TRUE(eventually([&] { return proxy.cuts() >= 6; }, std::chrono::seconds(30)));
  const auto s = link.stats();
  EXPECT_GE(s.connections, 5u) << "the link reconnects after every reset";
  EXPECT_GT(s.observations, 0u);
  EXPECT_EQ(s.invalid, 0u) << "a cut message must never reach validation as a message";
  EXPECT_EQ(s.out_of_order, 0u);
  // Faults off: the stream is whole again and stays up.
  proxy.set_cut(0, 0);
  ASSERT_TRUE(link.wait_for(TargetState::kFound, 0, std::chrono::seconds(5)));
  const auto before = link.stats().observations;
  ASSERT_TRUE(eventually([&] { return link.stats().observations >= before + 20; }, std::chrono::seconds(10)));
}

TEST(FaultProxy, AServerThatComesBackIsFoundWithinASecond) {
  LiveServer server;
  FaultProxy proxy(server.port(), FaultOptions{});
  LinkRunner link(proxy.port(), kWatchdog);
  ASSERT_TRUE(link.wait_for(TargetState::kFound, 0, std::chrono::seconds(5)));
  // "Down": every connection is accepted and closed at once; the live one is cut.
  // The mark is taken before the cut: the link may see it before we look.
  const std::size_t mark = link.transitions();
  proxy.set_refuse(true);
  proxy.drop_connections();
  ASSERT_TRUE(link.wait_for(TargetState::kLost, mark, std::chrono::seconds(3)));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the injected outage
  const std::size_t mark2 = link.transitions();
  const auto back = std::chrono::steady_clock::now();
  proxy.set_refuse(false);
  const auto found = link.wait_for(TargetState::kFound, mark2, std::chrono::seconds(5));
  ASSERT_TRUE(found);
  EXPECT_LE(*found - back, std::chrono::milliseconds(1000));
}

}  // namespace
}  // namespace vgrasp::testing

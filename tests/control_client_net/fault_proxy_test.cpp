// The control client's vision link through a fault-injecting proxy: fragmentation,
// latency and jitter are invisible; connections reset in the middle of a message are
// never turned into a (partial) observation and are reconnected; a server that comes
// back is found again within a second; one that vanished without closing its socket
// (half-open TCP) is noticed by the silence timeout and reconnected.
#include <cstdio>

#include <gtest/gtest.h>

#include "../support/fault_proxy.hpp"
#include "../support/link_runner.hpp"
#include "../support/server_fixture.hpp"

namespace vgrasp::testing {
namespace {

using namespace std::chrono_literals;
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

TEST(FaultProxy, AServerThatVanishedWithoutClosingIsNoticedAndReconnected) {
  LiveServer server;
  FaultProxy proxy(server.port(), {});
  LinkRunner link(proxy.port(), 500ms);  // client defaults: 3.5 s silence timeout
  ASSERT_TRUE(link.wait_for(TargetState::kFound, 0, 3000ms));
  const auto before = link.stats().observations;
  const auto cut = std::chrono::steady_clock::now();
  proxy.blackhole_connections();  // half-open: no FIN, no RST, nothing
  const std::size_t mark = link.transitions();
  ASSERT_TRUE(link.wait_for(TargetState::kLost, mark, 2000ms)) << "the watchdog notices the silence";
  // The silence timeout closes the dead session; the new one goes through the proxy again.
  eventually([&] { return link.connections() >= 2; }, 8000ms);
  const double reconnect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - cut).count();
  ASSERT_EQ(link.connections(), 2u) << "still on the dead connection after " << reconnect_s << " s";
  EXPECT_LT(reconnect_s, 3.5 + 1.5) << "silence timeout plus a reconnect back-off";
  std::printf("half-open connection: reconnected %.2f s after the server went silent\n", reconnect_s);
  EXPECT_TRUE(link.wait_for(TargetState::kFound, mark, 3000ms));
  EXPECT_GT(link.stats().observations, before);
}

}  // namespace
}  // namespace vgrasp::testing

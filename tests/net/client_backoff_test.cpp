// The reconnecting client against a server that refuses it: a refused token slows it
// down to a trickle instead of a storm (the half-open case is in fault_proxy_test).
#include <cstdio>
#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "../support/server_fixture.hpp"
#include "vgrasp/net/client.hpp"

namespace vgrasp::testing {
namespace {

using namespace std::chrono_literals;

TEST(ClientBackoff, AServerRefusingTheTokenSeesFewerThanTwoAttemptsASecondAfterTenSeconds) {
  auto o = LiveServer::defaults(30);
  o.server.session.tokens = {{"correct-horse-battery-staple-42", std::nullopt, "test"}};
  LiveServer server(o);
  net::asio::io_context io;
  net::ClientOptions co;  // the defaults, as the control client runs them
  co.server = {"127.0.0.1", server.port()};
  std::atomic<int> refusals{0};
  net::ReconnectingClient client(io, co, net::make_hello(v1::ROLE_CONTROL_CLIENT, "wrong token", "not-the-token-at-all"),
                                 net::ReconnectingClient::Handlers{{}, {}, {}, {}, [&](const v1::Error& e) {
                                                                     EXPECT_EQ(e.code(), v1::UNAUTHENTICATED);
                                                                     ++refusals;
                                                                   }});
  client.start();
  std::thread t([&] { io.run(); });
  const auto accepted = [&] { return server.on_io([&] { return server.server().server().stats().accepted; }); };
  std::this_thread::sleep_for(10s);  // the storm would be here: 20 attempts a second with a flat 50 ms
  const auto at_10s = accepted();
  std::this_thread::sleep_for(4s);
  const auto at_14s = accepted();
  net::asio::post(io, [&] { client.stop(); });
  io.stop();
  t.join();
  std::printf("refused token: %llu attempts in the first 10 s, %llu between 10 and 14 s\n",
              static_cast<unsigned long long>(at_10s), static_cast<unsigned long long>(at_14s - at_10s));
  EXPECT_LT(at_10s, 30u) << "attempts in the first 10 s (fast for 5 s: a restarting server is found quickly)";
  EXPECT_LT(at_14s - at_10s, 8u) << "attempts between 10 s and 14 s: fewer than 2 a second";
  EXPECT_GE(at_14s - at_10s, 1u) << "but it does keep trying";
  EXPECT_EQ(refusals.load(), static_cast<int>(at_14s)) << "each refusal reported";
}

}  // namespace
}  // namespace vgrasp::testing

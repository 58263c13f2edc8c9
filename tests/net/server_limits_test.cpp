// What one peer can take from the vision server: connections that never send Hello are
// few and short-lived (the oldest is pushed out by a new one), admitted sessions are
// bounded, an unauthenticated peer cannot make the server buffer megabytes, and a
// failing accept does not spin.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;
using namespace std::chrono_literals;

// A TCP connection that sends nothing: one file descriptor, no io_context.
int idle_connection(std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

TEST(ServerLimits, ThreeHundredIdleSocketsDoNotKeepAClientOut) {
  LiveServer server;
  std::vector<int> idle;
  for (int i = 0; i < 300; ++i) idle.push_back(idle_connection(server.port()));
  // And more keep coming while the real client connects (an attacker reopening them).
  std::atomic<bool> flooding{true};
  std::thread flood([&] {
    std::vector<int> more;
    while (flooding) {
      more.push_back(idle_connection(server.port()));
      std::this_thread::sleep_for(5ms);  // the attacker's pace (200 connections/s), not a wait for the test
    }
    for (int fd : more) ::close(fd);
  });
  const auto t0 = std::chrono::steady_clock::now();
  RawClient c(server.port());
  c.send_operator_hello();
  const auto info = c.next_of(Case::kCameraInfo, 3000ms);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  flooding = false;
  flood.join();
  ASSERT_TRUE(info) << "the client never got in";
  std::printf("300 idle sockets (+ 200/s more): the client got its CameraInfo after %.3f s\n", took_s);
  EXPECT_LT(took_s, 1.0);
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation)) << "and it is served";
  const auto stats = server.on_io([&] { return server.server().server().stats(); });
  const auto pending = server.on_io([&] { return server.server().server().pending_count(); });
  EXPECT_LE(pending, 32u) << "at most --max-pending wait for their Hello";
  EXPECT_GE(stats.pending_evicted, 268u);
  for (int fd : idle) ::close(fd);
}

double cpu_seconds() {
  rusage r{};
  ::getrusage(RUSAGE_SELF, &r);
  return r.ru_utime.tv_sec + r.ru_stime.tv_sec + 1e-6 * (r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

TEST(ServerLimits, ConnectionsWaitingForTheirHelloCostNoCpu) {
  // Found with the accept test below: a session waiting for its Hello woke for a
  // heartbeat it could not send, in a loop, until its Hello deadline — one idle
  // socket kept a core busy for seconds.
  LiveServer server(LiveServer::defaults(1));
  std::vector<int> idle;
  for (int i = 0; i < 20; ++i) idle.push_back(idle_connection(server.port()));
  std::this_thread::sleep_for(300ms);  // past the 200 ms heartbeat period of the fixture
  const double before = cpu_seconds();
  std::this_thread::sleep_for(1000ms);  // the window measured
  EXPECT_LT(cpu_seconds() - before, 0.3) << "CPU seconds used by a server with 20 idle connections in 1 s";
  for (int fd : idle) ::close(fd);
}

TEST(ServerLimits, BeyondMaxClientsTheNextSessionIsRefusedAndTheOthersKeepTheirs) {
  auto o = LiveServer::defaults(60);
  o.server.max_clients = 2;
  LiveServer server(o);
  RawClient a(server.port()), b(server.port()), c(server.port());
  a.send_hello();
  b.send_hello();
  ASSERT_TRUE(a.next_of(Case::kCameraInfo));
  ASSERT_TRUE(b.next_of(Case::kCameraInfo));
  c.send_hello();
  const auto err = c.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_THAT(err->error().message(), HasSubstr("server full"));
  EXPECT_TRUE(c.closed_by_peer());
  EXPECT_TRUE(a.next_of(Case::kMarkerObservation));
  EXPECT_TRUE(b.next_of(Case::kMarkerObservation));
}

TEST(ServerLimits, BeforeHelloALargeFrameIsRefusedAtItsLengthPrefix) {
  LiveServer server;
  RawClient c(server.port());
  c.send_bytes(std::string("\x80\x80\x40", 3) + std::string(60000, 'x'));  // declares 1 MiB, sends 60 kB of it
  const auto err = c.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::MESSAGE_TOO_LARGE);
  EXPECT_THAT(err->error().message(), HasSubstr("before Hello"));
  EXPECT_TRUE(c.closed_by_peer());
}

TEST(ServerLimits, AnAcceptThatFailsBacksOffInsteadOfSpinning) {
#if defined(__SANITIZE_ADDRESS__)
  // The sanitizers' runtime opens descriptors of its own (a pipe to check memory before
  // reading a vtable): with none left it reports false errors. Run in the normal build.
  GTEST_SKIP() << "takes every file descriptor, which the sanitizer runtime needs too";
#endif
  auto o = LiveServer::defaults(1);  // a slow pipeline: the CPU measured below is the accept loop's
  LiveServer server(o);
  // Sockets made first; then no descriptor is left for the server's accept (EMFILE).
  std::vector<int> clients;
  for (int i = 0; i < 3; ++i) clients.push_back(::socket(AF_INET, SOCK_STREAM, 0));
  std::size_t open_fds = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) ++open_fds;
  rlimit old{};
  ::getrlimit(RLIMIT_NOFILE, &old);
  rlimit tight = old;
  tight.rlim_cur = open_fds;  // the directory iterator's own descriptor is closed again
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &tight), 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(server.port());
  for (int fd : clients) ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);  // completes in the backlog
  const double before = cpu_seconds();
  std::this_thread::sleep_for(1500ms);  // the window in which the server's accept keeps failing
  const double used = cpu_seconds() - before;
  ::setrlimit(RLIMIT_NOFILE, &old);
  const auto stats = server.on_io([&] { return server.server().server().stats(); });
  EXPECT_GE(stats.accept_errors, 1u) << "the accept did fail";
  EXPECT_LE(stats.accept_errors, 12u) << "10 ms doubling to 1 s: a handful of retries in 1.5 s, not a spin";
  EXPECT_LT(used, 0.5) << "CPU seconds used in the 1.5 s window";
  std::printf("accept failing (EMFILE) for 1.5 s: %llu retries, %.3f CPU-s\n",
              static_cast<unsigned long long>(stats.accept_errors), used);
  // With descriptors back, the waiting connections are taken within the back-off (<= 1 s).
  const std::string hello = [] {
    v1::Envelope e;
    *e.mutable_hello() = net::make_hello(v1::ROLE_INSPECTOR, "after EMFILE");
    return proto::encode_delimited(e);
  }();
  ASSERT_EQ(::send(clients[0], hello.data(), hello.size(), MSG_NOSIGNAL), static_cast<ssize_t>(hello.size()));
  for (int i = 0; i < 300 && server.on_io([&] { return server.server().server().ready_client_count(); }) == 0; ++i)
    std::this_thread::sleep_for(10ms);
  EXPECT_EQ(server.on_io([&] { return server.server().server().ready_client_count(); }), 1u);
  for (int fd : clients) ::close(fd);
}

}  // namespace
}  // namespace vgrasp::testing

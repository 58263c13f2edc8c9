// Loopback integration tests: a real vision server on an ephemeral port and real
// clients, well-behaved and not.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision_server/synthetic_scene.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;

TEST(VisionServerStream, HandshakeThenClockEchoThenCameraInfoThenObservationsInOrder) {
  LiveServer server;
  RawClient c(server.port());
  const std::int64_t t1 = net::wall_time_ns();
  c.send_hello();
  auto hello = c.next();
  ASSERT_TRUE(hello && hello->has_hello());
  EXPECT_EQ(hello->hello().role(), v1::ROLE_VISION_SERVER);
  EXPECT_EQ(hello->hello().protocol_major(), proto::kProtocolMajor);
  EXPECT_GT(hello->hello().sender_time_ns(), 0) << "the server stamps its Hello (clock offset)";
  // Right after accepting our Hello, before any data: the echo of its time stamp.
  auto echo = c.next();
  ASSERT_TRUE(echo && echo->has_heartbeat()) << (echo ? proto::payload_name(*echo) : "nothing");
  EXPECT_GE(echo->heartbeat().echo_sender_time_ns(), t1);
  EXPECT_GE(echo->heartbeat().echo_receive_time_ns(), echo->heartbeat().echo_sender_time_ns() - 5'000'000)
      << "one clock, one machine: received after sent, within scheduling noise";
  auto info = c.next();
  ASSERT_TRUE(info && info->has_camera_info()) << (info ? proto::payload_name(*info) : "nothing");
  EXPECT_TRUE(proto::validate(info->camera_info()).empty());
  std::uint64_t last = 0;
  int found = 0;
  for (int i = 0; i < 40; ++i) {
    auto e = c.next_of(Case::kMarkerObservation);
    ASSERT_TRUE(e) << "observation " << i;
    const auto& obs = e->marker_observation();
    EXPECT_GT(obs.frame_sequence(), last);
    last = obs.frame_sequence();
    EXPECT_TRUE(proto::validate(obs).empty()) << proto::validate(obs);
    EXPECT_LE(obs.capture_time_ns(), obs.publish_time_ns());
    found += obs.status() == v1::FOUND;
  }
  EXPECT_GE(found, 36) << "the synthetic marker is always in view";
}

TEST(VisionServerStream, PublishedPosesMatchTheSyntheticGroundTruth) {
  // Frame n of the synthetic source shows the marker at synthetic_trajectory_X_CO(n / fps),
  // so every published pose can be checked against the truth it was rendered from.
  constexpr double kFps = 60;
  LiveServer server(LiveServer::defaults(kFps));
  RawClient c(server.port());
  c.send_hello();
  int checked = 0;
  double worst_rel = 0, worst_deg = 0;
  for (int i = 0; i < 40; ++i) {
    auto e = c.next_of(Case::kMarkerObservation);
    ASSERT_TRUE(e);
    const auto& obs = e->marker_observation();
    if (obs.status() != v1::FOUND) continue;
    const Pose X_truth = vision_server::synthetic_trajectory_X_CO(static_cast<double>(obs.frame_sequence() - 1) / kFps);
    const Pose X_CO = proto::from_proto(obs.x_co());
    const double rel = (X_CO.translation() - X_truth.translation()).norm() / X_truth.translation().norm();
    const double deg = rotation_angle_between(X_CO, X_truth) * 180 / M_PI;
    worst_rel = std::max(worst_rel, rel);
    worst_deg = std::max(worst_deg, deg);
    ++checked;
  }
  EXPECT_GE(checked, 36);
  EXPECT_LT(worst_rel, 0.005) << "translation error relative to distance";
  EXPECT_LT(worst_deg, 1.0);
}

TEST(VisionServerStream, EightClientsAllReceiveTheStream) {
  LiveServer server;
  std::vector<std::unique_ptr<RawClient>> clients;
  for (int i = 0; i < 8; ++i) {
    clients.push_back(std::make_unique<RawClient>(server.port()));
    clients.back()->send_hello();
  }
  for (auto& c : clients) {
    std::uint64_t last = 0;
    for (int k = 0; k < 20; ++k) {
      auto e = c->next_of(Case::kMarkerObservation);
      ASSERT_TRUE(e);
      EXPECT_GT(e->marker_observation().frame_sequence(), last);
      last = e->marker_observation().frame_sequence();
    }
  }
  EXPECT_EQ(server.on_io([&] { return server.server().server().ready_client_count(); }), 8u);
}

TEST(VisionServerStream, ClientThatNeverReadsDoesNotSlowTheOthers) {
  auto options = LiveServer::defaults(120);
  options.server.session.socket_send_buffer_bytes = 4096;  // so stalls show within the test
  LiveServer server(options);
  // Stalled clients: say Hello, then never read a byte.
  std::vector<std::unique_ptr<RawClient>> stalled;
  for (int i = 0; i < 3; ++i) {
    stalled.push_back(std::make_unique<RawClient>(server.port(), 2048));
    stalled.back()->send_hello();
  }
  RawClient fast(server.port());
  fast.send_hello();
  ASSERT_TRUE(fast.next_of(Case::kMarkerObservation));
  // Over 150 frames (~1.3 s at 120 fps; longer in a slow build, at most 30 s) the fast
  // client must see every frame the server published (no gaps), while the stalled
  // ones' kernel buffers fill and their queues conflate.
  std::uint64_t first = 0, last = 0, received = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (received < 150 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30)) {
    auto e = fast.next_of(Case::kMarkerObservation);
    ASSERT_TRUE(e);
    const auto seq = e->marker_observation().frame_sequence();
    if (first == 0) first = seq;
    last = seq;
    ++received;
  }
  ASSERT_GE(received, 150u);
  const double ratio = static_cast<double>(received) / static_cast<double>(last - first + 1);
  EXPECT_GE(ratio, 0.98) << received << " of " << last - first + 1 << " frames";
  // The stalled clients are still connected: their unsent observations were replaced
  // by newer ones instead of piling up.
  EXPECT_EQ(server.on_io([&] { return server.server().server().ready_client_count(); }), 4u);
  EXPECT_GT(server.on_io([&] { return server.server().server().frames_replaced(); }), 5u);
  EXPECT_LE(server.on_io([&] { return server.server().server().queued_frames(); }), 4u * 4u);
}

class MisbehavingClient : public ::testing::Test {
 protected:
  LiveServer server_;
  // A well-behaved client must keep receiving throughout.
  void expect_others_still_served(RawClient& good) {
    std::uint64_t last = 0;
    for (int k = 0; k < 5; ++k) {
      auto e = good.next_of(Case::kMarkerObservation);
      ASSERT_TRUE(e) << "the good client stopped receiving";
      EXPECT_GT(e->marker_observation().frame_sequence(), last);
      last = e->marker_observation().frame_sequence();
    }
  }
  static std::optional<v1::Envelope> error_reply(RawClient& c) { return c.next_of(Case::kError); }
};

TEST_F(MisbehavingClient, WrongMajorVersionGetsAnErrorNamingBothVersionsAndIsDropped) {
  RawClient good(server_.port());
  good.send_hello();
  RawClient bad(server_.port());
  bad.send_hello(2);
  auto err = error_reply(bad);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::PROTOCOL_VERSION_MISMATCH);
  const std::string minor = std::to_string(proto::kProtocolMinor);  // RawClient sends our minor version
  EXPECT_THAT(err->error().message(), HasSubstr("peer speaks 2." + minor));
  EXPECT_THAT(err->error().message(), HasSubstr("this side speaks 1." + minor));
  EXPECT_TRUE(err->error().fatal());
  EXPECT_TRUE(bad.closed_by_peer());
  expect_others_still_served(good);
}

TEST_F(MisbehavingClient, GarbageGetsMalformedErrorAndIsDropped) {
  RawClient good(server_.port());
  good.send_hello();
  RawClient bad(server_.port());
  bad.send_hello();
  bad.send_bytes(std::string("\x06\xff\xff\xff\xff\xff\xff", 7));
  auto err = error_reply(bad);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::MALFORMED_MESSAGE);
  EXPECT_TRUE(bad.closed_by_peer());
  expect_others_still_served(good);
}

TEST_F(MisbehavingClient, OverLongLengthGetsTooLargeErrorAndIsDropped) {
  RawClient good(server_.port());
  good.send_hello();
  RawClient bad(server_.port());
  bad.send_hello();
  bad.send_bytes(std::string("\xff\xff\xff\xff\x0f", 5));  // ~4 GiB declared
  auto err = error_reply(bad);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::MESSAGE_TOO_LARGE);
  EXPECT_THAT(err->error().message(), HasSubstr("exceeds the maximum"));
  EXPECT_TRUE(bad.closed_by_peer());
  expect_others_still_served(good);
}

TEST_F(MisbehavingClient, AnythingBeforeHelloIsRejected) {
  RawClient bad(server_.port());
  v1::Envelope e;
  e.mutable_heartbeat()->set_sequence(1);
  bad.send(e);
  auto err = error_reply(bad);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::UNEXPECTED_MESSAGE);
  EXPECT_THAT(err->error().message(), HasSubstr("expected Hello"));
  EXPECT_TRUE(bad.closed_by_peer());
}

TEST_F(MisbehavingClient, DisconnectMidMessageLeavesOthersServed) {
  RawClient good(server_.port());
  good.send_hello();
  for (int i = 0; i < 5; ++i) {
    RawClient bad(server_.port());
    bad.send_hello();
    v1::Envelope e;
    e.mutable_set_target()->set_request_id(7);
    std::string bytes = proto::encode_delimited(e);
    bad.send_bytes(bytes.substr(0, bytes.size() / 2));
    bad.close();
  }
  expect_others_still_served(good);
  // All five were cleaned up.
  for (int i = 0; i < 100 && server_.on_io([&] { return server_.server().server().client_count(); }) > 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server_.on_io([&] { return server_.server().server().client_count(); }), 1u);
}

TEST(VisionServerCommands, PickOnTheMarkerIsAckedAndBadCommandsGetErrorsWithTheirRequestId) {
  LiveServer server;
  RawClient c(server.port());
  c.send_operator_hello();
  auto obs = c.next_of(Case::kMarkerObservation);
  ASSERT_TRUE(obs && obs->marker_observation().status() == v1::FOUND);
  // Pick at the marker centre of the latest frame.
  v1::Envelope cmd;
  cmd.mutable_set_target()->set_request_id(41);
  *cmd.mutable_set_target()->mutable_pick()->mutable_pixel() = obs->marker_observation().centre();
  c.send(cmd);
  auto ack = c.next_of(Case::kAck);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->ack().request_id(), 41u);
  const auto range = server.server().current_range();
  EXPECT_TRUE(range.wraps() || range.hue_max <= 20 || range.hue_min >= 160) << "red wraps around 0/180";

  v1::Envelope outside;
  outside.mutable_set_target()->set_request_id(42);
  outside.mutable_set_target()->mutable_pick()->mutable_pixel()->set_u_px(5000);
  c.send(outside);
  auto err = c.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().request_id(), 42u);
  EXPECT_THAT(err->error().message(), HasSubstr("outside"));

  v1::Envelope bad_hsv;
  bad_hsv.mutable_set_target()->set_request_id(43);
  bad_hsv.mutable_set_target()->mutable_hsv()->set_hue_max(400);
  c.send(bad_hsv);
  err = c.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().request_id(), 43u);
  EXPECT_EQ(err->error().code(), v1::INVALID_ARGUMENT);
  EXPECT_THAT(err->error().message(), HasSubstr("hue_max"));
  // Rejected commands leave the connection up.
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation));
}

}  // namespace
}  // namespace vgrasp::testing

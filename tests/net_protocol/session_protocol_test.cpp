// The per-connection protocol without sockets: what an unauthenticated peer may send,
// role-bound tokens, the clock echo, and who accepted whom.
#include "vgrasp/net/session_protocol.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "vgrasp/net/auth.hpp"

namespace vgrasp::net {
namespace {

using ::testing::HasSubstr;

struct Recorder : SessionProtocol::Sink {
  std::vector<v1::Envelope> sent, delivered;
  std::optional<std::pair<v1::ErrorCode, std::string>> failure;
  bool was_ready = false;
  std::string refuse;  // admit() answer
  void send(const v1::Envelope& e) override { sent.push_back(e); }
  std::string admit(const v1::Hello&) override { return refuse; }
  void ready() override { was_ready = true; }
  void message(const v1::Envelope& e, const std::string&) override { delivered.push_back(e); }
  void fail(v1::ErrorCode c, const std::string& m) override { failure = {c, m}; }
};

v1::Hello hello_of(v1::Role role, const std::string& token = {}, std::int64_t t = 1'000) {
  v1::Hello h;
  h.set_protocol_major(proto::kProtocolMajor);
  h.set_protocol_minor(proto::kProtocolMinor);
  h.set_role(role);
  h.set_auth_token(token);
  h.set_sender_time_ns(t);
  return h;
}

std::string framed(const v1::Envelope& e) { return proto::encode_delimited(e); }
std::string framed(const v1::Hello& h) {
  v1::Envelope e;
  *e.mutable_hello() = h;
  return framed(e);
}

TEST(SessionProtocol, BeforeHelloOnlyASmallFrameIsTakenAfterItTheLargeCap) {
  SessionProtocol p(hello_of(v1::ROLE_VISION_SERVER), {});
  Recorder r;
  // 1 MiB declared before Hello: refused at the length prefix, nothing buffered for it.
  p.feed("\x80\x80\x40", 3, 0, r);
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.failure->first, v1::MESSAGE_TOO_LARGE);
  EXPECT_THAT(r.failure->second, HasSubstr("before Hello"));
  EXPECT_LT(p.buffered_bytes(), 16u);
  // After an accepted Hello the same size is fine.
  SessionProtocol q(hello_of(v1::ROLE_VISION_SERVER), {});
  Recorder s;
  q.feed(framed(hello_of(v1::ROLE_INSPECTOR)).data(), framed(hello_of(v1::ROLE_INSPECTOR)).size(), 0, s);
  ASSERT_TRUE(s.was_ready);
  v1::Envelope big;
  big.mutable_model_request()->set_operator_script_yaml(std::string(1 << 20, 'x'));
  const std::string b = framed(big);
  q.feed(b.data(), b.size(), 0, s);
  EXPECT_FALSE(s.failure);
  ASSERT_EQ(s.delivered.size(), 1u);
}

TEST(SessionProtocol, CommandsAndHeartbeatsAreSmallCameraFramesAndModelRequestsMayBeLarge) {
  for (const bool model_request : {false, true}) {
    SessionProtocol p(hello_of(v1::ROLE_VISION_SERVER), {});
    Recorder r;
    const std::string h = framed(hello_of(v1::ROLE_OPERATOR));
    p.feed(h.data(), h.size(), 0, r);
    v1::Envelope e;  // 200 kB either way, under the 8 MiB cap
    if (model_request)
      e.mutable_model_request()->set_operator_script_yaml(std::string(200'000, 'x'));
    else
      e.mutable_error()->set_message(std::string(200'000, 'y'));  // no error message is that long
    const std::string b = framed(e);
    p.feed(b.data(), b.size(), 0, r);
    if (model_request) {
      EXPECT_FALSE(r.failure);
      EXPECT_EQ(r.delivered.size(), 1u);
    } else {
      ASSERT_TRUE(r.failure);
      EXPECT_EQ(r.failure->first, v1::MESSAGE_TOO_LARGE);
      EXPECT_THAT(r.failure->second, HasSubstr("error of 200"));
      EXPECT_THAT(r.failure->second, HasSubstr("exceeds its limit of 65536 bytes"));
      EXPECT_TRUE(r.delivered.empty());
    }
  }
}

TEST(SessionProtocol, ATokenBoundToARoleProvesThatRoleOnly) {
  const std::vector<TokenGrant> grants{{"control-client-token-0001", v1::ROLE_CONTROL_CLIENT, "cc"},
                                       {"inspector-token-000000001", v1::ROLE_INSPECTOR, "insp"}};
  auto run = [&](const v1::Hello& h) {
    ProtocolOptions o;
    o.tokens = grants;
    SessionProtocol p(hello_of(v1::ROLE_VISION_SERVER), o);
    Recorder r;
    const std::string f = framed(h);
    p.feed(f.data(), f.size(), 0, r);
    return r;
  };
  EXPECT_TRUE(run(hello_of(v1::ROLE_CONTROL_CLIENT, "control-client-token-0001")).was_ready);
  EXPECT_TRUE(run(hello_of(v1::ROLE_INSPECTOR, "inspector-token-000000001")).was_ready);
  const Recorder claims = run(hello_of(v1::ROLE_CONTROL_CLIENT, "inspector-token-000000001"));
  ASSERT_TRUE(claims.failure);
  EXPECT_EQ(claims.failure->first, v1::UNAUTHENTICATED);
  EXPECT_THAT(claims.failure->second, HasSubstr("for role inspector, the Hello says control_client"));
  EXPECT_FALSE(claims.was_ready);
  const Recorder wrong = run(hello_of(v1::ROLE_CONTROL_CLIENT, "control-client-token-0002"));
  ASSERT_TRUE(wrong.failure);
  EXPECT_THAT(wrong.failure->second, HasSubstr("wrong auth_token"));
}

TEST(SessionProtocol, AnAcceptedHelloIsEchoedBeforeAnythingElseAndHeartbeatsCarryTheEcho) {
  SessionProtocol p(hello_of(v1::ROLE_VISION_SERVER), {});
  Recorder r;
  const v1::Envelope mine = p.hello(500);
  EXPECT_EQ(mine.hello().sender_time_ns(), 500);
  const std::string f = framed(hello_of(v1::ROLE_CONTROL_CLIENT, {}, 1'000));
  p.feed(f.data(), f.size(), 1'200, r);
  ASSERT_EQ(r.sent.size(), 1u);
  ASSERT_TRUE(r.sent[0].has_heartbeat());
  EXPECT_EQ(r.sent[0].heartbeat().echo_sender_time_ns(), 1'000);
  EXPECT_EQ(r.sent[0].heartbeat().echo_receive_time_ns(), 1'200);
  // The peer echoes our Hello (t1 = 500): a clock sample.
  v1::Envelope hb;
  hb.mutable_heartbeat()->set_sender_time_ns(2'000);
  hb.mutable_heartbeat()->set_echo_sender_time_ns(500);
  hb.mutable_heartbeat()->set_echo_receive_time_ns(1'100);
  const std::string h = framed(hb);
  p.feed(h.data(), h.size(), 1'500, r);
  ASSERT_TRUE(p.clock());
  // offset = ((1100 - 500) + (2000 - 1500)) / 2 = 550; round trip = (1500 - 500) - (2000 - 1100) = 100.
  EXPECT_EQ(p.clock()->peer_minus_local_ns, 550);
  EXPECT_EQ(p.clock()->round_trip_ns, 100);
  EXPECT_TRUE(p.accepted_by_peer());
  const v1::Envelope next = p.heartbeat(3'000);
  EXPECT_EQ(next.heartbeat().echo_sender_time_ns(), 2'000);
  EXPECT_EQ(next.heartbeat().echo_receive_time_ns(), 1'500);
  EXPECT_EQ(p.heartbeat(4'000).heartbeat().echo_sender_time_ns(), 0) << "each time stamp is echoed once";
}

TEST(SessionProtocol, APeerThatOnlyRefusesUsHasNotAcceptedUs) {
  SessionProtocol p(hello_of(v1::ROLE_CONTROL_CLIENT), {});
  Recorder r;
  std::string bytes = framed(hello_of(v1::ROLE_VISION_SERVER));
  v1::Envelope err;
  err.mutable_error()->set_code(v1::UNAUTHENTICATED);
  err.mutable_error()->set_fatal(true);
  bytes += framed(err);
  p.feed(bytes.data(), bytes.size(), 0, r);
  EXPECT_TRUE(p.ready());
  EXPECT_FALSE(p.accepted_by_peer());
  ASSERT_TRUE(p.peer_error());
  EXPECT_EQ(p.peer_error()->code(), v1::UNAUTHENTICATED);
}

TEST(SessionProtocol, AFullServerRefusesAnAuthenticatedPeer) {
  SessionProtocol p(hello_of(v1::ROLE_VISION_SERVER), {});
  Recorder r;
  r.refuse = "server full";
  const std::string f = framed(hello_of(v1::ROLE_INSPECTOR));
  p.feed(f.data(), f.size(), 0, r);
  ASSERT_TRUE(r.failure);
  EXPECT_EQ(r.failure->first, v1::RESOURCE_EXHAUSTED);
  EXPECT_FALSE(r.was_ready);
}

TEST(Auth, TokensAreComparedWhateverTheirLengthsAndRolesHaveNames) {
  EXPECT_TRUE(tokens_equal("abc", "abc"));
  EXPECT_FALSE(tokens_equal("abc", "abcd"));
  EXPECT_FALSE(tokens_equal("", "a"));
  EXPECT_FALSE(tokens_equal("abd", "abc"));
  for (v1::Role r : {v1::ROLE_CONTROL_CLIENT, v1::ROLE_INSPECTOR, v1::ROLE_OPERATOR, v1::ROLE_VISION_SERVER,
                     v1::ROLE_PLAYER, v1::ROLE_SIMULATOR})
    EXPECT_EQ(parse_role(role_name(r)), r);
  EXPECT_FALSE(parse_role("root"));
}

TEST(Auth, PermissionsNameTheRoleTheMessageAndWhoMaySendIt) {
  Permissions p;
  p.allow(v1::Envelope::kSetTarget, {v1::ROLE_CONTROL_CLIENT, v1::ROLE_OPERATOR});
  v1::Envelope cmd;
  cmd.mutable_set_target()->set_request_id(5);
  EXPECT_EQ(p.check(v1::ROLE_OPERATOR, cmd), "");
  EXPECT_EQ(p.check(v1::ROLE_INSPECTOR, cmd),
            "role inspector may not send set_target (allowed: control_client, operator)");
  v1::Envelope hb;
  hb.mutable_heartbeat();
  EXPECT_EQ(p.check(v1::ROLE_INSPECTOR, hb), "") << "what is not listed is the handler's to judge";
  EXPECT_EQ(request_id_of(cmd), 5u);
}

}  // namespace
}  // namespace vgrasp::net

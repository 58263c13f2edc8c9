// Shared-token authentication: peers without the right token never get a byte
// of the stream and cannot send a command; roles decide who may command, and a
// token bound to a role proves that role.
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "vgrasp/io/token_file.hpp"
#include "vgrasp/net/security_cli.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;
constexpr const char* kToken = "correct-horse-battery-staple-42";

std::unique_ptr<LiveServer> server_with_token() {
  auto o = LiveServer::defaults(60);
  o.server.session.tokens = {{kToken, std::nullopt, "test"}};
  return std::make_unique<LiveServer>(o);
}

TEST(SharedToken, PeerWithTheTokenIsServed) {
  auto server = server_with_token();
  RawClient c(server->port());
  c.send_hello(proto::kProtocolMajor, kToken);
  EXPECT_TRUE(c.next_of(Case::kCameraInfo));
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation));
}

TEST(SharedToken, MissingOrWrongTokenIsRefusedBeforeAnyDataOrCommand) {
  auto server = server_with_token();
  for (const std::string token : {"", "correct-horse-battery-staple-43", "x"}) {
    RawClient c(server->port());
    c.send_hello(proto::kProtocolMajor, token, v1::ROLE_OPERATOR);
    v1::Envelope cmd;  // a command sent right behind the Hello must not take effect
    cmd.mutable_set_target()->set_request_id(9);
    cmd.mutable_set_target()->mutable_hsv()->set_hue_min(40);
    cmd.mutable_set_target()->mutable_hsv()->set_hue_max(60);
    cmd.mutable_set_target()->mutable_hsv()->set_sat_max(255);
    cmd.mutable_set_target()->mutable_hsv()->set_val_max(255);
    c.send(cmd);
    std::vector<v1::Envelope> got;
    while (auto e = c.next(std::chrono::milliseconds(1500))) got.push_back(*e);
    ASSERT_EQ(got.size(), 2u) << "only the server's Hello and the Error, token '" << token << "'";
    EXPECT_TRUE(got[0].has_hello());
    ASSERT_TRUE(got[1].has_error());
    EXPECT_EQ(got[1].error().code(), v1::UNAUTHENTICATED);
    EXPECT_THAT(got[1].error().message(), HasSubstr(token.empty() ? "no auth_token" : "wrong auth_token"));
    EXPECT_TRUE(c.closed_by_peer());
  }
  EXPECT_EQ(server->server().current_range().hue_min, vision::default_red_range().hue_min)
      << "the unauthenticated SetTarget was not applied";
}

TEST(SharedToken, TokenFileMustBePrivateAndLongEnough) {
  const auto dir = std::filesystem::temp_directory_path() / ("vgrasp_token_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto f = dir / "token";
  std::ofstream(f) << "  " << kToken << "  \nsecond line ignored\n";
  ::chmod(f.c_str(), 0600);
  EXPECT_EQ(io::load_token_file(f.string()), kToken);
  ::chmod(f.c_str(), 0644);
  EXPECT_THAT([&] { io::load_token_file(f.string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("chmod 600")));
  std::ofstream(f) << "short\n";
  ::chmod(f.c_str(), 0600);
  EXPECT_THAT([&] { io::load_token_file(f.string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("at least 16 characters")));
  std::filesystem::remove_all(dir);
}

v1::Envelope green_target(std::uint64_t id) {
  v1::Envelope cmd;
  cmd.mutable_set_target()->set_request_id(id);
  auto* h = cmd.mutable_set_target()->mutable_hsv();
  h->set_hue_min(40);
  h->set_hue_max(60);
  h->set_sat_max(255);
  h->set_val_max(255);
  return cmd;
}

TEST(Roles, AnInspectorMayWatchButNotCommand) {
  LiveServer server;
  RawClient inspector(server.port());
  inspector.send_hello();  // ROLE_INSPECTOR
  inspector.send(green_target(21));
  const auto err = inspector.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::PERMISSION_DENIED);
  EXPECT_EQ(err->error().request_id(), 21u);
  EXPECT_THAT(err->error().message(), HasSubstr("role inspector may not send set_target"));
  EXPECT_FALSE(err->error().fatal());
  EXPECT_TRUE(inspector.next_of(Case::kMarkerObservation)) << "it keeps watching";
  EXPECT_EQ(server.server().current_range().hue_min, vision::default_red_range().hue_min);
  RawClient op(server.port());
  op.send_operator_hello();
  op.send(green_target(22));
  const auto ack = op.next_of(Case::kAck);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->ack().request_id(), 22u);
  EXPECT_EQ(server.server().current_range().hue_min, 40);
}

TEST(Roles, ATokenBoundToARoleCannotBeUsedForAnother) {
  auto o = LiveServer::defaults(60);
  const std::string cc = "control-client-token-0001", op = "operator-token-0000000001";
  o.server.session.tokens = {{cc, v1::ROLE_CONTROL_CLIENT, "cc"}, {op, v1::ROLE_OPERATOR, "op"}};
  LiveServer server(o);
  // The control client's token does not make its holder an operator.
  RawClient pretender(server.port());
  pretender.send_hello(proto::kProtocolMajor, cc, v1::ROLE_OPERATOR);
  const auto err = pretender.next_of(Case::kError);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->error().code(), v1::UNAUTHENTICATED);
  EXPECT_THAT(err->error().message(), HasSubstr("for role control_client"));
  EXPECT_TRUE(pretender.closed_by_peer());
  // Each token works for its own role.
  RawClient client(server.port());
  client.send_hello(proto::kProtocolMajor, cc, v1::ROLE_CONTROL_CLIENT);
  EXPECT_TRUE(client.next_of(Case::kMarkerObservation));
  RawClient operator_(server.port());
  operator_.send_hello(proto::kProtocolMajor, op, v1::ROLE_OPERATOR);
  operator_.send(green_target(31));
  EXPECT_TRUE(operator_.next_of(Case::kAck));
}

TEST(Roles, TokenFlagsBindRolesAndNameWhatIsWrong) {
  const auto dir = std::filesystem::temp_directory_path() / ("vgrasp_roles_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto token_file = [&](const std::string& name, const std::string& token) {
    const auto f = dir / name;
    std::ofstream(f) << token << "\n";
    ::chmod(f.c_str(), 0600);
    return f.string();
  };
  const std::string any = token_file("any", "any-role-token-0000001"), cc = token_file("cc", "control-client-token-001");
  const auto grants = net::token_grants_from_flags({any, "control_client=" + cc});
  ASSERT_EQ(grants.size(), 2u);
  EXPECT_FALSE(grants[0].role);
  EXPECT_EQ(grants[1].role, v1::ROLE_CONTROL_CLIENT);
  EXPECT_EQ(grants[1].token, "control-client-token-001");
  EXPECT_THAT([&] { net::token_grants_from_flags({"root=" + cc}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("unknown role 'root'")));
  EXPECT_THAT([&] { net::token_grants_from_flags({"operator=" + cc, "control_client=" + cc}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("give each role its own token")));
  EXPECT_THAT([&] { net::token_grants_from_flags({"operator=" + (dir / "missing").string()}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("missing: token file not found")));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace vgrasp::testing

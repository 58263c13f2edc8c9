// Shared-token authentication: peers without the right token never get a byte
// of the stream and cannot send a command.
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "vgrasp/io/token_file.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;
constexpr const char* kToken = "correct-horse-battery-staple-42";

std::unique_ptr<LiveServer> server_with_token() {
  auto o = LiveServer::defaults(60);
  o.server.session.required_token = kToken;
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
    c.send_hello(proto::kProtocolMajor, token);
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

}  // namespace
}  // namespace vgrasp::testing

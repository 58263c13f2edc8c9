// TLS between the vision server and its clients (issue 7): a verified server
// streams as before; a plain client, a server from another CA, a server with
// another name, and a client without a required certificate never get a
// protocol message through; the shared token still works inside TLS; bad files
// get errors naming the flag and the file. Certificates come from
// scripts/make-certs, run by the test itself.
#include <cstdlib>
#include <fstream>
#include <mutex>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "../support/temp_dir.hpp"
#include "vgrasp/net/client.hpp"
#include "vgrasp/net/tls.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;

// A ReconnectingClient on its own io thread that records what it saw.
class TlsClient {
 public:
  explicit TlsClient(net::ClientOptions o, std::string token = {}) {
    o.backoff_initial = std::chrono::milliseconds(50);
    o.backoff_max = std::chrono::milliseconds(100);
    v1::Hello hello = net::make_hello(v1::ROLE_INSPECTOR, "tls test client");
    hello.set_auth_token(token);
    client_ = std::make_unique<net::ReconnectingClient>(
        io_, std::move(o), hello,
        net::ReconnectingClient::Handlers{
            [this](const net::Session::Ptr& s) {
              std::lock_guard lock(m_);
              tls_summary_ = s->tls_summary();
              ++ready_;
            },
            [this](const net::Session::Ptr&, const v1::Envelope& e, const std::string&) {
              std::lock_guard lock(m_);
              cases_.push_back(e.payload_case());
              if (e.has_error()) errors_.push_back(e.error());
            },
            [this](const std::string& why) {
              std::lock_guard lock(m_);
              reasons_.push_back(why);
            },
            {}});
    client_->start();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~TlsClient() {
    net::asio::post(io_, [this] {
      client_->stop();
      io_.stop();
    });
    thread_.join();
  }
  template <typename P>
  bool wait(P pred, std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard lock(m_);
        if (pred()) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  bool received(Case c) {
    return wait([&] { return std::find(cases_.begin(), cases_.end(), c) != cases_.end(); });
  }
  // Waits for `n` failed connections and returns their reasons.
  std::vector<std::string> failures(std::size_t n) {
    wait([&] { return reasons_.size() >= n; });
    std::lock_guard lock(m_);
    return reasons_;
  }
  bool has(Case c) {
    std::lock_guard lock(m_);
    return std::find(cases_.begin(), cases_.end(), c) != cases_.end();
  }
  bool wait_messages(std::size_t n) {
    return wait([&] { return cases_.size() >= n; });
  }
  std::size_t messages() {
    std::lock_guard lock(m_);
    return cases_.size();
  }
  int ready() {
    std::lock_guard lock(m_);
    return ready_;
  }
  std::string tls_summary() {
    std::lock_guard lock(m_);
    return tls_summary_;
  }
  std::vector<v1::Error> errors() {
    std::lock_guard lock(m_);
    return errors_;
  }

 private:
  net::asio::io_context io_;
  std::unique_ptr<net::ReconnectingClient> client_;
  std::thread thread_;
  std::mutex m_;
  std::vector<Case> cases_;
  std::vector<v1::Error> errors_;
  std::vector<std::string> reasons_;
  std::string tls_summary_;
  int ready_ = 0;
};

class Tls : public TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    for (const char* name : {"pki", "other"}) {
      const std::string cmd = std::string(VGRASP_MAKE_CERTS) + " " + (dir_ / name).string() + " > /dev/null";
      ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
  }
  std::string pki(const std::string& file) const { return (dir_ / "pki" / file).string(); }
  std::string other(const std::string& file) const { return (dir_ / "other" / file).string(); }

  net::TlsFiles server_files(bool require_client_cert = false) const {
    net::TlsFiles f;
    f.certificate = pki("server.pem");
    f.private_key = pki("server.key");
    if (require_client_cert) {
      f.ca = pki("ca.pem");
      f.require_client_certificate = true;
    }
    return f;
  }
  std::unique_ptr<LiveServer> tls_server(bool require_client_cert = false, std::string token = {}) const {
    auto o = LiveServer::defaults(60);
    o.server.tls = net::make_server_tls_context(server_files(require_client_cert));
    if (!token.empty()) o.server.session.tokens = {{std::move(token), std::nullopt, "test"}};
    o.server.pending_timeout = std::chrono::milliseconds(1000);
    return std::make_unique<LiveServer>(o);
  }
  static net::ClientOptions client_options(std::uint16_t port, const net::TlsFiles& f, std::string name = {}) {
    net::ClientOptions o;
    o.server = {"127.0.0.1", port};
    o.tls = net::make_client_tls_context(f);
    o.tls_server_name = std::move(name);
    return o;
  }
  net::TlsFiles trusting(const std::string& ca) const {
    net::TlsFiles f;
    f.ca = ca;
    return f;
  }
};

TEST_F(Tls, AVerifiedServerStreamsOverTls) {
  auto server = tls_server();
  TlsClient c(client_options(server->port(), trusting(pki("ca.pem"))));
  ASSERT_TRUE(c.received(Case::kCameraInfo));
  ASSERT_TRUE(c.received(Case::kMarkerObservation));
  EXPECT_THAT(c.tls_summary(), HasSubstr("TLSv1.3"));
  EXPECT_EQ(c.ready(), 1) << "one connection, no reconnects";
  // The certificate names localhost too.
  TlsClient by_name(client_options(server->port(), trusting(pki("ca.pem")), "localhost"));
  EXPECT_TRUE(by_name.received(Case::kMarkerObservation));
}

TEST_F(Tls, APlainClientGetsNothingAndTheServerKeepsServing) {
  auto server = tls_server();
  TlsClient good(client_options(server->port(), trusting(pki("ca.pem"))));
  ASSERT_TRUE(good.received(Case::kMarkerObservation));
  RawClient plain(server->port());
  plain.send_hello();
  EXPECT_FALSE(plain.next(std::chrono::milliseconds(1500))) << "no protocol message reaches a plain client";
  EXPECT_TRUE(plain.closed_by_peer());
  const auto before = good.messages();
  EXPECT_TRUE(good.wait_messages(before + 10)) << "the TLS client kept receiving";
  EXPECT_EQ(server->on_io([&] { return server->server().server().client_count(); }), 1u);
}

TEST_F(Tls, AServerCertificateFromAnotherCaIsRefused) {
  auto server = tls_server();
  TlsClient c(client_options(server->port(), trusting(other("ca.pem"))));
  const auto reasons = c.failures(2);
  ASSERT_GE(reasons.size(), 2u) << "the client retries and fails again";
  EXPECT_THAT(reasons[0], HasSubstr("TLS handshake failed"));
  EXPECT_THAT(reasons[0], HasSubstr("certificate verify failed"));
  EXPECT_EQ(c.messages(), 0u);
  EXPECT_EQ(c.ready(), 0);
}

TEST_F(Tls, AServerCertificateForAnotherNameIsRefused) {
  auto server = tls_server();
  TlsClient by_name(client_options(server->port(), trusting(pki("ca.pem")), "camera.example"));
  TlsClient by_ip(client_options(server->port(), trusting(pki("ca.pem")), "10.1.2.3"));
  const auto name_reasons = by_name.failures(1);
  const auto ip_reasons = by_ip.failures(1);
  ASSERT_FALSE(name_reasons.empty());
  ASSERT_FALSE(ip_reasons.empty());
  EXPECT_THAT(name_reasons[0], HasSubstr("hostname mismatch"));
  EXPECT_THAT(ip_reasons[0], HasSubstr("IP address mismatch"));
  EXPECT_EQ(by_name.messages() + by_ip.messages(), 0u);
}

TEST_F(Tls, ARequiredClientCertificateKeepsOutClientsWithoutOne) {
  auto server = tls_server(/*require_client_cert=*/true);
  TlsClient without(client_options(server->port(), trusting(pki("ca.pem"))));
  net::TlsFiles wrong = trusting(pki("ca.pem"));
  wrong.certificate = other("client.pem");  // a client certificate from another CA
  wrong.private_key = other("client.key");
  TlsClient foreign(client_options(server->port(), wrong));
  EXPECT_GE(without.failures(2).size(), 2u);
  EXPECT_GE(foreign.failures(2).size(), 2u);
  EXPECT_EQ(without.messages() + foreign.messages(), 0u) << "not one protocol message";
  EXPECT_EQ(server->on_io([&] { return server->server().server().ready_client_count(); }), 0u);

  net::TlsFiles with = trusting(pki("ca.pem"));
  with.certificate = pki("client.pem");
  with.private_key = pki("client.key");
  TlsClient good(client_options(server->port(), with));
  EXPECT_TRUE(good.received(Case::kMarkerObservation));
}

TEST_F(Tls, TheTokenTravelsInsideTlsAndIsStillChecked) {
  const std::string token = "correct-horse-battery-staple-42";
  auto server = tls_server(false, token);
  TlsClient wrong(client_options(server->port(), trusting(pki("ca.pem"))), "wrong-token-wrong-token");
  ASSERT_TRUE(wrong.received(Case::kError));
  ASSERT_FALSE(wrong.errors().empty());
  EXPECT_EQ(wrong.errors()[0].code(), v1::UNAUTHENTICATED);
  EXPECT_FALSE(wrong.failures(1).empty()) << "dropped after the Error";
  EXPECT_FALSE(wrong.has(Case::kCameraInfo)) << "no data before or after the Error";
  TlsClient right(client_options(server->port(), trusting(pki("ca.pem"))), token);
  EXPECT_TRUE(right.received(Case::kMarkerObservation));
}

TEST_F(Tls, ATlsClientAndAPlainServerDoNotTalk) {
  LiveServer plain_server;
  TlsClient c(client_options(plain_server.port(), trusting(pki("ca.pem"))));
  const auto reasons = c.failures(1);
  ASSERT_FALSE(reasons.empty());
  EXPECT_THAT(reasons[0], HasSubstr("TLS handshake failed"));
  EXPECT_EQ(c.messages(), 0u);
}

TEST_F(Tls, BadFilesGetErrorsNamingTheFlagAndTheFile) {
  auto message = [](auto fn) {
    try {
      fn();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  net::TlsFiles f = server_files();
  f.certificate = (dir_ / "missing.pem").string();
  EXPECT_THAT(message([&] { net::make_server_tls_context(f); }),
              ::testing::AllOf(HasSubstr("--tls-cert"), HasSubstr("missing.pem"), HasSubstr("no such file")));
  const auto garbage = (dir_ / "garbage.pem").string();
  std::ofstream(garbage) << "this is not a certificate\n";
  f = server_files();
  f.certificate = garbage;
  EXPECT_THAT(message([&] { net::make_server_tls_context(f); }),
              ::testing::AllOf(HasSubstr("--tls-cert"), HasSubstr("garbage.pem"), HasSubstr("not a PEM")));
  f = server_files();
  f.private_key = pki("client.key");
  EXPECT_THAT(message([&] { net::make_server_tls_context(f); }),
              ::testing::AllOf(HasSubstr("--tls-key"), HasSubstr("does not match")));
  f = server_files();
  f.private_key.clear();
  EXPECT_THAT(message([&] { net::make_server_tls_context(f); }), HasSubstr("needs --tls-key"));
  f = server_files();
  f.require_client_certificate = true;
  EXPECT_THAT(message([&] { net::make_server_tls_context(f); }), HasSubstr("needs --tls-client-ca"));
  EXPECT_THAT(message([&] { net::make_client_tls_context(net::TlsFiles{}); }), HasSubstr("--tls-ca"));
  EXPECT_THAT(message([&] { net::make_client_tls_context(trusting(garbage)); }),
              ::testing::AllOf(HasSubstr("--tls-ca"), HasSubstr("not a PEM CA")));
  EXPECT_EQ(message([&] { net::make_client_tls_context(trusting(pki("ca.pem"))); }), "(no error)");
}

}  // namespace
}  // namespace vgrasp::testing

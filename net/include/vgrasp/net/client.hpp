#pragma once
// A client that connects to HOST:PORT and reconnects after a drop. Between
// attempts it waits an exponential back-off with jitter (half the current
// back-off plus a random part of the other half), so a fleet of clients does not
// reconnect in lock-step. The back-off doubles from backoff_initial up to
// backoff_max_early while the failures are young (a restarting server is found
// within half a second), and up to backoff_max once nothing has been accepted for
// backoff_patience; it starts over only after a session the server accepted (it
// sent something past its Hello), so a server that refuses our token sees fewer and
// fewer attempts, not a storm.
// A session that stays silent for session.silence_timeout (default
// kClientSilenceTimeout) is closed and reconnected: a server that vanished without
// closing its socket is noticed in seconds.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "vgrasp/net/session.hpp"

namespace vgrasp::net {

struct Endpoint {
  std::string host;
  std::uint16_t port = 0;
  std::string to_string() const { return host + ":" + std::to_string(port); }
};

/// Parses "HOST:PORT" (PORT 1..65535); throws std::invalid_argument naming `what` and the value.
Endpoint parse_endpoint(const std::string& text, const std::string& what = "--server");

struct ClientOptions {
  ClientOptions() { session.silence_timeout = kClientSilenceTimeout; }
  Endpoint server;
  SessionOptions session;
  std::chrono::milliseconds backoff_initial{50};
  std::chrono::milliseconds backoff_max_early{500};
  std::chrono::milliseconds backoff_max{2000};
  std::chrono::milliseconds backoff_patience{5000};
  bool reconnect = true;  ///< false: give up after the first session ends or the first connect fails
  int max_connect_attempts = 0;  ///< 0 = unlimited
  /// A server that answers Error UNAUTHENTICATED: give up (inspect) instead of retrying
  /// (the control client, which keeps trying with back-off and says so at error level).
  bool give_up_when_refused = false;
  /// TLS client context (make_client_tls_context); null = plain TCP.
  std::shared_ptr<ssl::context> tls;
  /// Name the server's certificate must carry; empty = server.host.
  std::string tls_server_name;
};

class ReconnectingClient {
 public:
  struct Handlers {
    std::function<void(const Session::Ptr&)> on_connected;  ///< handshake done
    std::function<void(const Session::Ptr&, const v1::Envelope&, const std::string& body)> on_message;
    std::function<void(const std::string& reason)> on_disconnected;
    std::function<void(const std::string& reason)> on_gave_up;  ///< only when reconnect is false / attempts exhausted
    /// The server refused us with a fatal Error (UNAUTHENTICATED, PERMISSION_DENIED,
    /// RESOURCE_EXHAUSTED, PROTOCOL_VERSION_MISMATCH), before the reconnect wait.
    std::function<void(const v1::Error& error)> on_refused;
  };

  ReconnectingClient(asio::io_context& io, ClientOptions options, v1::Hello hello, Handlers handlers);
  ~ReconnectingClient();

  void start();
  void stop();
  Session::Ptr session() const { return session_; }
  std::uint64_t connections() const { return connections_; }
  /// TCP connects tried (successful or not).
  std::uint64_t attempts() const { return attempts_; }

 private:
  asio::awaitable<void> run();

  asio::io_context& io_;
  ClientOptions options_;
  v1::Hello hello_;
  Handlers handlers_;
  asio::steady_timer wait_;
  Session::Ptr session_;
  std::uint64_t connections_ = 0;
  std::uint64_t attempts_ = 0;
  bool stopped_ = false;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace vgrasp::net

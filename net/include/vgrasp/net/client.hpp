#pragma once
// A client that connects to HOST:PORT, retries with exponential backoff while
// the server is not up (logging each retry), and reconnects after a drop.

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
  Endpoint server;
  SessionOptions session;
  std::chrono::milliseconds backoff_initial{50};
  std::chrono::milliseconds backoff_max{500};
  bool reconnect = true;  ///< false: give up after the first session ends or the first connect fails
  int max_connect_attempts = 0;  ///< 0 = unlimited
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
  };

  ReconnectingClient(asio::io_context& io, ClientOptions options, v1::Hello hello, Handlers handlers);
  ~ReconnectingClient();

  void start();
  void stop();
  Session::Ptr session() const { return session_; }
  std::uint64_t connections() const { return connections_; }

 private:
  asio::awaitable<void> run();

  asio::io_context& io_;
  ClientOptions options_;
  v1::Hello hello_;
  Handlers handlers_;
  asio::steady_timer wait_;
  Session::Ptr session_;
  std::uint64_t connections_ = 0;
  bool stopped_ = false;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace vgrasp::net

#pragma once
// TCP server for the framed protocol: accepts any number of peers, one Session
// each, and fans broadcasts out with one serialisation per message. Runs on the
// caller's io_context (single thread); broadcast() may be called from other
// threads through post_broadcast().

#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>

#include "vgrasp/net/session.hpp"

namespace vgrasp::net {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  ///< loopback by default; "0.0.0.0" to expose
  std::uint16_t port = 0;                  ///< 0 = ephemeral (see Server::port())
  std::size_t max_clients = 256;
  SessionOptions session;
  /// TLS server context (make_server_tls_context); null = plain TCP.
  std::shared_ptr<ssl::context> tls;
};

class Server {
 public:
  struct Handlers {
    std::function<void(const Session::Ptr&)> on_client_ready;
    std::function<void(const Session::Ptr&, const v1::Envelope&)> on_client_message;
    std::function<void(const Session::Ptr&, const std::string& reason)> on_client_closed;  ///< after on_client_ready only
  };

  /// Binds and listens; throws std::runtime_error naming the address on failure.
  Server(asio::io_context& io, ServerOptions options, v1::Hello hello, Handlers handlers);
  ~Server();

  void start();
  void stop();  ///< closes the acceptor and every session

  std::uint16_t port() const { return port_; }
  std::size_t client_count() const { return sessions_.size(); }
  std::size_t ready_client_count() const;
  /// Frames queued but not yet written, over all sessions.
  std::size_t queued_frames() const;
  /// Frames conflated away (replaced before being sent), over the live sessions.
  std::uint64_t frames_replaced() const;

  /// Encodes once and queues on every ready session. Call on the io thread.
  void broadcast(const v1::Envelope& envelope, Conflation key = Conflation::kNone);
  void broadcast_frame(const Frame& frame, Conflation key = Conflation::kNone);
  /// Thread-safe: posts the broadcast to the io thread.
  void post_broadcast(v1::Envelope envelope, Conflation key = Conflation::kNone);

 private:
  asio::awaitable<void> accept_loop();

  asio::io_context& io_;
  ServerOptions options_;
  v1::Hello hello_;
  Handlers handlers_;
  tcp::acceptor acceptor_;
  std::uint16_t port_ = 0;
  std::set<Session::Ptr> sessions_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace vgrasp::net

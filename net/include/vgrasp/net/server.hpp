#pragma once
// TCP server for the framed protocol: one Session per peer, broadcasts fanned out
// with one serialisation per message. Runs on the caller's io_context (single
// thread); broadcast() may be called from other threads through post_broadcast().
// Two limits keep one peer from starving the others:
//  * connections that have not yet been admitted (no Hello, wrong token, TLS
//    handshake still running) are at most `max_pending`, each for at most
//    `pending_timeout`; a new one beyond the limit pushes out the oldest;
//  * admitted sessions are at most `max_clients`; the next one gets Error
//    RESOURCE_EXHAUSTED and is dropped.
// A failing accept (out of file descriptors, say) is retried after a back-off that
// doubles up to 1 s, logged once per kind and counted. Commands are checked
// against `permissions` (auth.hpp) before the handler sees them.

#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>

#include "vgrasp/io/log.hpp"
#include "vgrasp/net/auth.hpp"
#include "vgrasp/net/session.hpp"

namespace vgrasp::net {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  ///< loopback by default; "0.0.0.0" to expose
  std::uint16_t port = 0;                  ///< 0 = ephemeral (see Server::port())
  std::size_t max_clients = 128;                        ///< admitted sessions (--max-clients)
  std::size_t max_pending = 32;                         ///< connections not yet admitted
  std::chrono::milliseconds pending_timeout{3000};      ///< TLS handshake + Hello within this
  SessionOptions session;                               ///< its hello_timeout is pending_timeout
  /// Who may send which command; payloads not listed go to the handler.
  Permissions permissions;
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
  std::size_t pending_count() const { return sessions_.size() - ready_client_count(); }
  struct Stats {
    std::uint64_t accepted = 0;
    std::uint64_t accept_errors = 0;
    std::uint64_t pending_evicted = 0;   ///< oldest unadmitted connection pushed out by a new one
    std::uint64_t refused_full = 0;      ///< authenticated, but max_clients sessions already
    std::uint64_t permission_denied = 0;
  };
  const Stats& stats() const { return stats_; }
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
  void evict_oldest_pending();

  asio::io_context& io_;
  ServerOptions options_;
  v1::Hello hello_;
  Handlers handlers_;
  tcp::acceptor acceptor_;
  std::uint16_t port_ = 0;
  std::set<Session::Ptr> sessions_;
  Stats stats_;
  log::CountedWarnings warnings_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace vgrasp::net

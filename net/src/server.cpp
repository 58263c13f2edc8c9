#include "vgrasp/net/server.hpp"

#include <stdexcept>

#include "vgrasp/io/log.hpp"

namespace vgrasp::net {

Server::Server(asio::io_context& io, ServerOptions options, v1::Hello hello, Handlers handlers)
    : io_(io), options_(std::move(options)), hello_(std::move(hello)), handlers_(std::move(handlers)), acceptor_(io) {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(options_.bind_address, ec);
  if (ec) throw std::runtime_error("--bind: '" + options_.bind_address + "' is not an IP address");
  const tcp::endpoint ep(address, options_.port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + options_.bind_address + ":" + std::to_string(options_.port) +
                             ": " + ec.message());
  port_ = acceptor_.local_endpoint().port();
}

Server::~Server() {
  *alive_ = false;
  stop();
}

void Server::start() {
  asio::co_spawn(io_, accept_loop(), asio::detached);
}

void Server::stop() {
  boost::system::error_code ec;
  acceptor_.close(ec);
  auto sessions = sessions_;
  for (const auto& s : sessions) s->close("server shutting down");
  sessions_.clear();
}

std::size_t Server::ready_client_count() const {
  std::size_t n = 0;
  for (const auto& s : sessions_) n += s->ready() ? 1 : 0;
  return n;
}

std::size_t Server::queued_frames() const {
  std::size_t n = 0;
  for (const auto& s : sessions_) n += s->queued();
  return n;
}

std::uint64_t Server::frames_replaced() const {
  std::uint64_t n = 0;
  for (const auto& s : sessions_) n += s->stats().frames_replaced;
  return n;
}

void Server::evict_oldest_pending() {
  Session::Ptr oldest;
  for (const auto& s : sessions_)
    if (!s->ready() && (!oldest || s->started() < oldest->started())) oldest = s;
  if (!oldest) return;
  ++stats_.pending_evicted;
  warnings_.warn("pending evicted", fmt::format("{} unauthenticated connections (limit {}): dropping the oldest, {}",
                                                pending_count(), options_.max_pending, oldest->peer()));
  oldest->close("dropped: too many connections waiting for their Hello");
}

asio::awaitable<void> Server::accept_loop() {
  auto alive = alive_;
  asio::steady_timer backoff_timer(io_);
  auto backoff = std::chrono::milliseconds(10);
  while (*alive && acceptor_.is_open()) {
    boost::system::error_code ec;
    tcp::socket socket = co_await acceptor_.async_accept(asio::redirect_error(asio::use_awaitable, ec));
    if (!*alive) co_return;
    if (ec) {
      if (ec == asio::error::operation_aborted) co_return;
      // E.g. EMFILE: the connection stays in the backlog and a retry at once fails
      // again. Wait, doubling up to 1 s, and say so once per kind.
      ++stats_.accept_errors;
      warnings_.warn("accept failed: " + ec.message(),
                     fmt::format("accept failed: {}; retrying with back-off up to 1 s", ec.message()));
      backoff_timer.expires_after(backoff);
      co_await backoff_timer.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
      continue;
    }
    backoff = std::chrono::milliseconds(10);
    ++stats_.accepted;
    if (pending_count() >= options_.max_pending) evict_oldest_pending();
    Session::Handlers h;
    h.admit = [this, alive](const Session::Ptr&, const v1::Hello&) -> std::string {
      if (!*alive) return "server shutting down";
      if (ready_client_count() < options_.max_clients) return {};
      ++stats_.refused_full;
      warnings_.warn("server full", fmt::format("refusing a client: {} sessions already (--max-clients)",
                                                ready_client_count()));
      return "server full: " + std::to_string(ready_client_count()) + " clients connected (limit " +
             std::to_string(options_.max_clients) + ")";
    };
    h.on_ready = [this, alive](const Session::Ptr& s) {
      if (!*alive) return;
      log::info("client {} connected: {} ({}, protocol {}.{}{}{})", s->peer(), s->peer_hello().name(),
                v1::Role_Name(s->peer_hello().role()), s->peer_hello().protocol_major(),
                s->peer_hello().protocol_minor(), s->tls_summary().empty() ? "" : ", ", s->tls_summary());
      if (handlers_.on_client_ready) handlers_.on_client_ready(s);
    };
    h.on_message = [this, alive](const Session::Ptr& s, const v1::Envelope& e, const std::string&) {
      if (!*alive) return;
      if (const std::string why = options_.permissions.check(s->peer_hello().role(), e); !why.empty()) {
        ++stats_.permission_denied;
        warnings_.warn("permission denied", fmt::format("client {}: {}", s->peer(), why));
        v1::Envelope err;
        err.mutable_error()->set_code(v1::PERMISSION_DENIED);
        err.mutable_error()->set_message(why);
        err.mutable_error()->set_request_id(request_id_of(e));
        s->send(err);
        return;
      }
      if (handlers_.on_client_message) handlers_.on_client_message(s, e);
    };
    h.on_closed = [this, alive](const Session::Ptr& s, const std::string& reason) {
      if (!*alive) return;
      if (s->ready())
        log::info("client {} disconnected: {} (sent {} frames, {} replaced)", s->peer(), reason,
                  s->stats().frames_sent, s->stats().frames_replaced);
      else
        log::debug("connection {} closed before its Hello was accepted: {}", s->peer(), reason);
      sessions_.erase(s);
      if (s->ready() && handlers_.on_client_closed) handlers_.on_client_closed(s, reason);
    };
    SessionOptions so = options_.session;
    so.hello_timeout = options_.pending_timeout;
    auto session = Session::create(std::move(socket), hello_, so, std::move(h), TlsSide{options_.tls, false, {}});
    log::debug("client {} accepted, waiting for Hello", session->peer());
    sessions_.insert(session);
    session->start();
  }
}

void Server::broadcast(const v1::Envelope& envelope, Conflation key) {
  if (sessions_.empty()) return;
  broadcast_frame(std::make_shared<const std::string>(proto::encode_delimited(envelope)), key);
}

void Server::broadcast_frame(const Frame& frame, Conflation key) {
  // Copy: a send may overflow and close a session, which erases it from sessions_.
  auto sessions = sessions_;
  for (const auto& s : sessions)
    if (s->ready()) s->send_frame(frame, key);
}

void Server::post_broadcast(v1::Envelope envelope, Conflation key) {
  auto alive = alive_;
  auto frame = std::make_shared<const std::string>(proto::encode_delimited(envelope));
  asio::post(io_, [this, alive, frame, key] {
    if (*alive) broadcast_frame(frame, key);
  });
}

}  // namespace vgrasp::net

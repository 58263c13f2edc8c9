#include "vgrasp/net/client.hpp"

#include <charconv>
#include <stdexcept>

#include "vgrasp/io/log.hpp"

namespace vgrasp::net {

Endpoint parse_endpoint(const std::string& text, const std::string& what) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
    throw std::invalid_argument(what + ": expected HOST:PORT, got '" + text + "'");
  Endpoint ep;
  ep.host = text.substr(0, colon);
  if (ep.host.size() > 2 && ep.host.front() == '[' && ep.host.back() == ']') ep.host = ep.host.substr(1, ep.host.size() - 2);
  unsigned port = 0;
  const char* first = text.data() + colon + 1;
  const char* last = text.data() + text.size();
  const auto r = std::from_chars(first, last, port);
  if (r.ec != std::errc() || r.ptr != last || port == 0 || port > 65535)
    throw std::invalid_argument(what + ": port must be 1..65535, got '" + text.substr(colon + 1) + "'");
  ep.port = static_cast<std::uint16_t>(port);
  return ep;
}

ReconnectingClient::ReconnectingClient(asio::io_context& io, ClientOptions options, v1::Hello hello,
                                       Handlers handlers)
    : io_(io), options_(std::move(options)), hello_(std::move(hello)), handlers_(std::move(handlers)), wait_(io) {}

ReconnectingClient::~ReconnectingClient() {
  *alive_ = false;
  stop();
}

void ReconnectingClient::start() { asio::co_spawn(io_, run(), asio::detached); }

void ReconnectingClient::stop() {
  stopped_ = true;
  wait_.cancel();
  if (session_) session_->close("client stopping");
}

asio::awaitable<void> ReconnectingClient::run() {
  auto alive = alive_;
  auto backoff = options_.backoff_initial;
  int attempt = 0;
  tcp::resolver resolver(io_);
  while (*alive && !stopped_) {
    ++attempt;
    boost::system::error_code ec;
    const auto endpoints = co_await resolver.async_resolve(options_.server.host, std::to_string(options_.server.port),
                                                           asio::redirect_error(asio::use_awaitable, ec));
    tcp::socket socket(io_);
    if (!ec) co_await asio::async_connect(socket, endpoints, asio::redirect_error(asio::use_awaitable, ec));
    if (!*alive || stopped_) co_return;
    if (ec) {
      if (!options_.reconnect || (options_.max_connect_attempts > 0 && attempt >= options_.max_connect_attempts)) {
        log::error("cannot connect to {}: {} (giving up after {} attempts)", options_.server.to_string(),
                   ec.message(), attempt);
        if (handlers_.on_gave_up) handlers_.on_gave_up("cannot connect to " + options_.server.to_string() + ": " + ec.message());
        co_return;
      }
      log::info("server {} not reachable ({}), retry {} in {} ms", options_.server.to_string(), ec.message(), attempt,
                backoff.count());
      wait_.expires_after(backoff);
      co_await wait_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      backoff = std::min(backoff * 2, options_.backoff_max);
      continue;
    }
    attempt = 0;
    backoff = options_.backoff_initial;
    ++connections_;
    std::string close_reason;
    Session::Handlers h;
    h.on_ready = [this, alive](const Session::Ptr& s) {
      if (!*alive) return;
      log::info("connected to {} ({} {}, protocol {}.{}{}{})", s->peer(), v1::Role_Name(s->peer_hello().role()),
                s->peer_hello().name(), s->peer_hello().protocol_major(), s->peer_hello().protocol_minor(),
                s->tls_summary().empty() ? "" : ", ", s->tls_summary());
      if (handlers_.on_connected) handlers_.on_connected(s);
    };
    h.on_message = [this, alive](const Session::Ptr& s, const v1::Envelope& e, const std::string& body) {
      if (*alive && handlers_.on_message) handlers_.on_message(s, e, body);
    };
    h.on_closed = [this, alive, &close_reason](const Session::Ptr&, const std::string& reason) {
      if (!*alive) return;
      close_reason = reason;
      wait_.cancel();
    };
    TlsSide tls{options_.tls, true,
                options_.tls_server_name.empty() ? options_.server.host : options_.tls_server_name};
    session_ = Session::create(std::move(socket), hello_, options_.session, std::move(h), std::move(tls));
    session_->start();
    while (*alive && !session_->closed()) {
      wait_.expires_at(asio::steady_timer::time_point::max());
      co_await wait_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
    if (!*alive) co_return;
    if (!session_->ready() && !options_.tls && close_reason == "peer closed the connection")
      close_reason += " before sending its Hello (a TLS server? then connect with --tls-ca)";
    session_.reset();
    log::warn("disconnected from {}: {}", options_.server.to_string(), close_reason);
    if (handlers_.on_disconnected) handlers_.on_disconnected(close_reason);
    if (stopped_) co_return;
    if (!options_.reconnect) {
      if (handlers_.on_gave_up) handlers_.on_gave_up(close_reason);
      co_return;
    }
    wait_.expires_after(options_.backoff_initial);
    co_await wait_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
  }
}

}  // namespace vgrasp::net

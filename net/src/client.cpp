#include "vgrasp/net/client.hpp"

#include <charconv>
#include <random>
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

namespace {
// Half the back-off plus a uniformly random part of the other half ("equal jitter").
std::chrono::milliseconds jittered(std::chrono::milliseconds backoff, std::mt19937_64& rng) {
  const auto half = backoff.count() / 2;
  return std::chrono::milliseconds(half + std::uniform_int_distribution<long long>(0, backoff.count() - half)(rng));
}
bool is_refusal(v1::ErrorCode c) {
  return c == v1::UNAUTHENTICATED || c == v1::PERMISSION_DENIED || c == v1::RESOURCE_EXHAUSTED ||
         c == v1::PROTOCOL_VERSION_MISMATCH;
}
}  // namespace

asio::awaitable<void> ReconnectingClient::run() {
  auto alive = alive_;
  auto backoff = options_.backoff_initial;
  std::mt19937_64 rng(std::random_device{}());
  // Since when nothing the server accepted: the back-off's cap grows after backoff_patience.
  auto failing_since = std::chrono::steady_clock::now();
  const auto cap = [&] {
    return std::chrono::steady_clock::now() - failing_since < options_.backoff_patience
               ? std::min(options_.backoff_max_early, options_.backoff_max)
               : options_.backoff_max;
  };
  int attempt = 0;
  tcp::resolver resolver(io_);
  while (*alive && !stopped_) {
    ++attempt;
    ++attempts_;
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
      const auto wait = jittered(backoff, rng);
      log::info("server {} not reachable ({}), retry {} in {} ms", options_.server.to_string(), ec.message(), attempt,
                wait.count());
      wait_.expires_after(wait);
      co_await wait_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      backoff = std::min(backoff * 2, cap());
      continue;
    }
    attempt = 0;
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
    // The back-off starts over only after a session the server accepted.
    const bool accepted = session_->accepted_by_peer();
    const std::optional<v1::Error> refusal =
        session_->peer_error() && session_->peer_error()->fatal() && is_refusal(session_->peer_error()->code())
            ? session_->peer_error()
            : std::nullopt;
    session_.reset();
    if (refusal) {
      close_reason = "refused by the server: " + v1::ErrorCode_Name(refusal->code()) + ": " + refusal->message();
      log::error("{}: {}", options_.server.to_string(), close_reason);
      if (handlers_.on_refused) handlers_.on_refused(*refusal);
    } else {
      log::warn("disconnected from {}: {}", options_.server.to_string(), close_reason);
    }
    if (handlers_.on_disconnected) handlers_.on_disconnected(close_reason);
    if (stopped_) co_return;
    if (!options_.reconnect || (refusal && options_.give_up_when_refused)) {
      if (handlers_.on_gave_up) handlers_.on_gave_up(close_reason);
      co_return;
    }
    if (accepted) {
      backoff = options_.backoff_initial;
      failing_since = std::chrono::steady_clock::now();
    }
    const auto wait = jittered(backoff, rng);
    if (!accepted) log::info("reconnecting to {} in {} ms", options_.server.to_string(), wait.count());
    wait_.expires_after(wait);
    co_await wait_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    if (!accepted) backoff = std::min(backoff * 2, cap());
  }
}

}  // namespace vgrasp::net

#include "vgrasp/net/session.hpp"

#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include "vgrasp/io/log.hpp"
#include "vgrasp/proto/convert.hpp"

namespace vgrasp::net {

using asio::awaitable;
using asio::redirect_error;
using asio::use_awaitable;

std::int64_t wall_time_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

v1::Hello make_hello(v1::Role role, std::string name, std::string auth_token) {
  v1::Hello h;
  h.set_protocol_major(proto::kProtocolMajor);
  h.set_protocol_minor(proto::kProtocolMinor);
  h.set_role(role);
  h.set_name(std::move(name));
  h.set_software_version("vgrasp 0.1.0");
  h.set_auth_token(std::move(auth_token));
  return h;
}

Session::Ptr Session::create(tcp::socket socket, v1::Hello local_hello, SessionOptions options, Handlers handlers,
                             TlsSide tls) {
  return Ptr(new Session(std::move(socket), std::move(local_hello), options, std::move(handlers), std::move(tls)));
}

Session::Session(tcp::socket socket, v1::Hello local_hello, SessionOptions options, Handlers handlers, TlsSide tls)
    : tls_side_(std::move(tls)),
      options_(options),
      handlers_(std::move(handlers)),
      protocol_(std::move(local_hello), ProtocolOptions{options.max_hello_bytes, options.max_message_bytes, options.tokens,
                                                        options.heartbeat_period.count() > 0, default_payload_limits()}),
      queue_(options.max_queued_frames),
      wake_writer_(socket.get_executor()),
      tick_(socket.get_executor()),
      read_buffer_(1024) {  // small until the peer is authenticated (grown on ready)
  boost::system::error_code ec;
  const auto ep = socket.remote_endpoint(ec);
  peer_ = ec ? std::string("(unknown peer)") : ep.address().to_string() + ":" + std::to_string(ep.port());
  socket.set_option(tcp::no_delay(true), ec);
  if (options_.socket_send_buffer_bytes > 0)
    socket.set_option(asio::socket_base::send_buffer_size(options_.socket_send_buffer_bytes), ec);
  if (tls_side_) {
    tls_.emplace(std::move(socket), *tls_side_.context);
    if (tls_side_.client && !tls_side_.verify_name.empty()) {
      SSL* ssl = tls_->native_handle();
      const std::string& name = tls_side_.verify_name;
      boost::system::error_code addr_ec;
      asio::ip::make_address(name, addr_ec);
      if (!addr_ec) {
        X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(ssl), name.c_str());  // an IP: match the certificate's IP SAN
      } else {
        SSL_set_tlsext_host_name(ssl, name.c_str());  // SNI
        SSL_set1_host(ssl, name.c_str());             // and the certificate must carry the name
      }
    }
  } else {
    plain_.emplace(std::move(socket));
  }
}

Session::~Session() = default;

// Bridges the protocol's requests to this session's queue and handlers.
class Session::ProtocolSink final : public SessionProtocol::Sink {
 public:
  explicit ProtocolSink(Session& s) : s_(s) {}
  void send(const v1::Envelope& e) override { s_.send(e); }  // never conflated: the first clock echo
  std::string admit(const v1::Hello& h) override {
    return s_.handlers_.admit ? s_.handlers_.admit(s_.shared_from_this(), h) : std::string();
  }
  void ready() override {
    s_.read_buffer_.resize(64 * 1024);
    // A player replays recorded time and sends no heartbeats of its own: its silences
    // are the recording's, not a dead peer.
    if (s_.protocol_.peer_hello().role() == v1::ROLE_PLAYER) s_.options_.silence_timeout = std::chrono::milliseconds(0);
    if (s_.handlers_.on_ready) s_.handlers_.on_ready(s_.shared_from_this());
  }
  void message(const v1::Envelope& e, const std::string& body) override {
    if (s_.handlers_.on_message) s_.handlers_.on_message(s_.shared_from_this(), e, body);
  }
  void fail(v1::ErrorCode code, const std::string& message) override { s_.fail(code, message); }
  bool open() const override { return !s_.closed_ && !s_.closing_; }

 private:
  Session& s_;
};

void Session::start() {
  started_ = last_received_ = std::chrono::steady_clock::now();
  send(protocol_.hello(now_ns()));  // queued; written once the (TLS) connection is up
  auto self = shared_from_this();
  asio::co_spawn(socket().get_executor(), [self] { return self->handshake_then_run(); }, asio::detached);
  asio::co_spawn(socket().get_executor(), [self] { return self->timer_loop(); }, asio::detached);
}

awaitable<void> Session::handshake_then_run() {
  auto self = shared_from_this();
  if (tls_) {
    boost::system::error_code ec;
    co_await tls_->async_handshake(tls_side_.client ? ssl::stream_base::client : ssl::stream_base::server,
                                   redirect_error(use_awaitable, ec));
    if (closed_) co_return;
    if (ec) {
      const std::string why = "TLS handshake failed: " + describe_tls_error(ec, tls_->native_handle());
      log::warn("peer {}: {}", peer_, why);
      close(why);
      co_return;
    }
    tls_established_ = true;
    SSL* ssl = tls_->native_handle();
    tls_summary_ = std::string(SSL_get_version(ssl)) + " " + SSL_get_cipher_name(ssl);
    if (X509* cert = SSL_get1_peer_certificate(ssl)) {
      char name[256] = {};
      X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, name, sizeof name);
      tls_summary_ += std::string(", peer certificate CN=") + name;
      X509_free(cert);
    }
  }
  asio::co_spawn(socket().get_executor(), [self] { return self->read_loop(); }, asio::detached);
  asio::co_spawn(socket().get_executor(), [self] { return self->write_loop(); }, asio::detached);
}

bool Session::send(const v1::Envelope& envelope, Conflation key) {
  return send_frame(std::make_shared<const std::string>(proto::encode_delimited(envelope)), key);
}

bool Session::send_frame(Frame frame, Conflation key) {
  if (closed_ || closing_) return false;
  const auto r = queue_.push(std::move(frame), key);
  if (r == SendQueue::PushResult::kOverflow) {
    close("send queue overflow (" + std::to_string(queue_.size()) + " frames): peer not reading");
    return false;
  }
  if (r == SendQueue::PushResult::kReplaced) ++stats_.frames_replaced;
  wake_writer_.cancel();
  return true;
}

void Session::fail(v1::ErrorCode code, const std::string& message) {
  if (closed_ || closing_) return;
  log::warn("peer {}: protocol error, closing: {}", peer_, message);
  v1::Envelope e;
  auto* err = e.mutable_error();
  err->set_code(code);
  err->set_message(message);
  err->set_fatal(true);
  send(e);
  close_after_flush();
}

void Session::close_after_flush() {
  closing_ = true;
  flush_deadline_ = std::chrono::steady_clock::now() + options_.flush_timeout;
  wake_writer_.cancel();
  tick_.cancel();
}

void Session::close(const std::string& reason) {
  if (closed_) return;
  closed_ = true;
  boost::system::error_code ec;
  socket().shutdown(tcp::socket::shutdown_both, ec);
  socket().close(ec);
  wake_writer_.cancel();
  tick_.cancel();
  if (handlers_.on_closed) {
    auto h = std::move(handlers_.on_closed);
    h(shared_from_this(), reason);
  }
  handlers_ = {};
}

awaitable<void> Session::read_loop() {
  auto self = shared_from_this();
  std::string body;
  while (!closed_) {
    boost::system::error_code ec;
    const std::size_t n =
        tls_ ? co_await tls_->async_read_some(asio::buffer(read_buffer_), redirect_error(use_awaitable, ec))
             : co_await plain_->async_read_some(asio::buffer(read_buffer_), redirect_error(use_awaitable, ec));
    if (closed_) break;
    if (ec) {
      // A TLS peer that closes its socket without close_notify reads as a truncated stream.
      if (ec == asio::error::eof || ec == asio::error::connection_reset || ec == ssl::error::stream_truncated) {
        if (const std::string partial = protocol_.finish(); !partial.empty())
          close("disconnected mid-message: " + partial);
        else
          close(ec == asio::error::eof ? "peer closed the connection" : "connection reset by peer");
      } else {
        close("read failed: " + (tls_ ? describe_tls_error(ec, nullptr) : ec.message()));
      }
      break;
    }
    if (closing_) continue;  // draining: ignore anything further from a peer we are dropping
    stats_.bytes_received += n;
    last_received_ = std::chrono::steady_clock::now();
    const auto frames_before = protocol_.frames_received();
    ProtocolSink sink(*this);
    protocol_.feed(read_buffer_.data(), n, now_ns(), sink);
    stats_.frames_received += protocol_.frames_received() - frames_before;
    stats_.unknown_payloads = protocol_.unknown_payloads();
  }
}

awaitable<void> Session::write_loop() {
  auto self = shared_from_this();
  std::vector<Frame> batch;
  std::vector<asio::const_buffer> buffers;
  while (!closed_) {
    if (queue_.empty()) {
      if (closing_) {
        close("closed after protocol error");
        break;
      }
      boost::system::error_code ec;
      wake_writer_.expires_at(asio::steady_timer::time_point::max());
      co_await wake_writer_.async_wait(redirect_error(use_awaitable, ec));
      continue;
    }
    batch.clear();
    buffers.clear();
    queue_.pop_batch(batch, 64, 1 << 20);
    std::size_t bytes = 0;
    for (const auto& f : batch) {
      buffers.emplace_back(asio::buffer(*f));
      bytes += f->size();
    }
    boost::system::error_code ec;
    in_flight_ = batch.size();
    if (tls_)
      co_await asio::async_write(*tls_, buffers, redirect_error(use_awaitable, ec));
    else
      co_await asio::async_write(*plain_, buffers, redirect_error(use_awaitable, ec));
    in_flight_ = 0;
    if (closed_) break;
    if (ec) {
      close("write failed: " + ec.message());
      break;
    }
    stats_.frames_sent += batch.size();
    stats_.bytes_sent += bytes;
  }
}

awaitable<void> Session::timer_loop() {
  auto self = shared_from_this();
  auto next_heartbeat = std::chrono::steady_clock::now() + options_.heartbeat_period;
  while (!closed_) {
    const auto now = std::chrono::steady_clock::now();
    if (closing_) {
      if (now >= flush_deadline_) {
        close("closed after protocol error (peer did not take the error message in time)");
        break;
      }
      tick_.expires_at(flush_deadline_);
    } else {
      if (tls_ && !tls_established_ && now - started_ > options_.hello_timeout) {
        close("no TLS handshake within " + std::to_string(options_.hello_timeout.count()) + " ms");
        break;
      }
      if (!ready() && now - started_ > options_.hello_timeout) {
        fail(v1::UNEXPECTED_MESSAGE, "no Hello received within " +
                                         std::to_string(options_.hello_timeout.count()) + " ms");
        continue;
      }
      if (options_.silence_timeout.count() > 0 && now - last_received_ > options_.silence_timeout) {
        close("peer silent for more than " + std::to_string(options_.silence_timeout.count()) + " ms");
        break;
      }
      if (ready() && options_.heartbeat_period.count() > 0 && now >= next_heartbeat) {
        send(protocol_.heartbeat(now_ns()), Conflation::kHeartbeat);
        next_heartbeat = now + options_.heartbeat_period;
      }
      // Before the Hello there is no heartbeat to send: do not wake for one (a due time
      // left in the past would spin this loop until the Hello deadline).
      if (options_.heartbeat_period.count() <= 0) next_heartbeat = now + std::chrono::hours(1);
      if (!ready()) next_heartbeat = std::max(next_heartbeat, now + options_.heartbeat_period);
      auto wake = next_heartbeat;
      if (!ready()) wake = std::min(wake, started_ + options_.hello_timeout + std::chrono::milliseconds(1));
      if (options_.silence_timeout.count() > 0)
        wake = std::min(wake, last_received_ + options_.silence_timeout + std::chrono::milliseconds(1));
      tick_.expires_at(wake);
    }
    boost::system::error_code ec;
    co_await tick_.async_wait(redirect_error(use_awaitable, ec));
  }
}

}  // namespace vgrasp::net

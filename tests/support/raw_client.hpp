#pragma once
// A deliberately simple blocking client for the integration tests: it can speak
// the protocol correctly, or misbehave on purpose (garbage, partial frames,
// wrong versions, never reading).

#include <poll.h>

#include <chrono>
#include <optional>
#include <string>

#include "vgrasp/net/asio.hpp"
#include "vgrasp/net/session.hpp"
#include "vgrasp/proto/codec.hpp"

namespace vgrasp::testing {

class RawClient {
 public:
  /// `receive_buffer_bytes` > 0 shrinks SO_RCVBUF (set before connecting) so a
  /// client that never reads stalls the server's writes quickly.
  explicit RawClient(std::uint16_t port, int receive_buffer_bytes = 0) : socket_(io_) {
    socket_.open(net::tcp::v4());
    if (receive_buffer_bytes > 0)
      socket_.set_option(net::asio::socket_base::receive_buffer_size(receive_buffer_bytes));
    socket_.connect({net::asio::ip::make_address("127.0.0.1"), port});
    socket_.set_option(net::tcp::no_delay(true));
  }

  void send_bytes(const std::string& bytes) { net::asio::write(socket_, net::asio::buffer(bytes)); }
  void send(const v1::Envelope& e) { send_bytes(proto::encode_delimited(e)); }
  void send_hello(std::uint32_t major = proto::kProtocolMajor, const std::string& token = {},
                  v1::Role role = v1::ROLE_INSPECTOR) {
    v1::Envelope e;
    *e.mutable_hello() = net::make_hello(role, "raw test client");
    e.mutable_hello()->set_protocol_major(major);
    e.mutable_hello()->set_auth_token(token);
    e.mutable_hello()->set_sender_time_ns(net::wall_time_ns());
    send(e);
  }
  /// A Hello as a peer that may send commands (SetTarget, ModelRequest).
  void send_operator_hello(const std::string& token = {}) { send_hello(proto::kProtocolMajor, token, v1::ROLE_OPERATOR); }

  /// Next envelope, or nullopt at end of stream / timeout / decode error.
  std::optional<v1::Envelope> next(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    v1::Envelope e;
    while (true) {
      const auto st = decoder_.next(e);
      if (st == proto::FrameDecoder::Status::kFrame) return e;
      if (st == proto::FrameDecoder::Status::kError) return std::nullopt;
      if (eof_ || std::chrono::steady_clock::now() > deadline) return std::nullopt;
      fill(20);
    }
  }

  /// Reads what is available, waiting at most `wait_ms` (so a silent server cannot hang a test).
  void fill(int wait_ms) {
    ::pollfd p{socket_.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) return;
    char buf[65536];
    boost::system::error_code ec;
    const std::size_t n = socket_.read_some(net::asio::buffer(buf), ec);
    if (ec) {
      eof_ = true;
      return;
    }
    decoder_.feed(buf, n);
  }

  /// Next frame's raw body bytes (no parsing), or nullopt at end / timeout.
  std::optional<std::string> next_raw(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string body;
    while (true) {
      const auto st = decoder_.next_raw(body);
      if (st == proto::FrameDecoder::Status::kFrame) return body;
      if (st == proto::FrameDecoder::Status::kError) return std::nullopt;
      if (eof_ || std::chrono::steady_clock::now() > deadline) return std::nullopt;
      fill(20);
    }
  }

  /// Next envelope of the given payload case, skipping others.
  std::optional<v1::Envelope> next_of(v1::Envelope::PayloadCase kind,
                                      std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto e = next(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
      if (!e) return std::nullopt;
      if (e->payload_case() == kind) return e;
    }
    return std::nullopt;
  }

  /// True when the server closed the connection within the timeout (after any pending frames).
  bool closed_by_peer(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!next(std::chrono::milliseconds(50)) && eof_) return true;
    }
    return false;
  }

  void close() {
    boost::system::error_code ec;
    socket_.close(ec);
  }

 private:
  net::asio::io_context io_;
  net::tcp::socket socket_;
  proto::FrameDecoder decoder_;
  bool eof_ = false;
};

}  // namespace vgrasp::testing

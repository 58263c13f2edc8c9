#pragma once
// One framed-protocol connection (either side): sends our Hello first, expects
// the peer's Hello before anything else, checks the major version, then hands
// every envelope to the handler. One write in flight, a bounded conflating send
// queue (send_queue.hpp), periodic Heartbeats, a Hello deadline and an optional
// silence watchdog. Protocol violations are answered with a fatal Error and the
// connection is closed after a short flush; nothing a peer sends can throw out
// of the session. With TLS (tls.hpp) the handshake comes first, bounded by the
// Hello deadline; a failed handshake closes the connection before a single
// protocol byte is read or written. All member functions must be called on the io_context's
// (single) thread; the session keeps itself alive while its coroutines run.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vgrasp/net/asio.hpp"
#include "vgrasp/net/send_queue.hpp"
#include "vgrasp/net/tls.hpp"
#include "vgrasp/proto/codec.hpp"

namespace vgrasp::net {

struct SessionOptions {
  std::size_t max_message_bytes = proto::kDefaultMaxMessageBytes;
  std::size_t max_queued_frames = 256;                    ///< FIFO bound before the peer is dropped
  std::chrono::milliseconds heartbeat_period{1000};   ///< 0 = send none (inspect play replays recorded ones)
  std::chrono::milliseconds hello_timeout{5000};          ///< peer must send Hello within this
  std::chrono::milliseconds silence_timeout{0};           ///< 0 = off; else close when nothing arrives this long
  std::chrono::milliseconds flush_timeout{1000};          ///< after a fatal Error, close within this
  int socket_send_buffer_bytes = 0;                       ///< SO_SNDBUF; 0 = the OS default
  /// When not empty, the peer's Hello must carry this auth_token (compared in
  /// constant time); otherwise it gets Error UNAUTHENTICATED and is dropped.
  std::string required_token;
};

struct SessionStats {
  std::uint64_t frames_received = 0;
  std::uint64_t bytes_received = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t bytes_sent = 0;
  std::uint64_t frames_replaced = 0;   ///< conflated before being sent
  std::uint64_t unknown_payloads = 0;  ///< envelopes from a newer minor version, ignored
};

/// Wall-clock nanoseconds since the Unix epoch (the protocol's time base).
std::int64_t wall_time_ns();

v1::Hello make_hello(v1::Role role, std::string name);

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Ptr = std::shared_ptr<Session>;
  struct Handlers {
    std::function<void(const Ptr&)> on_ready;                          ///< valid peer Hello received
    std::function<void(const Ptr&, const v1::Envelope&, const std::string& body)> on_message;
    std::function<void(const Ptr&, const std::string& reason)> on_closed;  ///< exactly once
  };

  static Ptr create(tcp::socket socket, v1::Hello local_hello, SessionOptions options, Handlers handlers,
                    TlsSide tls = {});
  ~Session();

  void start();

  /// Queues an envelope (encoded here). False when the session is closed or the
  /// queue overflowed (then the session closes itself with a reason).
  bool send(const v1::Envelope& envelope, Conflation key = Conflation::kNone);
  /// Queues an already encoded frame (varint length + body), shared between peers.
  bool send_frame(Frame frame, Conflation key = Conflation::kNone);

  /// Sends a fatal Error with `code` and `message`, then closes after the flush.
  void fail(v1::ErrorCode code, const std::string& message);
  /// Closes now (queued frames are dropped).
  void close(const std::string& reason);

  bool ready() const { return ready_; }
  bool closed() const { return closed_; }
  const v1::Hello& peer_hello() const { return peer_hello_; }
  const std::string& peer() const { return peer_; }
  /// "TLSv1.3 TLS_AES_256_GCM_SHA384, peer CN=…" once the handshake is done; empty on plain TCP.
  const std::string& tls_summary() const { return tls_summary_; }
  const SessionStats& stats() const { return stats_; }
  /// Frames queued or being written.
  std::size_t queued() const { return queue_.size() + in_flight_; }

 private:
  Session(tcp::socket socket, v1::Hello local_hello, SessionOptions options, Handlers handlers, TlsSide tls);
  tcp::socket& socket() { return tls_ ? tls_->next_layer() : *plain_; }
  asio::awaitable<void> handshake_then_run();
  asio::awaitable<void> read_loop();
  asio::awaitable<void> write_loop();
  asio::awaitable<void> timer_loop();
  void handle_frame(const std::string& body);
  void close_after_flush();

  std::optional<tcp::socket> plain_;                   // exactly one of plain_ and tls_ is set
  std::optional<ssl::stream<tcp::socket>> tls_;
  TlsSide tls_side_;
  std::string tls_summary_;
  bool tls_established_ = false;
  v1::Hello local_hello_;
  v1::Hello peer_hello_;
  SessionOptions options_;
  Handlers handlers_;
  std::string peer_;
  proto::FrameDecoder decoder_;
  SendQueue queue_;
  asio::steady_timer wake_writer_;
  asio::steady_timer tick_;
  std::vector<char> read_buffer_;
  std::chrono::steady_clock::time_point started_, last_received_, flush_deadline_;
  std::uint64_t heartbeat_sequence_ = 0;
  std::size_t in_flight_ = 0;
  bool ready_ = false;
  bool closing_ = false;  // flush queued frames, then close
  bool closed_ = false;
  SessionStats stats_;
};

}  // namespace vgrasp::net

#pragma once
// One framed-protocol connection (either side): the sockets and timers around a
// SessionProtocol (session_protocol.hpp: Hello, version, token, frame caps, clock
// echoes), which hands every envelope to the handler. One write in flight, a bounded conflating send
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
#include "vgrasp/net/session_protocol.hpp"
#include "vgrasp/net/tls.hpp"
#include "vgrasp/proto/codec.hpp"

namespace vgrasp::net {

struct SessionOptions {
  std::size_t max_message_bytes = proto::kDefaultMaxMessageBytes;  ///< once the peer's Hello is accepted
  std::size_t max_hello_bytes = proto::kDefaultMaxHelloBytes;      ///< until then
  std::size_t max_queued_frames = 256;                    ///< FIFO bound before the peer is dropped
  std::chrono::milliseconds heartbeat_period{1000};   ///< 0 = send none (inspect play replays recorded ones)
  std::chrono::milliseconds hello_timeout{5000};          ///< peer must send Hello within this
  std::chrono::milliseconds silence_timeout{0};           ///< 0 = off; else close when nothing arrives this long
                                                          ///< (clients default to kClientSilenceTimeout)
  std::chrono::milliseconds flush_timeout{1000};          ///< after a fatal Error, close within this
  int socket_send_buffer_bytes = 0;                       ///< SO_SNDBUF; 0 = the OS default
  /// When not empty, the peer's Hello must carry the token of one of these grants
  /// (bound to its role where the grant names one; auth.hpp); otherwise it gets Error
  /// UNAUTHENTICATED and is dropped.
  std::vector<TokenGrant> tokens;
  /// The clock the protocol's time stamps use; unset = wall_time_ns(). Tests give a
  /// server a clock of its own to check that peers measure the offset.
  std::function<std::int64_t()> wall_clock;
};

/// A client's default silence timeout: three of the servers' default 1 s heartbeats
/// and a half: a peer that vanished without closing (half-open TCP) is noticed in
/// seconds instead of when TCP gives up.
inline constexpr std::chrono::milliseconds kClientSilenceTimeout{3500};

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

v1::Hello make_hello(v1::Role role, std::string name, std::string auth_token = {});

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Ptr = std::shared_ptr<Session>;
  struct Handlers {
    /// The peer's Hello passed version and token: empty to admit it, or why not (it then
    /// gets Error RESOURCE_EXHAUSTED and is dropped). Unset: everyone is admitted.
    std::function<std::string(const Ptr&, const v1::Hello&)> admit;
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

  bool ready() const { return protocol_.ready(); }
  bool closed() const { return closed_; }
  const v1::Hello& peer_hello() const { return protocol_.peer_hello(); }
  /// The peer accepted us (it sent something other than its Hello or an Error).
  bool accepted_by_peer() const { return protocol_.accepted_by_peer(); }
  /// The last Error the peer sent, e.g. UNAUTHENTICATED before it dropped us.
  const std::optional<v1::Error>& peer_error() const { return protocol_.peer_error(); }
  /// The peer's clock against ours (nullopt until the first echo; never from a peer
  /// older than protocol 1.4).
  std::optional<ClockEstimate> clock() const { return protocol_.clock(); }
  /// When the connection was accepted or made (steady clock).
  std::chrono::steady_clock::time_point started() const { return started_; }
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
  void close_after_flush();
  std::int64_t now_ns() const { return options_.wall_clock ? options_.wall_clock() : wall_time_ns(); }
  class ProtocolSink;

  std::optional<tcp::socket> plain_;                   // exactly one of plain_ and tls_ is set
  std::optional<ssl::stream<tcp::socket>> tls_;
  TlsSide tls_side_;
  std::string tls_summary_;
  bool tls_established_ = false;
  SessionOptions options_;
  Handlers handlers_;
  std::string peer_;
  SessionProtocol protocol_;
  SendQueue queue_;
  asio::steady_timer wake_writer_;
  asio::steady_timer tick_;
  std::vector<char> read_buffer_;
  std::chrono::steady_clock::time_point started_, last_received_, flush_deadline_;
  std::size_t in_flight_ = 0;
  bool closing_ = false;  // flush queued frames, then close
  bool closed_ = false;
  SessionStats stats_;
};

}  // namespace vgrasp::net

#pragma once
// The framed protocol's per-connection state machine without any I/O (the Session
// in session.hpp does the sockets; the session fuzzer drives this directly):
//  * until the peer's Hello is accepted, frames above `max_hello_bytes` (4 KiB) are
//    refused, so an unauthenticated peer cannot make us buffer megabytes;
//    afterwards `max_message_bytes`, and per payload `max_payload_bytes` (commands,
//    heartbeats and observations are small: 64 KiB; camera frames and modelling
//    messages may use the whole cap);
//  * the first frame must be a Hello of our major version carrying a token of
//    `tokens` (auth.hpp) when there are any; a second Hello is an error;
//  * once the Hello is accepted we send a Heartbeat echoing its time stamp (clock
//    offset, clock_sync.hpp) before anything else, and every Heartbeat we send
//    echoes the newest time stamp received;
//  * envelopes with an unknown payload (a newer minor version) are counted, not
//    delivered.
// A violation calls Sink::fail once and the protocol takes nothing further.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vgrasp/net/auth.hpp"
#include "vgrasp/net/clock_sync.hpp"
#include "vgrasp/proto/codec.hpp"

namespace vgrasp::net {

/// 64 KiB for every payload but the camera frames and images and the modelling messages.
std::map<v1::Envelope::PayloadCase, std::size_t> default_payload_limits();

struct ProtocolOptions {
  std::size_t max_hello_bytes = proto::kDefaultMaxHelloBytes;
  std::size_t max_message_bytes = proto::kDefaultMaxMessageBytes;
  /// Empty: no authentication. Otherwise the peer's Hello must carry one of these.
  std::vector<TokenGrant> tokens;
  /// Answer the peer's Hello with a clock echo. Off for a player, which replays the
  /// recorded heartbeats instead of sending its own.
  bool clock_echo = true;
  /// Per payload, the largest frame taken (beyond max_message_bytes); not listed: no
  /// limit of its own.
  std::map<v1::Envelope::PayloadCase, std::size_t> max_payload_bytes = default_payload_limits();
};

class SessionProtocol {
 public:
  /// What the protocol asks of its owner; called synchronously from feed().
  struct Sink {
    virtual ~Sink() = default;
    virtual void send(const v1::Envelope& e) = 0;
    /// The peer's Hello passed version and token checks: empty to admit it, or why not
    /// (the session then fails with RESOURCE_EXHAUSTED, e.g. a full server).
    virtual std::string admit(const v1::Hello&) { return {}; }
    virtual void ready() = 0;
    virtual void message(const v1::Envelope& e, const std::string& body) = 0;
    /// Fatal: answer with Error `code` and close. Called at most once.
    virtual void fail(v1::ErrorCode code, const std::string& message) = 0;
    /// False once the owner closed: feed() stops delivering.
    virtual bool open() const { return true; }
  };

  SessionProtocol(v1::Hello local_hello, ProtocolOptions options);

  /// Our Hello, stamped with `now_ns` (our clock); send it first.
  v1::Envelope hello(std::int64_t now_ns);
  /// A Heartbeat stamped `now_ns`, echoing the newest peer time stamp not yet echoed.
  v1::Envelope heartbeat(std::int64_t now_ns);

  /// Bytes from the peer that arrived at `now_ns` (our clock).
  void feed(const void* data, std::size_t size, std::int64_t now_ns, Sink& sink);
  /// The peer closed: a partial frame left over is reported (the reason), else empty.
  std::string finish();

  bool ready() const { return ready_; }
  bool failed() const { return failed_; }
  /// The peer took our Hello: it sent a message other than Hello or Error after its own.
  bool accepted_by_peer() const { return accepted_by_peer_; }
  const v1::Hello& peer_hello() const { return peer_hello_; }
  /// The last Error the peer sent (e.g. UNAUTHENTICATED before it closed on us).
  const std::optional<v1::Error>& peer_error() const { return peer_error_; }
  std::optional<ClockEstimate> clock() const { return clock_.estimate(); }
  std::uint64_t frames_received() const { return frames_; }
  std::uint64_t unknown_payloads() const { return unknown_; }
  std::size_t buffered_bytes() const { return decoder_.buffered_bytes(); }

 private:
  void handle(const std::string& body, std::int64_t now_ns, Sink& sink);
  void fail(Sink& sink, v1::ErrorCode code, const std::string& message);
  void note_peer_time(std::int64_t peer_ns, std::int64_t now_ns);

  v1::Hello local_hello_;
  ProtocolOptions options_;
  proto::FrameDecoder decoder_;
  v1::Hello peer_hello_;
  std::optional<v1::Error> peer_error_;
  ClockSync clock_;
  std::int64_t echo_t1_ = 0, echo_t2_ = 0;  ///< newest peer time stamp and when it arrived
  std::uint64_t heartbeat_sequence_ = 0;
  std::uint64_t frames_ = 0, unknown_ = 0;
  bool ready_ = false, failed_ = false, accepted_by_peer_ = false;
};

}  // namespace vgrasp::net

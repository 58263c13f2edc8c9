// libFuzzer target: the framed protocol's per-connection state machine
// (SessionProtocol) fed a whole connection's bytes, cut into pieces whose sizes the
// input also chooses, with tokens bound to roles configured. Invariants, each a trap:
//  * nothing is delivered before the peer's Hello was accepted, or after a failure;
//  * Sink::fail is called at most once, and a failed protocol takes nothing more;
//  * an accepted peer carried a token of the grants, valid for the role it declared;
//  * before the Hello no frame longer than max_hello_bytes is buffered for;
//  * a clock estimate only ever comes from an echo of a time stamp we sent.
// Heartbeats are made between pieces, as the session's timer would.
#include <cstdint>
#include <string>

#include "vgrasp/net/session_protocol.hpp"

using namespace vgrasp;

namespace {

struct CheckingSink : net::SessionProtocol::Sink {
  const net::SessionProtocol* p = nullptr;
  int fails = 0;
  bool failed = false;
  std::uint64_t delivered = 0;
  void send(const v1::Envelope& e) override {
    if (!e.has_heartbeat()) __builtin_trap();  // the protocol only ever sends clock echoes itself
  }
  void ready() override {
    if (failed) __builtin_trap();
  }
  void message(const v1::Envelope& e, const std::string&) override {
    if (!p->ready() || failed) __builtin_trap();
    if (e.payload_case() == v1::Envelope::kHello || e.payload_case() == v1::Envelope::PAYLOAD_NOT_SET) __builtin_trap();
    ++delivered;
  }
  void fail(v1::ErrorCode, const std::string& m) override {
    if (++fails > 1 || m.empty()) __builtin_trap();
    failed = true;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<net::TokenGrant> grants{{"control-client-token-0001", v1::ROLE_CONTROL_CLIENT, "cc"},
                                                   {"any-role-token-000000001", std::nullopt, "any"}};
  if (size < 2) return 0;
  // First byte: with or without authentication; then the stream.
  net::ProtocolOptions o;
  o.max_hello_bytes = 256;
  o.max_message_bytes = 4096;
  if (data[0] & 1) o.tokens = grants;
  v1::Hello local;
  local.set_protocol_major(1);
  local.set_role(v1::ROLE_VISION_SERVER);
  net::SessionProtocol p(local, o);
  CheckingSink sink;
  sink.p = &p;
  std::int64_t now = 1'000'000;
  (void)p.hello(now);
  std::size_t i = 1;
  while (i < size) {
    // Each piece: a length byte (1..64), then that many bytes of the stream.
    const std::size_t n = std::min<std::size_t>(1 + data[i] % 64, size - i - 1);
    ++i;
    const bool before = p.ready();
    p.feed(data + i, n, now, sink);
    i += n;
    now += 1'000'000;
    // Before the Hello: at most one capped frame, its prefix and the rest of one piece.
    if (!p.ready() && !p.failed() && p.buffered_bytes() > o.max_hello_bytes + 10 + 64) __builtin_trap();
    if (!before && p.ready()) {
      if (!net::check_token(o.tokens, p.peer_hello()).empty()) __builtin_trap();
    }
    if (p.ready() && !p.failed()) (void)p.heartbeat(now);
    if (const auto c = p.clock(); c && c->round_trip_ns < 0) __builtin_trap();
  }
  if (sink.failed != p.failed()) __builtin_trap();
  return 0;
}

#include "vgrasp/net/session_protocol.hpp"

#include "vgrasp/proto/convert.hpp"

namespace vgrasp::net {

std::map<v1::Envelope::PayloadCase, std::size_t> default_payload_limits() {
  std::map<v1::Envelope::PayloadCase, std::size_t> m;
  const std::size_t small = 64u << 10;
  for (int n = 1; n <= 79; ++n) {
    const auto* field = v1::Envelope::descriptor()->FindFieldByNumber(n);
    if (!field) continue;
    const auto payload = static_cast<v1::Envelope::PayloadCase>(n);
    if (payload == v1::Envelope::kSimCameraFrame || payload == v1::Envelope::kCameraImage ||
        payload == v1::Envelope::kModelRequest || payload == v1::Envelope::kModelResult)
      continue;
    m[payload] = small;
  }
  return m;
}

SessionProtocol::SessionProtocol(v1::Hello local_hello, ProtocolOptions options)
    : local_hello_(std::move(local_hello)), options_(std::move(options)), decoder_(options_.max_hello_bytes) {}

v1::Envelope SessionProtocol::hello(std::int64_t now_ns) {
  v1::Envelope e;
  *e.mutable_hello() = local_hello_;
  e.mutable_hello()->set_sender_time_ns(now_ns);
  clock_.note_sent(now_ns);
  return e;
}

v1::Envelope SessionProtocol::heartbeat(std::int64_t now_ns) {
  v1::Envelope e;
  auto* hb = e.mutable_heartbeat();
  hb->set_sender_time_ns(now_ns);
  hb->set_sequence(++heartbeat_sequence_);
  hb->set_echo_sender_time_ns(echo_t1_);
  hb->set_echo_receive_time_ns(echo_t2_);
  echo_t1_ = echo_t2_ = 0;  // each time stamp is echoed once
  clock_.note_sent(now_ns);
  return e;
}

void SessionProtocol::note_peer_time(std::int64_t peer_ns, std::int64_t now_ns) {
  if (peer_ns == 0) return;  // a peer older than 1.4 does not stamp its messages
  echo_t1_ = peer_ns;
  echo_t2_ = now_ns;
}

void SessionProtocol::fail(Sink& sink, v1::ErrorCode code, const std::string& message) {
  if (failed_) return;
  failed_ = true;
  sink.fail(code, message);
}

void SessionProtocol::feed(const void* data, std::size_t size, std::int64_t now_ns, Sink& sink) {
  if (failed_) return;
  decoder_.feed(data, size);
  std::string body;
  while (!failed_ && sink.open()) {
    const auto st = decoder_.next_raw(body);
    if (st == proto::FrameDecoder::Status::kNeedMore) return;
    if (st == proto::FrameDecoder::Status::kError) {
      const auto& f = decoder_.failure();
      std::string why = f.message;
      if (!ready_ && f.code == proto::DecodeError::kMessageTooLarge)
        why += " (before Hello; " + std::to_string(options_.max_message_bytes) + " once authenticated)";
      return fail(sink, f.code == proto::DecodeError::kMessageTooLarge ? v1::MESSAGE_TOO_LARGE : v1::MALFORMED_MESSAGE,
                  why);
    }
    ++frames_;
    handle(body, now_ns, sink);
  }
}

std::string SessionProtocol::finish() {
  if (failed_ || decoder_.finish() != proto::FrameDecoder::Status::kError) return {};
  return decoder_.failure().message;
}

void SessionProtocol::handle(const std::string& body, std::int64_t now_ns, Sink& sink) {
  v1::Envelope e;
  if (!e.ParseFromString(body))
    return fail(sink, v1::MALFORMED_MESSAGE,
                "frame of " + std::to_string(body.size()) + " bytes does not parse as vgrasp.v1.Envelope");
  if (!ready_) {
    if (e.payload_case() != v1::Envelope::kHello)
      return fail(sink, v1::UNEXPECTED_MESSAGE, "expected Hello as the first message, got " + proto::payload_name(e));
    peer_hello_ = e.hello();
    if (peer_hello_.protocol_major() != proto::kProtocolMajor)
      return fail(sink, v1::PROTOCOL_VERSION_MISMATCH,
                  "protocol version mismatch: peer speaks " + std::to_string(peer_hello_.protocol_major()) + "." +
                      std::to_string(peer_hello_.protocol_minor()) + ", this side speaks " +
                      std::to_string(proto::kProtocolMajor) + "." + std::to_string(proto::kProtocolMinor));
    if (const std::string why = check_token(options_.tokens, peer_hello_); !why.empty())
      return fail(sink, v1::UNAUTHENTICATED, why);
    if (const std::string why = sink.admit(peer_hello_); !why.empty()) return fail(sink, v1::RESOURCE_EXHAUSTED, why);
    ready_ = true;
    decoder_.set_max_message_bytes(options_.max_message_bytes);
    note_peer_time(peer_hello_.sender_time_ns(), now_ns);
    if (options_.clock_echo) sink.send(heartbeat(now_ns));  // the echo of the Hello: the peer's first clock sample
    sink.ready();
    return;
  }
  if (const auto cap = options_.max_payload_bytes.find(e.payload_case());
      cap != options_.max_payload_bytes.end() && body.size() > cap->second)
    return fail(sink, v1::MESSAGE_TOO_LARGE,
                proto::payload_name(e) + " of " + std::to_string(body.size()) + " bytes exceeds its limit of " +
                    std::to_string(cap->second) + " bytes");
  switch (e.payload_case()) {
    case v1::Envelope::kHello:
      return fail(sink, v1::UNEXPECTED_MESSAGE, "second Hello on an established session");
    case v1::Envelope::PAYLOAD_NOT_SET:
      ++unknown_;  // a newer minor version's message: ignore it
      return;
    case v1::Envelope::kError:
      peer_error_ = e.error();
      break;
    case v1::Envelope::kHeartbeat: {
      const auto& hb = e.heartbeat();
      if (hb.echo_sender_time_ns() != 0)
        clock_.add(hb.echo_sender_time_ns(), hb.echo_receive_time_ns(), hb.sender_time_ns(), now_ns);
      note_peer_time(hb.sender_time_ns(), now_ns);
      accepted_by_peer_ = true;
      break;
    }
    default:
      accepted_by_peer_ = true;
  }
  sink.message(e, body);
}

}  // namespace vgrasp::net

#include "vgrasp/proto/codec.hpp"

#include <sstream>

namespace vgrasp::proto {

const char* to_string(DecodeError e) {
  switch (e) {
    case DecodeError::kNone: return "none";
    case DecodeError::kVarintTooLong: return "varint too long";
    case DecodeError::kMessageTooLarge: return "message too large";
    case DecodeError::kMalformedMessage: return "malformed message";
    case DecodeError::kTruncated: return "truncated";
  }
  return "unknown";
}

namespace {
std::string fmt_hex(std::uint8_t b) {
  static const char* digits = "0123456789abcdef";
  return {digits[b >> 4], digits[b & 15]};
}
}  // namespace

FrameDecoder::FrameDecoder(std::size_t max_message_bytes) : max_message_bytes_(max_message_bytes) {}

void FrameDecoder::feed(const void* data, std::size_t size) {
  if (failure_.code != DecodeError::kNone || size == 0) return;
  // Compact once the consumed prefix dominates, so the buffer stays bounded.
  if (head_ > 0 && head_ >= buffer_.size() / 2) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(head_));
    head_ = 0;
  }
  const auto* p = static_cast<const std::uint8_t*>(data);
  buffer_.insert(buffer_.end(), p, p + size);
}

FrameDecoder::Status FrameDecoder::fail(DecodeError code, std::uint64_t declared, std::string message) {
  failure_.code = code;
  failure_.stream_offset = consumed_;
  failure_.declared_length = declared;
  failure_.message = std::move(message);
  return Status::kError;
}

FrameDecoder::Status FrameDecoder::next_raw(std::string& body) {
  if (failure_.code != DecodeError::kNone) return Status::kError;
  const std::size_t avail = buffer_.size() - head_;
  const std::uint8_t* p = buffer_.data() + head_;
  std::uint64_t length = 0;
  std::size_t prefix = 0;
  bool complete = false;
  while (prefix < avail && prefix < kMaxVarintBytes) {
    const std::uint8_t byte = p[prefix];
    // The 10th byte holds bit 63 only: anything above would be cut off modulo 2^64
    // (protobuf's reader refuses such a varint too).
    if (prefix == kMaxVarintBytes - 1 && byte > 1)
      return fail(DecodeError::kVarintTooLong, 0, "length prefix overflows 64 bits (10th byte 0x" +
                                                      fmt_hex(byte) + ")");
    length |= static_cast<std::uint64_t>(byte & 0x7f) << (7 * prefix);
    ++prefix;
    if ((byte & 0x80) == 0) {
      complete = true;
      break;
    }
  }
  if (!complete) {
    if (prefix >= kMaxVarintBytes) {
      return fail(DecodeError::kVarintTooLong, 0,
                  "length prefix has more than 10 bytes with the continuation bit set");
    }
    // Even a partial prefix can already exceed the maximum: reject early.
    if (length > max_message_bytes_) {
      std::ostringstream m;
      m << "declared length of at least " << length << " bytes exceeds the maximum of " << max_message_bytes_;
      return fail(DecodeError::kMessageTooLarge, length, m.str());
    }
    return Status::kNeedMore;
  }
  if (length > max_message_bytes_) {
    std::ostringstream m;
    m << "declared length " << length << " bytes exceeds the maximum of " << max_message_bytes_;
    return fail(DecodeError::kMessageTooLarge, length, m.str());
  }
  if (avail - prefix < length) return Status::kNeedMore;
  body.assign(reinterpret_cast<const char*>(p + prefix), static_cast<std::size_t>(length));
  head_ += prefix + static_cast<std::size_t>(length);
  consumed_ += prefix + length;
  if (head_ == buffer_.size()) {
    buffer_.clear();
    head_ = 0;
  }
  return Status::kFrame;
}

FrameDecoder::Status FrameDecoder::next(v1::Envelope& out) {
  std::string body;
  const std::uint64_t frame_start = consumed_;
  const Status s = next_raw(body);
  if (s != Status::kFrame) return s;
  if (!out.ParseFromString(body)) {
    failure_.code = DecodeError::kMalformedMessage;
    failure_.stream_offset = frame_start;
    failure_.declared_length = body.size();
    failure_.message = "frame of " + std::to_string(body.size()) + " bytes at offset " +
                       std::to_string(frame_start) + " does not parse as vgrasp.v1.Envelope";
    return Status::kError;
  }
  return Status::kFrame;
}

FrameDecoder::Status FrameDecoder::finish() {
  if (failure_.code != DecodeError::kNone) return Status::kError;
  if (buffered_bytes() == 0) return Status::kNeedMore;
  std::ostringstream m;
  m << "stream ended with " << buffered_bytes() << " bytes of an incomplete frame at offset " << consumed_;
  return fail(DecodeError::kTruncated, buffered_bytes(), m.str());
}

namespace {
void append_varint(std::uint64_t v, std::string& out) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}
}  // namespace

void append_delimited(const v1::Envelope& envelope, std::string& out) {
  const std::size_t size = envelope.ByteSizeLong();
  append_varint(size, out);
  const std::size_t start = out.size();
  out.resize(start + size);
  envelope.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(out.data() + start));
}

std::string encode_delimited(const v1::Envelope& envelope) {
  std::string out;
  append_delimited(envelope, out);
  return out;
}

void append_frame(std::string_view body, std::string& out) {
  append_varint(body.size(), out);
  out.append(body);
}

}  // namespace vgrasp::proto

#pragma once
// Pure framing codec for the vgrasp stream: each Envelope is preceded by its
// length as a base-128 varint (protobuf's delimited format). Bytes in, complete
// envelopes or a typed error out; no sockets. A declared length above the
// maximum is reported as an error before anything is allocated for it.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "vgrasp/v1/vgrasp.pb.h"

namespace vgrasp::proto {

inline constexpr std::uint32_t kProtocolMajor = 1;
inline constexpr std::uint32_t kProtocolMinor = 8;  // 1: robot and simulator messages (20–25); 2: modelling (40–41);
                                                    // 3: back and side steps (WalkStep.lateral_m, length_m < 0);
                                                    // 4: clock-offset echoes, ROLE_OPERATOR, PERMISSION_DENIED,
                                                    //    RESOURCE_EXHAUSTED; 5: AMBIGUOUS, X_CO_alternative;
                                                    // 6: ControlStatus, ControlRequest; 7: walking samples, OUTCOME_FELL,
                                                    //    the assumed table, image snapshots (PNG); 8: the robot's IMU
                                                    //    (RobotState.imu)
inline constexpr std::size_t kDefaultMaxMessageBytes = 8u << 20;  // 8 MiB, once the peer is authenticated
inline constexpr std::size_t kDefaultMaxHelloBytes = 4u << 10;     // 4 KiB: anything before the peer's Hello
inline constexpr std::size_t kMaxVarintBytes = 10;

enum class DecodeError {
  kNone,
  kVarintTooLong,     ///< more than 10 length bytes, or a 10th byte with bits above bit 63
  kMessageTooLarge,   ///< declared length above the configured maximum
  kMalformedMessage,  ///< the body does not parse as an Envelope
  kTruncated,         ///< stream ended inside a frame (reported by finish())
};
const char* to_string(DecodeError e);

struct DecodeFailure {
  DecodeError code = DecodeError::kNone;
  std::uint64_t stream_offset = 0;    ///< byte offset of the frame that failed
  std::uint64_t declared_length = 0;  ///< for kMessageTooLarge / kTruncated
  std::string message;                ///< human-readable, with the numbers
};

class FrameDecoder {
 public:
  enum class Status { kFrame, kNeedMore, kError };

  explicit FrameDecoder(std::size_t max_message_bytes = kDefaultMaxMessageBytes);

  /// Appends received bytes. Ignored once the decoder is in error.
  void feed(const void* data, std::size_t size);
  void feed(std::string_view bytes) { feed(bytes.data(), bytes.size()); }

  /// Next complete frame's body bytes (without the length prefix), not parsed.
  Status next_raw(std::string& body);
  /// Next complete frame parsed as an Envelope.
  Status next(v1::Envelope& out);
  /// Call at end of stream: kError (kTruncated) when a partial frame remains.
  Status finish();

  const DecodeFailure& failure() const { return failure_; }
  std::size_t buffered_bytes() const { return buffer_.size() - head_; }
  /// Stream offset of the next frame to be decoded (bytes consumed so far).
  std::uint64_t consumed_bytes() const { return consumed_; }
  std::size_t max_message_bytes() const { return max_message_bytes_; }
  /// Changes the cap for the frames still to come (a session raises it once the peer
  /// is authenticated).
  void set_max_message_bytes(std::size_t n) { max_message_bytes_ = n; }

 private:
  Status fail(DecodeError code, std::uint64_t declared, std::string message);

  std::size_t max_message_bytes_;
  std::vector<std::uint8_t> buffer_;
  std::size_t head_ = 0;
  std::uint64_t consumed_ = 0;
  DecodeFailure failure_;
};

/// Appends varint(length) + serialized envelope to `out`.
void append_delimited(const v1::Envelope& envelope, std::string& out);
std::string encode_delimited(const v1::Envelope& envelope);
/// Appends varint(body.size()) + body: re-frames a raw body from next_raw().
void append_frame(std::string_view body, std::string& out);

}  // namespace vgrasp::proto

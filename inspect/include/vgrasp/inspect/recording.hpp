#pragma once
// Recordings are the delimited stream itself: every frame received after the
// handshake, byte for byte (varint length + Envelope), so `inspect play` can
// serve it again and any protobuf reader can parse it.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "vgrasp/proto/codec.hpp"

namespace vgrasp::inspect {

/// Appends frames to a file, flushing after each so an interrupted recorder
/// loses nothing it received. Throws std::runtime_error naming the file.
class RecordingWriter {
 public:
  explicit RecordingWriter(const std::string& path);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;
  void write_frame(const std::string& body);
  std::uint64_t frames() const { return frames_; }
  std::uint64_t bytes() const { return bytes_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::string scratch_;
  std::uint64_t frames_ = 0, bytes_ = 0;
};

struct RecordedFrame {
  std::string body;             ///< the Envelope bytes, without the length prefix
  v1::Envelope envelope;
  std::int64_t stamp_ns = 0;    ///< publish_time / sender_time inside it, 0 if none
};

struct Recording {
  std::vector<RecordedFrame> frames;
  bool damaged = false;         ///< true when reading stopped before the end of the file
  std::string damage;           ///< where and why, e.g. "truncated frame at byte 1234"
  std::uint64_t file_bytes = 0;
};

/// Reads every intact frame; stops at the first damaged one and says where.
/// Throws std::runtime_error only when the file cannot be read at all.
Recording read_recording(const std::string& path, std::size_t max_message_bytes = proto::kDefaultMaxMessageBytes);

/// The pacing stamp of an envelope: MarkerObservation.publish_time_ns, Heartbeat.sender_time_ns, else 0.
std::int64_t stamp_of(const v1::Envelope& e);

}  // namespace vgrasp::inspect

#include "vgrasp/inspect/recording.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace vgrasp::inspect {

RecordingWriter::RecordingWriter(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw std::runtime_error(path + ": cannot be opened for writing: " + std::strerror(errno));
}

RecordingWriter::~RecordingWriter() {
  if (file_) std::fclose(file_);
}

void RecordingWriter::write_frame(const std::string& body) {
  scratch_.clear();
  proto::append_frame(body, scratch_);
  if (std::fwrite(scratch_.data(), 1, scratch_.size(), file_) != scratch_.size() || std::fflush(file_) != 0)
    throw std::runtime_error(path_ + ": write failed: " + std::strerror(errno));
  ++frames_;
  bytes_ += scratch_.size();
}

std::int64_t stamp_of(const v1::Envelope& e) {
  if (e.has_marker_observation()) return e.marker_observation().publish_time_ns();
  if (e.has_heartbeat()) return e.heartbeat().sender_time_ns();
  return 0;
}

Recording read_recording(const std::string& path, std::size_t max_message_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be opened for reading");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Recording r;
  r.file_bytes = data.size();
  proto::FrameDecoder decoder(max_message_bytes);
  decoder.feed(data);
  while (true) {
    RecordedFrame f;
    const std::uint64_t offset = decoder.consumed_bytes();
    auto st = decoder.next_raw(f.body);
    if (st == proto::FrameDecoder::Status::kNeedMore) st = decoder.finish();
    if (st == proto::FrameDecoder::Status::kNeedMore) break;  // clean end
    if (st == proto::FrameDecoder::Status::kError) {
      r.damaged = true;
      r.damage = path + ": " + decoder.failure().message + " (frame " + std::to_string(r.frames.size() + 1) +
                 ", byte " + std::to_string(decoder.failure().stream_offset) + "); playing the " +
                 std::to_string(r.frames.size()) + " frames before it";
      break;
    }
    if (!f.envelope.ParseFromString(f.body)) {
      r.damaged = true;
      r.damage = path + ": frame " + std::to_string(r.frames.size() + 1) + " at byte " + std::to_string(offset) +
                 " does not parse as vgrasp.v1.Envelope; playing the " + std::to_string(r.frames.size()) +
                 " frames before it";
      break;
    }
    f.stamp_ns = stamp_of(f.envelope);
    r.frames.push_back(std::move(f));
  }
  return r;
}

}  // namespace vgrasp::inspect

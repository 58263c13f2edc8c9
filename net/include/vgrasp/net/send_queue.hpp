#pragma once
// Bounded per-peer send queue with conflation. Frames are pre-encoded and
// shared between peers (one serialisation per broadcast). A frame pushed with a
// conflation key replaces an unsent frame with the same key in place, so a slow
// peer only ever has the newest MarkerObservation (and Heartbeat) waiting; other
// frames queue FIFO up to a bound, beyond which push() reports overflow.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

namespace vgrasp::net {

using Frame = std::shared_ptr<const std::string>;

enum class Conflation : std::uint8_t { kNone = 0, kObservation = 1, kHeartbeat = 2, kImage = 3 };

class SendQueue {
 public:
  explicit SendQueue(std::size_t max_frames) : max_frames_(max_frames) {}

  enum class PushResult { kQueued, kReplaced, kOverflow };
  PushResult push(Frame frame, Conflation key = Conflation::kNone);

  /// Moves up to `max` frames (at most `max_bytes` in total, at least one) into `out`.
  void pop_batch(std::vector<Frame>& out, std::size_t max, std::size_t max_bytes);

  bool empty() const { return entries_.empty(); }
  std::size_t size() const { return entries_.size(); }
  std::uint64_t replaced() const { return replaced_; }

 private:
  struct Entry {
    Frame frame;
    Conflation key;
  };
  std::size_t max_frames_;
  std::deque<Entry> entries_;
  std::uint64_t replaced_ = 0;
};

}  // namespace vgrasp::net

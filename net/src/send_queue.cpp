#include "vgrasp/net/send_queue.hpp"

namespace vgrasp::net {

SendQueue::PushResult SendQueue::push(Frame frame, Conflation key) {
  if (key != Conflation::kNone) {
    for (auto& e : entries_) {
      if (e.key == key) {
        e.frame = std::move(frame);
        ++replaced_;
        return PushResult::kReplaced;
      }
    }
  }
  if (entries_.size() >= max_frames_) return PushResult::kOverflow;
  entries_.push_back({std::move(frame), key});
  return PushResult::kQueued;
}

void SendQueue::pop_batch(std::vector<Frame>& out, std::size_t max, std::size_t max_bytes) {
  std::size_t bytes = 0;
  while (!entries_.empty() && out.size() < max) {
    const std::size_t n = entries_.front().frame->size();
    if (!out.empty() && bytes + n > max_bytes) break;
    bytes += n;
    out.push_back(std::move(entries_.front().frame));
    entries_.pop_front();
  }
}

}  // namespace vgrasp::net

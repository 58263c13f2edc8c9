#include "vgrasp/net/clock_sync.hpp"

#include <algorithm>

namespace vgrasp::net {

void ClockSync::note_sent(std::int64_t t1_local_ns) {
  sent_[sent_next_] = t1_local_ns;
  sent_next_ = (sent_next_ + 1) % sent_.size();
}

bool ClockSync::add(std::int64_t t1, std::int64_t t2, std::int64_t t3, std::int64_t t4) {
  const bool ours = t1 != 0 && std::find(sent_.begin(), sent_.end(), t1) != sent_.end();
  // Differences first: the absolute times are ~1.8e18 ns, their sums would overflow.
  const std::int64_t out_leg = t2 - t1, back_leg = t3 - t4;  // each = one-way delay ± offset
  const std::int64_t round_trip = (t4 - t1) - (t3 - t2);
  if (!ours || round_trip < 0) {
    ++refused_;
    return false;
  }
  samples_.push_back({out_leg / 2 + back_leg / 2 + (out_leg % 2 + back_leg % 2) / 2, round_trip});
  while (samples_.size() > window_) samples_.pop_front();
  return true;
}

std::optional<ClockEstimate> ClockSync::estimate() const {
  if (samples_.empty()) return std::nullopt;
  const auto best = std::min_element(samples_.begin(), samples_.end(),
                                     [](const Sample& a, const Sample& b) { return a.round_trip_ns < b.round_trip_ns; });
  return ClockEstimate{best->offset_ns, best->round_trip_ns, samples_.size()};
}

}  // namespace vgrasp::net

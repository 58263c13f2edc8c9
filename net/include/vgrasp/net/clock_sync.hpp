#pragma once
// The offset between a peer's clock and ours, from the four timestamps of a
// Hello/Heartbeat echo (NTP's on-wire exchange, RFC 5905 §8):
//   t1  the peer sent a Hello or Heartbeat (peer clock)
//   t2  it arrived here                    (our clock)  -- we echo t1, t2 back
//   ...                                                     in our next Heartbeat
//   t3  the peer sent the echoing Heartbeat (peer clock)
//   t4  it arrived here                    (our clock)
// From our side the roles swap: we are the one that sent t1 and receive t4.
// offset θ = ((t2 − t1) + (t3 − t4)) / 2 is the peer's clock minus ours, exact when the
// two one-way delays are equal; the error is at most half the round trip
// δ = (t4 − t1) − (t3 − t2). A delay spike on one leg therefore shows up as a
// larger δ: like NTP's clock filter, the estimate is the sample with the smallest
// round trip among the last `window` samples, so one slow packet never moves it.
// Samples whose t1 we never sent (a replayed recording, a confused peer) or whose
// round trip is negative are refused. Pure logic, no clock of its own.
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

namespace vgrasp::net {

struct ClockEstimate {
  std::int64_t peer_minus_local_ns = 0;  ///< θ: add to a local time to get the peer's
  std::int64_t round_trip_ns = 0;        ///< δ of the sample θ comes from
  std::size_t samples = 0;               ///< samples in the window
  /// A time on the peer's clock mapped onto ours.
  std::int64_t to_local_ns(std::int64_t peer_ns) const { return peer_ns - peer_minus_local_ns; }
  /// |error of θ| ≤ δ/2 whatever the split of the round trip between the two legs.
  std::int64_t error_bound_ns() const { return round_trip_ns / 2; }
};

class ClockSync {
 public:
  explicit ClockSync(std::size_t window = 16) : window_(window) {}

  /// We sent a Hello or Heartbeat stamped `t1_local_ns`: a later echo of it is a sample.
  void note_sent(std::int64_t t1_local_ns);
  /// An echo arrived: (t1, t2) as echoed by the peer, t3 its send time, t4 ours on
  /// arrival. False (and ignored) when t1 is not one we sent recently or δ < 0.
  bool add(std::int64_t t1, std::int64_t t2, std::int64_t t3, std::int64_t t4);
  std::optional<ClockEstimate> estimate() const;
  std::size_t refused() const { return refused_; }

 private:
  struct Sample {
    std::int64_t offset_ns, round_trip_ns;
  };
  std::size_t window_;
  std::array<std::int64_t, 32> sent_{};  ///< ring of recent t1 we sent
  std::size_t sent_next_ = 0;
  std::deque<Sample> samples_;
  std::size_t refused_ = 0;
};

}  // namespace vgrasp::net

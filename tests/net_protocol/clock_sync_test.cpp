// The NTP-style clock offset: exact for symmetric delays, robust to one-way delay
// spikes (the smallest round trip wins), and deaf to echoes of times never sent.
#include "vgrasp/net/clock_sync.hpp"

#include <random>

#include <gtest/gtest.h>

namespace vgrasp::net {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kEpoch = 1'765'000'000'000'000'000;  // ~2025 in ns: the sums must not overflow

// A peer whose clock reads ours + `offset`; the exchange with the given one-way delays
// (out: ours → peer, back: peer → ours) and the peer's hold time before echoing.
struct Exchange {
  std::int64_t offset, out, back, hold;
  void run(ClockSync& c, std::int64_t t1_local) const {
    c.note_sent(t1_local);
    const std::int64_t t2 = t1_local + out + offset;  // peer clock
    const std::int64_t t3 = t2 + hold;
    const std::int64_t t4 = t3 - offset + back;        // our clock
    ASSERT_TRUE(c.add(t1_local, t2, t3, t4));
  }
};

TEST(ClockSync, SymmetricDelaysGiveTheExactOffset) {
  ClockSync c;
  Exchange{+5'000 * kMs, 3 * kMs, 3 * kMs, 900 * kMs}.run(c, kEpoch);
  const auto e = c.estimate();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->peer_minus_local_ns, 5'000 * kMs);
  EXPECT_EQ(e->round_trip_ns, 6 * kMs) << "the peer's 900 ms before echoing is not part of the round trip";
  EXPECT_EQ(e->to_local_ns(kEpoch + 5'000 * kMs), kEpoch);
}

TEST(ClockSync, OneWayDelaySpikesDoNotMoveTheEstimate) {
  ClockSync c;
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int64_t> jitter(0, kMs / 5);
  const std::int64_t offset = -42 * kMs;
  std::int64_t t = kEpoch;
  for (int k = 0; k < 40; ++k, t += 1000 * kMs) {
    Exchange x{offset, kMs + jitter(rng), kMs + jitter(rng), 500 * kMs};
    if (k % 3 == 1) x.out += 800 * kMs;   // a spike on the way out...
    if (k % 3 == 2) x.back += 1500 * kMs; // ...or on the way back
    x.run(c, t);
  }
  const auto e = c.estimate();
  ASSERT_TRUE(e);
  // A single spiked sample alone would be 400-750 ms off; the estimate stays within its
  // error bound (half its round trip) of the truth.
  EXPECT_LE(std::llabs(e->peer_minus_local_ns - offset), e->error_bound_ns());
  EXPECT_LT(e->error_bound_ns(), 2 * kMs);
  EXPECT_EQ(e->samples, 16u) << "a window of the newest samples";
}

TEST(ClockSync, EchoesOfTimesNeverSentAndNegativeRoundTripsAreRefused) {
  ClockSync c;
  c.note_sent(kEpoch);
  EXPECT_FALSE(c.add(kEpoch + 1, kEpoch + 10, kEpoch + 20, kEpoch + 30)) << "a replayed or forged t1";
  EXPECT_FALSE(c.add(0, kEpoch + 10, kEpoch + 20, kEpoch + 30)) << "nothing echoed";
  EXPECT_FALSE(c.add(kEpoch, kEpoch + 10, kEpoch + 100, kEpoch + 50)) << "held longer than the round trip";
  EXPECT_EQ(c.refused(), 3u);
  EXPECT_FALSE(c.estimate());
}

}  // namespace
}  // namespace vgrasp::net

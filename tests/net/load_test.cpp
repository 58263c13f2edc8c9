// Load: 64 subscribers — fast, slow and never-reading — on one vision server whose
// pipeline runs flat out, for a bounded time.
#include <poll.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fstream>

#include <gtest/gtest.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"

namespace vgrasp::testing {
namespace {

long rss_kib() {
  std::ifstream in("/proc/self/statm");
  long pages_total = 0, pages_rss = 0;
  in >> pages_total >> pages_rss;
  return pages_rss * (::sysconf(_SC_PAGESIZE) / 1024);
}

double cpu_seconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec / 1e6 + u.ru_stime.tv_sec + u.ru_stime.tv_usec / 1e6;
}

struct Subscriber {
  enum Kind { kFast, kSlow, kNeverReads } kind;
  std::unique_ptr<net::tcp::socket> socket;
  proto::FrameDecoder decoder;
  std::uint64_t last_sequence = 0, received = 0, gaps = 0, backwards = 0, first_sequence = 0;
  std::chrono::steady_clock::time_point next_read{};
};

TEST(Load, SixtyFourSubscribersFastSlowAndStalledWithBoundedMemory) {
  auto options = LiveServer::defaults(0);  // pipeline flat out
  options.server.session.socket_send_buffer_bytes = 16384;
  LiveServer server(options);
  net::asio::io_context io;
  std::vector<Subscriber> subs(64);
  for (std::size_t i = 0; i < subs.size(); ++i) {
    auto& s = subs[i];
    s.kind = i < 40 ? Subscriber::kFast : (i < 52 ? Subscriber::kSlow : Subscriber::kNeverReads);
    s.socket = std::make_unique<net::tcp::socket>(io);
    s.socket->open(net::tcp::v4());
    if (s.kind != Subscriber::kFast) s.socket->set_option(net::asio::socket_base::receive_buffer_size(4096));
    s.socket->connect({net::asio::ip::make_address("127.0.0.1"), server.port()});
    v1::Envelope hello;
    *hello.mutable_hello() = net::make_hello(v1::ROLE_INSPECTOR, "load subscriber");
    net::asio::write(*s.socket, net::asio::buffer(proto::encode_delimited(hello)));
  }
  const double cpu0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  long rss_after_warmup = 0;
  const std::uint64_t frames0 = server.server().stats().frames;
  std::vector<char> buf(1 << 16);
  v1::Envelope e;
  // At least 4 s and at least 240 pipeline frames (enough to fill the stalled peers'
  // socket buffers several times over), whichever is later; at most 30 s (a slow build,
  // e.g. under the sanitizers, runs the pipeline ten times slower).
  auto running = [&] {
    const auto elapsed = std::chrono::steady_clock::now() - t0;
    if (elapsed > std::chrono::seconds(30)) return false;
    return elapsed < std::chrono::seconds(4) || server.server().stats().frames - frames0 < 240;
  };
  while (running()) {
    if (rss_after_warmup == 0 && std::chrono::steady_clock::now() - t0 > std::chrono::seconds(1)) rss_after_warmup = rss_kib();
    std::vector<pollfd> fds;
    std::vector<Subscriber*> who;
    const auto now = std::chrono::steady_clock::now();
    for (auto& s : subs) {
      if (s.kind == Subscriber::kNeverReads) continue;
      if (s.kind == Subscriber::kSlow && now < s.next_read) continue;
      fds.push_back({s.socket->native_handle(), POLLIN, 0});
      who.push_back(&s);
    }
    ::poll(fds.data(), fds.size(), 10);
    for (std::size_t k = 0; k < fds.size(); ++k) {
      if (!(fds[k].revents & POLLIN)) continue;
      Subscriber& s = *who[k];
      boost::system::error_code ec;
      const std::size_t n = s.socket->read_some(net::asio::buffer(buf), ec);
      ASSERT_FALSE(ec) << "subscriber dropped: " << ec.message();
      s.decoder.feed(buf.data(), n);
      while (s.decoder.next(e) == proto::FrameDecoder::Status::kFrame) {
        if (!e.has_marker_observation()) continue;
        const auto seq = e.marker_observation().frame_sequence();
        if (s.first_sequence == 0) s.first_sequence = seq;
        if (s.last_sequence != 0 && seq <= s.last_sequence) ++s.backwards;
        if (s.last_sequence != 0 && seq > s.last_sequence + 1) ++s.gaps;
        s.last_sequence = seq;
        ++s.received;
      }
      if (s.kind == Subscriber::kSlow) s.next_read = now + std::chrono::milliseconds(250);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = cpu_seconds() - cpu0;
  const long rss_end = rss_kib();
  const std::uint64_t frames = server.server().stats().frames - frames0;
  std::uint64_t fast_received = 0, fast_gaps = 0, fast_span = 0, slow_received = 0, backwards = 0;
  for (const auto& s : subs) {
    backwards += s.backwards;
    if (s.kind == Subscriber::kFast) {
      fast_received += s.received;
      fast_gaps += s.gaps;
      EXPECT_GT(s.received, 10u);
      const std::uint64_t span = s.received == 0 ? 0 : s.last_sequence - s.first_sequence + 1;
      fast_span += span;
      // A fast reader is conflated only when the server's I/O thread itself was not
      // scheduled for a few frames (2 cores, three busy threads): a few frames, never a
      // steady share.
      EXPECT_GE(s.received, span * 95 / 100) << "a fast subscriber received " << s.received << " of " << span;
    } else if (s.kind == Subscriber::kSlow) {
      slow_received += s.received;
    }
  }
  const std::uint64_t replaced = server.on_io([&] { return server.server().server().frames_replaced(); });
  const std::size_t connected = server.on_io([&] { return server.server().server().ready_client_count(); });
  std::printf("load: %.1f s, pipeline %.0f frames/s, 40 fast subscribers %.0f msg/s each with %llu gaps, "
              "12 slow %.0f msg/s each, 12 never reading; %llu observations replaced before sending; "
              "RSS %ld -> %ld KiB; process CPU %.0f %% of one core\n",
              seconds, frames / seconds, fast_received / 40.0 / seconds, static_cast<unsigned long long>(fast_gaps),
              slow_received / 12.0 / seconds, static_cast<unsigned long long>(replaced), rss_after_warmup, rss_end,
              100.0 * cpu / seconds);
  EXPECT_EQ(connected, 64u) << "nobody is dropped: stalled peers are conflated, not disconnected";
  // Fast subscribers get (nearly) everything; the slow ones (reading every 250 ms) about a
  // fifth, conflated to the newest.
  EXPECT_GE(fast_received, fast_span * 99 / 100) << "fast subscribers lose (almost) nothing: " << fast_received
                                                 << " of " << fast_span << " in " << fast_gaps << " gaps";
  EXPECT_LT(slow_received / 12.0, 0.5 * fast_received / 40.0) << "slow subscribers are conflated";
  EXPECT_EQ(backwards, 0u) << "observations never go backwards";
  EXPECT_GT(replaced, 0u) << "slow and stalled subscribers only get newer observations";
#if defined(__SANITIZE_ADDRESS__)
  // ASan keeps freed blocks in its quarantine (up to 256 MiB) on purpose: RSS grows
  // without a leak, so the bound is only meaningful in a normal build.
  std::printf("load: RSS bound not checked under AddressSanitizer (quarantine)\n");
#else
  EXPECT_LT(rss_end - rss_after_warmup, 32 * 1024) << "memory stays bounded";
#endif
}

}  // namespace
}  // namespace vgrasp::testing

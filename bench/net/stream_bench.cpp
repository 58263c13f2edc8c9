// Loopback throughput and latency of the vision server's fan-out (net::Server):
// a publisher on the server's io thread, 1 and 8 subscribers in their own
// threads reading with the same codec. Prints messages/s and publish→receive
// latency percentiles. Usage: stream_bench [seconds-per-case]
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include "vgrasp/io/log.hpp"
#include "vgrasp/net/server.hpp"

using namespace vgrasp;
namespace asio = net::asio;

namespace {

v1::Envelope observation(std::uint64_t seq) {
  // Shaped like a real FOUND observation (~600 bytes on the wire).
  v1::Envelope e;
  auto* o = e.mutable_marker_observation();
  o->set_frame_sequence(seq);
  o->set_status(v1::FOUND);
  for (int i = 0; i < 4; ++i) {
    auto* c = o->add_corners();
    c->set_label(static_cast<std::uint32_t>(i + 1));
    c->mutable_position()->set_u_px(300.25 + i);
    c->mutable_position()->set_v_px(200.75 + i);
  }
  o->mutable_centre()->set_u_px(320.1);
  o->mutable_centre()->set_v_px(240.2);
  o->mutable_x_co()->mutable_translation_m()->set_z(1.0);
  o->mutable_x_co()->mutable_rotation()->set_w(1.0);
  for (int i = 0; i < 36; ++i) o->add_pose_covariance(i % 7 == 0 ? 1e-6 : 1e-9 * i);
  for (const char* s : {"threshold", "morphology", "contour", "corners", "pose"}) {
    auto* st = o->add_stage_times();
    st->set_stage(s);
    st->set_duration_us(42);
  }
  return e;
}

struct Subscriber {
  std::atomic<std::uint64_t> received{0};
  std::vector<double> latency_us;
  std::thread thread;
};

void subscribe(std::uint16_t port, Subscriber& sub, const std::atomic<bool>& stop) {
  asio::io_context io;
  net::tcp::socket s(io);
  s.connect({asio::ip::make_address("127.0.0.1"), port});
  s.set_option(net::tcp::no_delay(true));
  v1::Envelope hello;
  *hello.mutable_hello() = net::make_hello(v1::ROLE_INSPECTOR, "bench subscriber");
  asio::write(s, asio::buffer(proto::encode_delimited(hello)));
  proto::FrameDecoder decoder;
  std::vector<char> buf(1 << 16);
  v1::Envelope e;
  while (!stop) {
    ::pollfd p{s.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    boost::system::error_code ec;
    const std::size_t n = s.read_some(asio::buffer(buf), ec);
    if (ec) break;
    decoder.feed(buf.data(), n);
    while (decoder.next(e) == proto::FrameDecoder::Status::kFrame) {
      if (!e.has_marker_observation()) continue;
      const auto now = net::wall_time_ns();
      const auto count = sub.received.fetch_add(1);
      (void)count;
      sub.latency_us.push_back((now - e.marker_observation().publish_time_ns()) / 1e3);
    }
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1)))];
}

// rate_hz 0 = saturate (publish whenever the slowest queue has room).
void run_case(std::size_t subscribers, double rate_hz, double seconds) {
  asio::io_context io;
  net::ServerOptions so;
  so.port = 0;
  so.session.max_queued_frames = 4096;
  net::Server server(io, so, net::make_hello(v1::ROLE_VISION_SERVER, "bench"), {});
  server.start();
  std::thread io_thread([&] {
    auto guard = asio::make_work_guard(io);
    io.run();
  });
  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<Subscriber>> subs;
  for (std::size_t i = 0; i < subscribers; ++i) {
    subs.push_back(std::make_unique<Subscriber>());
    auto* sp = subs.back().get();
    sp->thread = std::thread([&, sp] { subscribe(server.port(), *sp, stop); });
  }
  while (true) {
    std::promise<std::size_t> p;
    asio::post(io, [&] { p.set_value(server.ready_client_count()); });
    if (p.get_future().get() == subscribers) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::atomic<std::uint64_t> published{0};
  asio::steady_timer timer(io);
  const auto t0 = std::chrono::steady_clock::now();
  const auto end = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  std::promise<void> done;
  asio::co_spawn(io, [&]() -> asio::awaitable<void> {
    std::uint64_t seq = 0;
    auto next = std::chrono::steady_clock::now();
    const auto period = rate_hz > 0 ? std::chrono::nanoseconds(static_cast<long long>(1e9 / rate_hz)) : std::chrono::nanoseconds(0);
    boost::system::error_code ec;
    while (std::chrono::steady_clock::now() < end) {
      if (rate_hz > 0) {
        next += period;
        timer.expires_at(next);
        co_await timer.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      } else if (server.queued_frames() > 64 * subscribers) {
        timer.expires_after(std::chrono::microseconds(20));
        co_await timer.async_wait(asio::redirect_error(asio::use_awaitable, ec));
        continue;
      }
      auto e = observation(++seq);
      e.mutable_marker_observation()->set_publish_time_ns(net::wall_time_ns());
      server.broadcast(e);
      published = seq;
    }
    done.set_value();
  }, asio::detached);
  done.get_future().wait();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // drain
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - 0.2;
  stop = true;
  std::uint64_t total = 0;
  std::vector<double> lat;
  for (auto& s : subs) {
    s->thread.join();
    total += s->received;
    lat.insert(lat.end(), s->latency_us.begin(), s->latency_us.end());
  }
  asio::post(io, [&] {
    server.stop();
    io.stop();
  });
  io_thread.join();
  std::printf("%-11s %3zu subscriber%s  published %8.0f msg/s  received %9.0f msg/s in total (%8.0f each)  "
              "latency p50 %7.1f us  p99 %8.1f us  lost %llu\n",
              rate_hz > 0 ? (std::to_string(static_cast<int>(rate_hz)) + " Hz").c_str() : "saturated", subscribers,
              subscribers == 1 ? " " : "s", published / elapsed, total / elapsed, total / elapsed / subscribers,
              quantile(lat, 0.5), quantile(lat, 0.99),
              static_cast<unsigned long long>(published * subscribers - total));
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  const double seconds = argc > 1 ? std::atof(argv[1]) : 2.0;
  std::printf("vgrasp loopback fan-out, MarkerObservation of %zu bytes, %.1f s per case\n",
              proto::encode_delimited(observation(1)).size(), seconds);
  for (std::size_t n : {1u, 8u}) run_case(n, 0, seconds);
  for (std::size_t n : {1u, 8u}) run_case(n, 1000, seconds);
  for (std::size_t n : {1u, 8u}) run_case(n, 30, seconds);
  return 0;
}

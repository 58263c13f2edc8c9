// The DDS route against the project's own: N vision-server-like publishers (net::Server,
// one 30 Hz MarkerObservation stream each, capture time = publish time), read by
//   (a) N direct TCP subscribers (the protocol, as the control client reads it), and
//   (b) the real dds_bridge process (all N upstreams) -> one DDS participant with N
//       readers of rt/bench/camK/marker_pose (what a ROS 2 node subscribes to),
// all at once on this machine's loopback, Cyclone kept on 127.0.0.1 without multicast.
// Prints, for N = 1, 4, 16: capture -> receive latency p50 / p99 on both routes and
// their ratio, and CPU per stream: the bridge process's (all its threads, from /proc) against the direct
// subscribers' threads' (CLOCK_THREAD_CPUTIME_ID). Usage: dds_bench [seconds-per-case]
#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "vgrasp/dds_bridge/dds.hpp"
#include "vgrasp/dds_bridge/ros_messages.hpp"
#include "vgrasp/io/log.hpp"
#include "vgrasp/net/server.hpp"

extern char** environ;

using namespace vgrasp;
namespace asio = net::asio;

namespace {

const char* kConfig =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>";

v1::Envelope observation(std::uint64_t seq) {
  v1::Envelope e;
  auto* o = e.mutable_marker_observation();
  o->set_frame_sequence(seq);
  o->set_status(v1::FOUND);
  const double u[4] = {300, 340, 340, 300}, v[4] = {200, 200, 240, 240};
  for (int i = 0; i < 4; ++i) {
    auto* c = o->add_corners();
    c->set_label(static_cast<std::uint32_t>(i + 1));
    c->mutable_position()->set_u_px(u[i]);
    c->mutable_position()->set_v_px(v[i]);
  }
  o->mutable_centre()->set_u_px(320);
  o->mutable_centre()->set_v_px(220);
  o->mutable_x_co()->mutable_translation_m()->set_z(1.0);
  o->mutable_x_co()->mutable_rotation()->set_w(1.0);
  for (int i = 0; i < 36; ++i) o->add_pose_covariance(i % 7 == 0 ? 1e-6 : 0.0);
  o->set_reprojection_rms_px(0.03);
  o->set_marker_side_m(0.05);
  o->set_camera_frame_id("camera");
  return e;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1)))];
}

/// CPU time of every thread of `pid` (nanoseconds resolution: /proc/PID/task/*/schedstat).
double process_cpu_s(pid_t pid) {
  double total = 0;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  for (const auto& task : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(task.path() / "schedstat");
    unsigned long long ns = 0;
    if (in >> ns) total += static_cast<double>(ns) * 1e-9;
  }
  return total;
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

struct Samples {
  std::mutex m;
  std::vector<double> latency_us;
  double cpu_s = 0;
  void add(double us) {
    std::lock_guard l(m);
    latency_us.push_back(us);
  }
};

/// A direct subscriber: the protocol over TCP, as the control client reads it.
void tcp_subscriber(std::uint16_t port, Samples& out, const std::atomic<bool>& measuring, const std::atomic<bool>& stop) {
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
  double cpu0 = -1;
  while (!stop) {
    if (measuring && cpu0 < 0) cpu0 = thread_cpu_s();
    ::pollfd p{s.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    boost::system::error_code ec;
    const std::size_t n = s.read_some(asio::buffer(buf), ec);
    if (ec) break;
    decoder.feed(buf.data(), n);
    while (decoder.next(e) == proto::FrameDecoder::Status::kFrame)
      if (e.has_marker_observation() && measuring)
        out.add(static_cast<double>(net::wall_time_ns() - e.marker_observation().capture_time_ns()) / 1e3);
  }
  std::lock_guard l(out.m);
  out.cpu_s += cpu0 < 0 ? 0 : thread_cpu_s() - cpu0;
}

void run_case(int streams, double seconds, int domain) {
  asio::io_context io;
  std::vector<std::unique_ptr<net::Server>> servers;
  for (int i = 0; i < streams; ++i) {
    servers.push_back(std::make_unique<net::Server>(io, net::ServerOptions{}, net::make_hello(v1::ROLE_VISION_SERVER, "bench"),
                                                    net::Server::Handlers{}));
    servers.back()->start();
  }
  std::thread io_thread([&] {
    auto guard = asio::make_work_guard(io);
    io.run();
  });
  std::atomic<bool> measuring{false}, stop{false};
  Samples tcp, dds;
  std::vector<std::thread> subs;
  for (int i = 0; i < streams; ++i)
    subs.emplace_back([&, i] { tcp_subscriber(servers[static_cast<std::size_t>(i)]->port(), tcp, measuring, stop); });

  // The bridge, as its users run it: its own process, every stream one --camera.
  std::vector<std::string> args = {VGRASP_DDS_BRIDGE_BIN, "--domain", std::to_string(domain), "--dds-config", kConfig,
                                   "--log-level", "warn"};
  for (int i = 0; i < streams; ++i) {
    args.push_back("--camera");
    args.push_back("bench/cam" + std::to_string(i) + "=127.0.0.1:" + std::to_string(servers[static_cast<std::size_t>(i)]->port()));
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t bridge = 0;
  posix_spawn_file_actions_t quiet;
  posix_spawn_file_actions_init(&quiet);
  posix_spawn_file_actions_addopen(&quiet, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  const int spawned = posix_spawn(&bridge, argv[0], &quiet, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&quiet);
  if (spawned != 0) {
    std::fprintf(stderr, "dds_bench: cannot start %s\n", argv[0]);
    std::exit(2);
  }

  // The DDS subscriber: one participant, a reader per stream, a thread taking samples.
  dds_bridge::Entity participant = dds_bridge::make_participant(domain, kConfig);
  std::vector<dds_bridge::Entity> topics, readers;
  for (int i = 0; i < streams; ++i) {
    const std::string name = dds_bridge::dds_topic("bench/cam" + std::to_string(i), "marker_pose");
    topics.emplace_back(dds_create_topic(participant.get(), &geometry_msgs_msg_dds__PoseStamped__desc, name.c_str(), nullptr,
                                         nullptr),
                        "topic " + name);
    dds_bridge::Qos q;
    dds_bridge::fill_qos(dds_bridge::sensor_qos(0, 0), q.get());
    readers.emplace_back(dds_create_reader(participant.get(), topics.back().get(), q.get(), nullptr), "reader " + name);
  }
  dds_entity_t waitset = dds_create_waitset(participant.get());
  for (auto& r : readers) {
    dds_set_status_mask(r.get(), DDS_DATA_AVAILABLE_STATUS);
    dds_waitset_attach(waitset, r.get(), r.get());
  }
  std::atomic<int> dds_seen{0};
  std::thread dds_thread([&] {
    std::vector<bool> seen(static_cast<std::size_t>(streams), false);
    while (!stop) {
      dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(20));
      for (std::size_t k = 0; k < readers.size(); ++k) {
        void* samples[8] = {};
        dds_sample_info_t infos[8];
        const dds_return_t n = dds_take(readers[k].get(), samples, infos, 8, 8);
        const std::int64_t now = net::wall_time_ns();
        for (dds_return_t i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          if (!seen[k]) {
            seen[k] = true;
            ++dds_seen;
          }
          const auto* m = static_cast<const geometry_msgs_msg_dds__PoseStamped_*>(samples[i]);
          if (measuring) dds.add(static_cast<double>(now - dds_bridge::unix_ns(m->header.stamp)) / 1e3);
        }
        if (n > 0) dds_return_loan(readers[k].get(), samples, n);
      }
    }
  });

  // 30 Hz per stream, the streams spread over the period.
  std::atomic<std::uint64_t> published{0};
  std::vector<std::unique_ptr<asio::steady_timer>> timers;
  std::function<void(int, std::chrono::steady_clock::time_point, std::uint64_t)> tick =
      [&](int i, std::chrono::steady_clock::time_point at, std::uint64_t seq) {
        auto& t = *timers[static_cast<std::size_t>(i)];
        t.expires_at(at);
        t.async_wait([&, i, at, seq](const boost::system::error_code& ec) {
          if (ec || stop) return;
          auto e = observation(seq);
          const auto now = net::wall_time_ns();
          e.mutable_marker_observation()->set_capture_time_ns(now);
          e.mutable_marker_observation()->set_publish_time_ns(now);
          servers[static_cast<std::size_t>(i)]->broadcast(e, net::Conflation::kObservation);
          if (measuring) ++published;
          tick(i, at + std::chrono::microseconds(33333), seq + 1);
        });
      };
  const auto t0 = std::chrono::steady_clock::now();
  asio::post(io, [&] {
    for (int i = 0; i < streams; ++i) {
      timers.push_back(std::make_unique<asio::steady_timer>(io));
      tick(i, t0 + std::chrono::microseconds(33333 * i / streams), 1);
    }
  });
  // Warm up until every DDS reader has its first sample (discovery, the bridge's connects).
  const auto warm_end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (dds_seen < streams && std::chrono::steady_clock::now() < warm_end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double bridge_cpu0 = process_cpu_s(bridge);
  measuring = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  measuring = false;
  const double bridge_cpu = process_cpu_s(bridge) - bridge_cpu0;
  stop = true;
  for (auto& s : subs) s.join();
  dds_thread.join();
  kill(bridge, SIGTERM);
  waitpid(bridge, nullptr, 0);
  dds_delete(waitset);
  asio::post(io, [&] {
    for (auto& t : timers) t->cancel();
    for (auto& s : servers) s->stop();
  });
  io.stop();
  io_thread.join();

  const double pub = static_cast<double>(published.load());
  const double tcp50 = quantile(tcp.latency_us, 0.5), tcp99 = quantile(tcp.latency_us, 0.99);
  const double dds50 = quantile(dds.latency_us, 0.5), dds99 = quantile(dds.latency_us, 0.99);
  const double bridge_ms_per_stream_s = 1e3 * bridge_cpu / seconds / streams;
  const double tcp_ms_per_stream_s = 1e3 * tcp.cpu_s / seconds / streams;
  std::printf("| %d | %.0f | %zu | %zu | %.0f µs / %.0f µs | %.0f µs / %.0f µs | %.1f× | %.2f ms/s | %.2f ms/s | %.1f× |\n", streams,
              pub, tcp.latency_us.size(), dds.latency_us.size(), tcp50, tcp99, dds50, dds99, tcp50 > 0 ? dds50 / tcp50 : 0.0,
              bridge_ms_per_stream_s, tcp_ms_per_stream_s,
              tcp_ms_per_stream_s > 0 ? bridge_ms_per_stream_s / tcp_ms_per_stream_s : 0.0);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  log::setup_logging("dds_bench", "warn", "");
  std::printf("| streams (30 Hz each) | published | TCP received | DDS received | capture → TCP subscriber p50 / p99 | "
              "capture → DDS subscriber p50 / p99 | DDS / TCP p50 | bridge CPU per stream | TCP subscriber CPU per stream "
              "| bridge / TCP |\n|---|---|---|---|---|---|---|---|---|---|\n");
  const int domain = 150 + static_cast<int>(getpid() % 50);
  for (int n : {1, 4, 16}) run_case(n, seconds, domain);
  return 0;
}

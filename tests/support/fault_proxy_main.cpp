// fault_proxy: the tests' fault-injecting TCP proxy (fault_proxy.hpp) as a process, for the
// tests that put it between two network namespaces (tests/sim/closed_loop_test.py
// two_machines). Prints "fault_proxy: listening on IP:PORT" once it listens; on SIGINT or
// SIGTERM prints what it did and exits 0.
#include <csignal>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "fault_proxy.hpp"

namespace {

std::pair<std::string, std::uint16_t> split_endpoint(const std::string& s, const char* option) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos) throw CLI::ValidationError(option, "expected IP:PORT, got '" + s + "'");
  int port = -1;
  try {
    port = std::stoi(s.substr(colon + 1));
  } catch (const std::exception&) {
  }
  if (port < 0 || port > 65535) throw CLI::ValidationError(option, "expected a port 0-65535 in '" + s + "'");
  return {s.substr(0, colon), static_cast<std::uint16_t>(port)};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fault_proxy: forwards TCP with injected delay, jitter, fragmentation and resets"};
  std::string listen = "127.0.0.1:0", upstream;
  double delay_ms = 0, jitter_ms = 0;
  std::size_t chunk_max = 0, cut_min = 0, cut_max = 0;
  app.add_option("--listen", listen, "IP:PORT to listen on (port 0: an ephemeral one)")->capture_default_str();
  app.add_option("--upstream", upstream, "IP:PORT of the server")->required();
  app.add_option("--delay-ms", delay_ms, "delay before each forwarded piece")->check(CLI::NonNegativeNumber);
  app.add_option("--jitter-ms", jitter_ms, "uniform jitter around the delay")->check(CLI::NonNegativeNumber);
  app.add_option("--chunk-max", chunk_max, "forward in pieces of at most this many bytes (0: as read)");
  app.add_option("--cut-min-bytes", cut_min, "reset each connection after a random number of bytes towards the client, at least this...");
  app.add_option("--cut-max-bytes", cut_max, "...and at most this (0: never)");
  CLI11_PARSE(app, argc, argv);
  if (cut_max > 0 && cut_min > cut_max) {
    std::fprintf(stderr, "fault_proxy: --cut-min-bytes %zu is above --cut-max-bytes %zu\n", cut_min, cut_max);
    return 2;
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before the proxy's threads start: they inherit it
  try {
    const auto [lip, lport] = split_endpoint(listen, "--listen");
    const auto [uip, uport] = split_endpoint(upstream, "--upstream");
    vgrasp::testing::FaultOptions o;
    o.chunk_max = chunk_max;
    o.delay = std::chrono::microseconds(static_cast<long>(delay_ms * 1e3));
    o.jitter = std::chrono::microseconds(static_cast<long>(jitter_ms * 1e3));
    o.cut_min = cut_min;
    o.cut_max = cut_max;
    vgrasp::testing::FaultProxy proxy(lip, lport, uip, uport, o);
    std::printf("fault_proxy: listening on %s:%u (upstream %s)\n", lip.c_str(), proxy.port(), upstream.c_str());
    std::fflush(stdout);
    int sig = 0;
    sigwait(&set, &sig);
    std::printf("fault_proxy: %d connections accepted, %d reset mid-stream\n", proxy.accepted(), proxy.cuts());
    std::fflush(stdout);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fault_proxy: %s\n", e.what());
    return 1;
  }
  return 0;
}

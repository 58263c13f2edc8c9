#pragma once
// A small fault-injecting TCP proxy for the tests: listens on an ephemeral loopback port
// (or a given address), connects each accepted client to the upstream server, and
// forwards bytes both ways through plain blocking sockets (two pump threads
// per connection), injecting faults on the way:
//   chunk_max        forward in pieces of at most this many bytes (fragmentation)
//   delay / jitter   sleep base ± uniform jitter before each piece (latency, jitter)
//   cut_after_bytes  after this many bytes towards the client (a random value in
//                    [cut_min, cut_max] per connection), reset the connection
//                    (SO_LINGER 0: RST), typically in the middle of a message
//   refuse           accept and close at once (the server is "down")
//   drop_connections end every open connection now
//   blackhole_connections  the open connections go silent both ways and stay open
//                    (a peer that vanished without FIN or RST: half-open TCP);
//                    connections made afterwards work normally
// The sleeping here is the injected fault itself, never a wait for a test to pass.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace vgrasp::testing {

struct FaultOptions {
  std::size_t chunk_max = 0;             ///< 0 = forward what was read
  std::chrono::microseconds delay{0};
  std::chrono::microseconds jitter{0};
  std::size_t cut_min = 0, cut_max = 0;  ///< 0 = never cut
};

class FaultProxy {
 public:
  FaultProxy(std::uint16_t upstream_port, FaultOptions options) : FaultProxy("127.0.0.1", 0, "127.0.0.1", upstream_port, options) {}
  /// Listens on listen_ip:listen_port (0: an ephemeral one) and forwards to upstream_ip:upstream_port (IPv4).
  FaultProxy(const std::string& listen_ip, std::uint16_t listen_port, const std::string& upstream_ip,
             std::uint16_t upstream_port, FaultOptions options)
      : upstream_(upstream_port), opt_(options) {
    if (::inet_pton(AF_INET, upstream_ip.c_str(), &upstream_ip_) != 1)
      throw std::invalid_argument("FaultProxy: upstream address '" + upstream_ip + "' is not an IPv4 address");
    in_addr listen_addr{};
    if (::inet_pton(AF_INET, listen_ip.c_str(), &listen_addr) != 1)
      throw std::invalid_argument("FaultProxy: listen address '" + listen_ip + "' is not an IPv4 address");
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr = listen_addr;
    a.sin_port = htons(listen_port);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 16) != 0)
      throw std::runtime_error("FaultProxy: cannot listen on " + listen_ip + ":" + std::to_string(listen_port));
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    acceptor_ = std::thread([this] { accept_loop(); });
  }
  ~FaultProxy() {
    stop_ = true;
    acceptor_.join();
    {
      std::lock_guard lock(m_);
      for (int fd : fds_)
        if (fd >= 0) ::shutdown(fd, SHUT_RDWR);
    }
    for (auto& t : pumps_) t.join();
    std::lock_guard lock(m_);
    for (int fd : fds_)
      if (fd >= 0) ::close(fd);
    ::close(listen_fd_);
  }
  std::uint16_t port() const { return port_; }
  void set_refuse(bool r) { refuse_ = r; }
  void set_cut(std::size_t cut_min, std::size_t cut_max) {
    std::lock_guard lock(m_);
    opt_.cut_min = cut_min;
    opt_.cut_max = cut_max;
  }
  /// Drops every open connection (both sides see the stream end).
  void drop_connections() {
    std::lock_guard lock(m_);
    for (int fd : fds_)
      if (fd >= 0) ::shutdown(fd, SHUT_RDWR);
  }
  /// Every open connection from now on swallows what it reads, both ways, and never closes.
  void blackhole_connections() { blackhole_epoch_ = accepted_.load(); }
  int accepted() const { return accepted_; }
  int cuts() const { return cuts_; }

 private:
  void accept_loop() {
    while (!stop_) {
      pollfd p{listen_fd_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const int c = ::accept(listen_fd_, nullptr, nullptr);
      if (c < 0) continue;
      if (refuse_) {
        ::close(c);
        continue;
      }
      const int u = ::socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr = upstream_ip_;
      a.sin_port = htons(upstream_);
      if (::connect(u, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(u);
        ::close(c);
        continue;
      }
      ++accepted_;
      std::lock_guard lock(m_);
      std::size_t cut = 0;
      if (opt_.cut_max > 0) cut = std::uniform_int_distribution<std::size_t>(opt_.cut_min, opt_.cut_max)(rng_);
      fds_.push_back(c);
      fds_.push_back(u);
      const int index = accepted_;
      pumps_.emplace_back([this, u, c, cut, index] { pump(u, c, cut, true, index); });
      pumps_.emplace_back([this, c, u, index] { pump(c, u, 0, false, index); });
    }
  }

  // from → to; `cut` bytes (0 = never) then a reset of `to` (the client side).
  void pump(int from, int to, std::size_t cut, bool downstream, int index) {
    std::vector<char> buf(65536);
    std::size_t forwarded = 0;
    std::mt19937 rng(static_cast<unsigned>(from * 7919 + to));
    for (;;) {
      const ssize_t n = ::read(from, buf.data(), buf.size());
      if (n <= 0) {
        if (index <= blackhole_epoch_) continue_silently(from);
        break;
      }
      if (index <= blackhole_epoch_) continue;  // swallowed
      std::size_t off = 0;
      while (off < static_cast<std::size_t>(n)) {
        std::size_t piece = static_cast<std::size_t>(n) - off;
        if (opt_.chunk_max > 0) piece = std::min(piece, std::uniform_int_distribution<std::size_t>(1, opt_.chunk_max)(rng));
        if (downstream && cut > 0) piece = std::min(piece, cut - forwarded);
        if (opt_.delay.count() > 0 || opt_.jitter.count() > 0) {
          const auto j = opt_.jitter.count() > 0
                             ? std::uniform_int_distribution<long>(-opt_.jitter.count(), opt_.jitter.count())(rng)
                             : 0L;
          std::this_thread::sleep_for(std::chrono::microseconds(std::max(0L, static_cast<long>(opt_.delay.count()) + j)));
        }
        if (::send(to, buf.data() + off, piece, MSG_NOSIGNAL) != static_cast<ssize_t>(piece)) goto done;
        off += piece;
        forwarded += piece;
        if (downstream && cut > 0 && forwarded >= cut) {
          linger l{1, 0};  // RST, not FIN: a reset in the middle of a message
          ::setsockopt(to, SOL_SOCKET, SO_LINGER, &l, sizeof l);
          ++cuts_;
          ::shutdown(from, SHUT_RDWR);
          close_now(to);  // close() with linger 0 sends the RST
          return;
        }
      }
    }
  done:
    ::shutdown(to, SHUT_RDWR);
    ::shutdown(from, SHUT_RDWR);
  }

  // A blackholed connection never shows an end either: wait for the proxy's own shutdown.
  void continue_silently(int) {
    while (!stop_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

  void close_now(int fd) {
    std::lock_guard lock(m_);
    for (int& f : fds_)
      if (f == fd) {
        ::close(fd);
        f = -1;
      }
  }

  in_addr upstream_ip_{};
  std::uint16_t upstream_, port_ = 0;
  FaultOptions opt_;
  int listen_fd_ = -1;
  std::atomic<bool> stop_{false}, refuse_{false};
  std::atomic<int> accepted_{0}, cuts_{0};
  std::atomic<int> blackhole_epoch_{0};  ///< connections with index <= this are blackholed
  std::thread acceptor_;
  std::mutex m_;
  std::vector<int> fds_;
  std::vector<std::thread> pumps_;
  std::mt19937_64 rng_{7};
};

}  // namespace vgrasp::testing

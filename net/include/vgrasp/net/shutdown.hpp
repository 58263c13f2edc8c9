#pragma once
// What ends a process's io loop: SIGINT, SIGTERM or --duration. Calls `on_shutdown` once,
// on the io thread, with the reason ("SIGINT", "SIGTERM", "--duration reached").
#include <functional>
#include <string>

#include "vgrasp/net/asio.hpp"

namespace vgrasp::net {

class ShutdownTriggers {
 public:
  /// `duration_s` > 0 arms the timer; 0 waits for a signal only.
  ShutdownTriggers(asio::io_context& io, double duration_s, std::function<void(const std::string& why)> on_shutdown)
      : signals_(io, SIGINT, SIGTERM), timer_(io), on_shutdown_(std::move(on_shutdown)) {
    signals_.async_wait([this](const boost::system::error_code& ec, int sig) {
      if (!ec) fire(sig == SIGINT ? "SIGINT" : "SIGTERM");
    });
    if (duration_s > 0) {
      timer_.expires_after(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(duration_s)));
      timer_.async_wait([this](const boost::system::error_code& ec) {
        if (!ec) fire("--duration reached");
      });
    }
  }
  /// Disarms both (call from on_shutdown, or when ending for another reason).
  void cancel() {
    boost::system::error_code ec;
    signals_.cancel(ec);
    timer_.cancel();
  }

 private:
  void fire(const std::string& why) {
    if (fired_) return;
    fired_ = true;
    on_shutdown_(why);
  }
  asio::signal_set signals_;
  asio::steady_timer timer_;
  std::function<void(const std::string&)> on_shutdown_;
  bool fired_ = false;
};

}  // namespace vgrasp::net

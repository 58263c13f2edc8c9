#include "vgrasp/inspect/player.hpp"

#include "vgrasp/io/log.hpp"

namespace vgrasp::inspect {

namespace {
net::ServerOptions without_heartbeats(net::ServerOptions o) {
  o.session.heartbeat_period = std::chrono::milliseconds(0);
  return o;
}
}  // namespace

Player::Player(net::asio::io_context& io, Recording recording, PlayerOptions options)
    : io_(io),
      recording_(std::move(recording)),
      options_(std::move(options)),
      server_(io, without_heartbeats(options_.server), net::make_hello(v1::ROLE_PLAYER, "inspect play"),
              net::Server::Handlers{[this](const net::Session::Ptr&) { timer_.cancel(); }, {}}),
      timer_(io) {}

void Player::start() {
  server_.start();
  net::asio::co_spawn(io_, run(), net::asio::detached);
}

void Player::stop() {
  stopped_ = true;
  timer_.cancel();
  server_.stop();
}

net::asio::awaitable<void> Player::run() {
  boost::system::error_code ec;
  while (!stopped_ && server_.ready_client_count() < options_.wait_for_clients) {
    timer_.expires_after(std::chrono::milliseconds(50));
    co_await timer_.async_wait(net::asio::redirect_error(net::asio::use_awaitable, ec));
  }
  do {
    const auto start = std::chrono::steady_clock::now();
    std::int64_t first_stamp = 0;
    for (const auto& f : recording_.frames) {
      if (stopped_) co_return;
      if (f.stamp_ns != 0) {
        if (first_stamp == 0) first_stamp = f.stamp_ns;
        if (options_.rate > 0) {
          const auto offset = std::chrono::nanoseconds(
              static_cast<long long>(static_cast<double>(f.stamp_ns - first_stamp) / options_.rate));
          timer_.expires_at(start + offset);
          co_await timer_.async_wait(net::asio::redirect_error(net::asio::use_awaitable, ec));
          if (stopped_) co_return;
        }
      }
      if (options_.rate <= 0) {
        // Flat out: pace by the slowest client's queue instead of dropping anything.
        while (!stopped_ && server_.queued_frames() > 32) {
          timer_.expires_after(std::chrono::milliseconds(1));
          co_await timer_.async_wait(net::asio::redirect_error(net::asio::use_awaitable, ec));
        }
      }
      auto frame = std::make_shared<std::string>();
      proto::append_frame(f.body, *frame);
      // At recorded speed behave like the vision server (a newer observation replaces an
      // unsent one); flat out, deliver everything.
      const bool conflate = options_.rate > 0 && f.envelope.has_marker_observation();
      server_.broadcast_frame(frame, conflate ? net::Conflation::kObservation : net::Conflation::kNone);
      ++played_;
    }
  } while (options_.loop && !stopped_);
  // Let the last frames drain (bounded) before announcing the end.
  for (int i = 0; i < 200 && !stopped_ && server_.queued_frames() > 0; ++i) {
    timer_.expires_after(std::chrono::milliseconds(5));
    co_await timer_.async_wait(net::asio::redirect_error(net::asio::use_awaitable, ec));
  }
  log::info("played {} frames", played_);
  if (on_finished) on_finished();
}

}  // namespace vgrasp::inspect

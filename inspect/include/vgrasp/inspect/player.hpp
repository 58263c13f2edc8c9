#pragma once
// `inspect play`: serves a recording as if it were a vision server (Hello role
// PLAYER), replaying every recorded frame verbatim, paced by the time stamps in
// the messages (scaled by `rate`; rate 0 = as fast as possible). It sends no
// heartbeats of its own: the recorded ones are replayed, so re-recording a
// playback reproduces the file byte for byte. At rate > 0 a newer observation
// replaces an unsent one for a slow client (as the vision server does); at
// rate 0 nothing is dropped and the slowest client sets the pace.

#include <functional>
#include <memory>

#include "vgrasp/inspect/recording.hpp"
#include "vgrasp/net/server.hpp"

namespace vgrasp::inspect {

struct PlayerOptions {
  net::ServerOptions server;
  double rate = 1.0;
  bool loop = false;
  std::size_t wait_for_clients = 1;  ///< start once this many clients are ready
};

class Player {
 public:
  Player(net::asio::io_context& io, Recording recording, PlayerOptions options);
  void start();
  void stop();
  std::uint16_t port() const { return server_.port(); }
  std::uint64_t frames_played() const { return played_; }
  std::function<void()> on_finished;

 private:
  net::asio::awaitable<void> run();

  net::asio::io_context& io_;
  Recording recording_;
  PlayerOptions options_;
  net::Server server_;
  net::asio::steady_timer timer_;
  std::uint64_t played_ = 0;
  bool stopped_ = false;
};

}  // namespace vgrasp::inspect

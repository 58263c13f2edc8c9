// Observation times on the control client's clock: the vision server's clock offset is
// measured from the Hello/Heartbeat echoes and taken out; an observation captured in
// this machine's future, or going back in time, is dropped; and a stream that arrives
// two seconds late never makes the robot step — the age counts, not the arrival.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "../support/fake_vision_server.hpp"
#include "vgrasp/control/safety_filter.hpp"
#include "vgrasp/control_client/behaviour.hpp"
#include "vgrasp/control_client/vision_link.hpp"
#include "vgrasp/sim/world.hpp"

namespace vgrasp::testing {
namespace {

using namespace std::chrono_literals;
constexpr std::int64_t kSecond = 1'000'000'000;

Pose ahead(double z) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitY()).toRotationMatrix();  // facing the camera
  X.translation() = Vec3(0.02, -0.01, z);
  return X;
}

// Runs `io` until `done` or the deadline (wall clock); true when done.
bool run_until(net::asio::io_context& io, std::function<bool()> done, std::chrono::milliseconds deadline) {
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (!done() && std::chrono::steady_clock::now() < end) io.run_for(10ms);
  return done();
}

struct LinkUnderTest {
  net::asio::io_context io;
  std::optional<FakeVisionServer> server;
  std::optional<control_client::VisionLink> link;
  std::vector<control_client::ObservationTiming> timings;
  std::vector<control_client::TargetState> states;  // every transition's new state
  explicit LinkUnderTest(std::int64_t server_offset_ns, std::chrono::milliseconds watchdog = 500ms) {
    server.emplace(io, server_offset_ns);
    control_client::VisionLinkOptions o;
    o.client.server = {"127.0.0.1", server->port()};
    o.watchdog = watchdog;
    link.emplace(io, o,
                 control_client::VisionLink::Handlers{
                     [this](const v1::MarkerObservation&, const control_client::ObservationTiming& t) {
                       timings.push_back(t);
                     },
                     {},
                     [this](control_client::TargetState, control_client::TargetState to, const std::string&) {
                       states.push_back(to);
                     },
                     {}});
    link->start();
    EXPECT_TRUE(run_until(io, [&] { return link->connected() && link->clock().has_value(); }, 3000ms));
  }
};

TEST(ObservationTime, AServerFiveSecondsAheadIsMeasuredAndItsFreshObservationsAreFresh) {
  LinkUnderTest t(5 * kSecond);
  const auto c = t.link->clock();
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->peer_minus_local_ns * 1e-9, 5.0, 0.01);
  for (int k = 0; k < 5; ++k) {
    t.server->publish(ahead(1.0), t.server->now_ns());  // captured now, on the server's clock
    run_until(t.io, [&] { return t.timings.size() > static_cast<std::size_t>(k); }, 1000ms);
  }
  ASSERT_EQ(t.timings.size(), 5u) << "none dropped as future-dated";
  for (const auto& timing : t.timings) {
    EXPECT_TRUE(timing.clock_estimated);
    EXPECT_GE(timing.age_s, -0.01);
    EXPECT_LT(timing.age_s, 0.1) << "taken 5 s in the future without the offset";
  }
  EXPECT_EQ(t.link->stats().future_dated, 0u);
}

// One rule for what the robot acts on: an AMBIGUOUS observation with its pose is handed
// to the behaviour, so the link calls the target seen (AMBIGUOUS), not LOST; from there
// the watchdog trips like from FOUND.
TEST(ObservationTime, AnAmbiguousObservationIsSeenAndTheWatchdogTripsFromIt) {
  using control_client::TargetState;
  LinkUnderTest t(0, 200ms);
  t.server->publish(ahead(1.0), t.server->now_ns());
  ASSERT_TRUE(run_until(t.io, [&] { return t.link->target_state() == TargetState::kFound; }, 1000ms));
  t.server->publish(ahead(1.0), t.server->now_ns(), 0.0, true);
  ASSERT_TRUE(run_until(t.io, [&] { return t.timings.size() == 2; }, 1000ms));
  EXPECT_EQ(t.link->target_state(), TargetState::kAmbiguous);
  EXPECT_EQ(t.link->stats().ambiguous, 1u);
  EXPECT_EQ(t.link->stats().found, 1u);
  ASSERT_TRUE(run_until(t.io, [&] { return t.link->target_state() == TargetState::kLost; }, 1000ms))
      << "no observation for 200 ms after an AMBIGUOUS one";
  EXPECT_EQ(t.link->stats().watchdog_trips, 1u);
  EXPECT_EQ(t.states, (std::vector<TargetState>{TargetState::kFound, TargetState::kAmbiguous, TargetState::kLost}));
}

TEST(ObservationTime, FutureDatedOrBackwardsObservationsAreDroppedAndTheNextFreshOneAccepted) {
  LinkUnderTest t(0);
  t.server->publish(ahead(1.0), t.server->now_ns() + 10 * kSecond);
  t.server->publish(ahead(1.0), t.server->now_ns() + 200'000'000);  // 0.2 s: beyond the 50 ms bound
  t.server->publish(ahead(1.0), t.server->now_ns());
  ASSERT_TRUE(run_until(t.io, [&] { return !t.timings.empty(); }, 2000ms));
  EXPECT_EQ(t.link->stats().future_dated, 2u);
  EXPECT_EQ(t.timings.size(), 1u) << "the fresh one after them is taken";
  const std::int64_t last = t.server->now_ns();
  t.server->publish(ahead(1.0), last);
  t.server->publish(ahead(1.0), last - kSecond);  // older than the one before it
  t.server->publish(ahead(1.0), t.server->now_ns());
  ASSERT_TRUE(run_until(t.io, [&] { return t.timings.size() >= 3; }, 2000ms));
  EXPECT_EQ(t.link->stats().time_backwards, 1u);
  EXPECT_EQ(t.timings.size(), 3u);
}

// The control client's loop (as control_client --robot dry-run runs it) around a
// kinematic robot in the simulator's world, observations made from the true camera and
// marker poses and published through the fake server `delay` after their capture.
struct LoopRun {
  std::uint64_t steps = 0, observations = 0, object_motions = 0;
};
LoopRun run_loop(std::chrono::nanoseconds delay, std::chrono::seconds run_for, bool survey) {
  const control::RobotDescription desc = control::suralp_description();
  sim::WorldConfig wc;
  wc.placement.distance_m = 1.2;
  wc.clutter = false;
  sim::World world(desc, wc);
  control_client::ClientConfig cfg;
  cfg.search.survey = survey;
  control::SafetyFilter safety(world.robot(), desc, cfg.safety);
  control_client::Behaviour behaviour(desc, cfg, safety);
  net::asio::io_context io;
  FakeVisionServer server(io);
  control_client::VisionLinkOptions o;
  o.client.server = {"127.0.0.1", server.port()};
  control_client::VisionLink link(
      io, o,
      control_client::VisionLink::Handlers{
          [&](const v1::MarkerObservation& obs, const control_client::ObservationTiming& timing) {
            const double t = control_client::capture_robot_time(obs, timing, world.robot().read().t_s, false);
            control_client::observe(behaviour, safety, desc, {t, proto::from_proto(obs.x_co()), obs.frame_sequence()},
                                    proto::observation_sigma(obs, server.camera().fx, server.camera().fy));
          },
          {}, {}, {}});
  link.start();
  // 100 Hz control ticks in real time; a camera frame every 33 ms, published `delay` late.
  struct Pending {
    Pose X_CO;
    std::int64_t capture_ns;
  };
  std::deque<Pending> in_flight;
  net::asio::steady_timer tick(io);
  std::function<void()> arm;
  auto next = std::chrono::steady_clock::now();
  auto last = next;
  arm = [&] {
    next += 10ms;
    tick.expires_at(next);
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      // The robot's clock advances with the wall clock, as a real robot's does: a tick the
      // machine delayed covers the time it was late (a fixed 10 ms step would let robot time
      // fall behind the capture stamps on a loaded machine and fake a moving box).
      const auto now = std::chrono::steady_clock::now();
      world.step(std::clamp(std::chrono::duration<double>(now - last).count(), 0.001, 0.1));
      last = now;
      if (world.camera_due()) {
        world.skip_camera_frame();
        const Pose X_CO = world.X_WC().inverse() * world.X_WO();
        if (X_CO.translation().z() > 0.2) in_flight.push_back({X_CO, server.now_ns()});
      }
      while (!in_flight.empty() && server.now_ns() - in_flight.front().capture_ns >= delay.count()) {
        server.publish(in_flight.front().X_CO, in_flight.front().capture_ns);
        in_flight.pop_front();
      }
      safety.check(world.time());
      behaviour.tick(world.time());
      arm();
    });
  };
  arm();
  io.run_for(run_for);
  LoopRun r;
  r.observations = link.stats().observations;
  r.steps = world.robot().read().steps_done + (world.robot().read().standing_still ? 0 : 1);
  r.object_motions = safety.counters().object_motion;
  return r;
}

// 8 s each: the late stream must bring as many observations as the time the on-time one
// takes to its first step (with arrival-time stamping the late one then walks too:
// checked, and a 5 s window was too short to tell).
TEST(ObservationTime, ObservationsTwoSecondsLateCommandNoStep) {
  const LoopRun fresh = run_loop(0ns, 8s, false), late = run_loop(2s, 8s, false);
  EXPECT_GT(fresh.steps, 0u) << "on time, the robot walks toward the box";
  EXPECT_EQ(late.steps, 0u) << "two seconds late, it must not";
  EXPECT_GT(late.observations, 100u) << "the late observations did arrive (6 s of the 8 at 30 Hz)";
  std::printf("2 s late: %llu observations received, no step; on time: %llu observations\n",
              static_cast<unsigned long long>(late.observations), static_cast<unsigned long long>(fresh.observations));
}

// 100 ms between capture and arrival while the neck sweeps its tilt range (the survey,
// 40 deg/s): taken with the neck where it was at capture, the box stays put in the world
// frame; taken with the neck where it is on arrival, it would seem to move 7 cm/s and
// more, and the safety layer would keep stopping the walk.
TEST(ObservationTime, LatencyWhileTheNeckTurnsIsNotObjectMotion) {
  const LoopRun r = run_loop(100ms, 6s, true);
  EXPECT_GT(r.observations, 100u);
  EXPECT_EQ(r.object_motions, 0u);
  std::printf("100 ms late while surveying: %llu observations, %llu apparent object motions\n",
              static_cast<unsigned long long>(r.observations), static_cast<unsigned long long>(r.object_motions));
}

}  // namespace
}  // namespace vgrasp::testing

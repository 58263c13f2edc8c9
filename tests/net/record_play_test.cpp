#include <filesystem>
#include <fstream>
#include <iterator>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "../support/temp_dir.hpp"
#include "vgrasp/inspect/player.hpp"
#include "vgrasp/inspect/recording.hpp"

namespace vgrasp::testing {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Records `n` frames after the handshake, as `inspect record` does.
void record(std::uint16_t port, const std::filesystem::path& file, int n) {
  RawClient c(port);
  c.send_hello();
  auto hello = c.next();
  ASSERT_TRUE(hello && hello->has_hello());
  inspect::RecordingWriter w(file.string());
  for (int i = 0; i < n; ++i) {
    auto body = c.next_raw();
    ASSERT_TRUE(body) << "frame " << i;
    w.write_frame(*body);
  }
}

using RecordPlay = TempDirTest;

TEST_F(RecordPlay, ReplayingARecordingReproducesItByteForByte) {
  const auto first = dir_ / "first.bin", second = dir_ / "second.bin";
  {
    LiveServer server;
    record(server.port(), first, 60);
  }
  auto rec = inspect::read_recording(first.string());
  ASSERT_FALSE(rec.damaged) << rec.damage;
  ASSERT_EQ(rec.frames.size(), 60u);
  // After the handshake: the server's clock echo of our Hello, then CameraInfo.
  ASSERT_TRUE(rec.frames[0].envelope.has_heartbeat());
  EXPECT_NE(rec.frames[0].envelope.heartbeat().echo_sender_time_ns(), 0);
  EXPECT_TRUE(rec.frames[1].envelope.has_camera_info()) << "CameraInfo comes next";

  for (double rate : {0.0, 4.0}) {
    net::asio::io_context io;
    inspect::PlayerOptions po;
    po.server.port = 0;
    po.rate = rate;
    inspect::Player player(io, rec, po);
    player.on_finished = [&] {};
    player.start();
    std::thread t([&] { io.run(); });
    record(player.port(), second, 60);
    net::asio::post(io, [&] {
      player.stop();
      io.stop();
    });
    t.join();
    EXPECT_EQ(slurp(first), slurp(second)) << "rate " << rate;
  }
}

TEST_F(RecordPlay, DamagedRecordingPlaysUpToTheDamageAndSaysWhere) {
  const auto file = dir_ / "rec.bin";
  {
    LiveServer server;
    record(server.port(), file, 20);
  }
  const std::string bytes = slurp(file);
  // Truncated in the middle of the last frames.
  const auto cut = dir_ / "cut.bin";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() - 40);
  auto rec = inspect::read_recording(cut.string());
  EXPECT_TRUE(rec.damaged);
  EXPECT_GE(rec.frames.size(), 15u);
  EXPECT_LT(rec.frames.size(), 20u);
  EXPECT_THAT(rec.damage, ::testing::HasSubstr("byte"));
  // Corrupted: garbage in place of a length prefix after the first frame.
  auto whole = inspect::read_recording(file.string());
  std::string bad = bytes;
  const std::size_t prefix = (static_cast<unsigned char>(bad[0]) & 0x80) ? 2 : 1;  // CameraInfo < 16 KiB
  const std::size_t second_start = prefix + whole.frames[0].body.size();
  for (int i = 0; i < 11; ++i) bad[second_start + static_cast<std::size_t>(i)] = '\xff';
  const auto corrupt = dir_ / "corrupt.bin";
  std::ofstream(corrupt, std::ios::binary) << bad;
  auto rec2 = inspect::read_recording(corrupt.string());
  EXPECT_TRUE(rec2.damaged);
  EXPECT_EQ(rec2.frames.size(), 1u);
  EXPECT_THAT(rec2.damage, ::testing::HasSubstr("byte " + std::to_string(second_start)));
}

}  // namespace
}  // namespace vgrasp::testing

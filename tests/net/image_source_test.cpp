// images:GLOB sources: photos are independent frames unless told they are a sequence,
// and an unreadable file is skipped on every pass of --loop without ending the stream.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "../support/raw_client.hpp"
#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/vision/renderer.hpp"
#include "vgrasp/vision_server/frame_source.hpp"
#include "vgrasp/vision_server/vision_server.hpp"

namespace vgrasp::vision_server {
namespace {

std::filesystem::path make_folder(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const cv::Mat img(48, 64, CV_8UC3, cv::Scalar(40, 35, 190));
  cv::imwrite((dir / "a.png").string(), img);
  std::ofstream(dir / "b.png") << "not a png";
  cv::imwrite((dir / "c.png").string(), img);
  return dir;
}

TEST(ImageSource, PhotosAreIndependentFramesUnlessASequenceIsAskedFor) {
  const auto dir = make_folder("vgrasp_image_source_independent");
  SourceOptions o;
  o.fps = 0;
  auto photos = open_source("images:" + (dir / "*.png").string(), o);
  auto f = photos->next();
  ASSERT_TRUE(f);
  EXPECT_TRUE(f->independent);
  EXPECT_EQ(std::filesystem::path(f->name).filename(), "a.png");
  o.images_are_sequence = true;
  auto sequence = open_source("images:" + (dir / "*.png").string(), o);
  f = sequence->next();
  ASSERT_TRUE(f);
  EXPECT_FALSE(f->independent);
}

TEST(ImageSource, AnUnreadableFileDoesNotEndALoopingStream) {
  const auto dir = make_folder("vgrasp_image_source_loop");
  SourceOptions o;
  o.fps = 0;
  o.loop = true;
  auto src = open_source("images:" + (dir / "*.png").string(), o);
  // Three files, one unreadable: it used to be counted on every pass, ending the stream
  // after three passes (unreadable count ≥ number of files).
  int frames = 0;
  for (int i = 0; i < 20; ++i) {
    auto f = src->next();
    ASSERT_TRUE(f) << "the stream ended after " << frames << " frames";
    EXPECT_NE(std::filesystem::path(f->name).filename(), "b.png");
    ++frames;
  }
  EXPECT_EQ(frames, 20);
}

// A folder of rendered views of the marker, with its calibration.
std::filesystem::path make_photos(const char* name, int photos) {
  const auto dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const vision::CameraIntrinsics cam = vision::default_synthetic_camera();
  vision::RenderWorkspace ws;
  for (int k = 0; k < photos; ++k) {
    vision::MarkerScene scene;
    scene.X_CO.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    scene.X_CO.translation() = Vec3(0.02 * k - 0.1, 0.01, 0.8 + 0.05 * k);
    vision::RenderOptions ro;
    ro.seed = static_cast<std::uint64_t>(k + 1);
    char file[32];
    std::snprintf(file, sizeof file, "photo_%02d.png", k);
    cv::imwrite((dir / file).string(), vision::render_marker_scene(cam, scene, ro, ws).image);
  }
  io::save_camera_calibration((dir / "camera.yaml").string(), cam, 0.0);
  return dir;
}

// Serves the photos (held until one client listens, `fps` pacing; at the end of the source
// the server drains and closes) to a client that connects 300 ms late; returns the
// observations' frame sequences as received.
std::vector<std::uint64_t> serve_photos(const std::filesystem::path& dir, double fps, std::uint64_t* processed_early) {
  VisionServerOptions o;
  o.source = "images:" + (dir / "*.png").string();
  o.source_options.fps = fps;
  o.calibration_path = (dir / "camera.yaml").string();
  o.server.port = 0;
  o.wait_for_clients = 1;
  net::asio::io_context io;
  VisionServer server(io, o);
  server.on_source_end = [&] { server.after_drain([&] { server.stop(); }); };
  server.start();
  std::thread io_thread([&] { io.run_for(std::chrono::seconds(20)); });
  // Unheld, a 30 Hz source would be a third over by the time this client arrives.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  *processed_early = server.stats().frames.load();
  testing::RawClient client(server.port());
  client.send_hello();
  std::vector<std::uint64_t> sequences;
  while (auto e = client.next(std::chrono::milliseconds(5000)))
    if (e->has_marker_observation()) sequences.push_back(e->marker_observation().frame_sequence());
  io_thread.join();
  return sequences;
}

// The network route with a folder of photos, paced: every photo's observation arrives, in
// order, exactly once, none processed before the client listened.
TEST(ImageSource, EveryPhotoReachesAClientThatWasWaitedFor) {
  const int photos = 12;
  std::uint64_t early = 0;
  const auto sequences = serve_photos(make_photos("vgrasp_image_source_every", photos), 30, &early);
  EXPECT_EQ(early, 0u) << "no photo may be processed before a client listens";
  ASSERT_EQ(sequences.size(), static_cast<std::size_t>(photos));
  for (int k = 0; k < photos; ++k) EXPECT_EQ(sequences[static_cast<std::size_t>(k)], static_cast<std::uint64_t>(k + 1));
}

// Flat out, a live stream conflates (a client gets the newest observation, not every one:
// `detect` is the tool for every frame at any speed), but the source's last observation is
// written before the server closes the connection.
TEST(ImageSource, TheLastObservationIsWrittenBeforeTheServerCloses) {
  const int photos = 40;
  const auto dir = make_photos("vgrasp_image_source_last", photos);
  for (int run = 0; run < 3; ++run) {
    std::uint64_t early = 0;
    const auto sequences = serve_photos(dir, 0, &early);
    ASSERT_FALSE(sequences.empty());
    EXPECT_EQ(sequences.back(), static_cast<std::uint64_t>(photos)) << "run " << run;
    EXPECT_TRUE(std::is_sorted(sequences.begin(), sequences.end()));
  }
}

}  // namespace
}  // namespace vgrasp::vision_server

// images:GLOB sources: photos are independent frames unless told they are a sequence,
// and an unreadable file is skipped on every pass of --loop without ending the stream.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "vgrasp/vision_server/frame_source.hpp"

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

}  // namespace
}  // namespace vgrasp::vision_server

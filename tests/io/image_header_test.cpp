// Image sizes from the header alone: what OpenCV encodes, read back; a forged header
// that claims a huge image is read as claimed (so the limit can refuse it); anything
// that is not PNG or JPEG is not an image.
#include "vgrasp/io/image_header.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace vgrasp::io {
namespace {

std::string encode(const std::string& ext, const cv::Mat& m, std::vector<int> params = {}) {
  std::vector<uchar> b;
  cv::imencode(ext, m, b, params);
  return {b.begin(), b.end()};
}

TEST(ImageHeader, SizesOfWhatOpenCvEncodesAreReadBack) {
  const cv::Mat grey = cv::Mat::zeros(37, 53, CV_8U), colour = cv::Mat::zeros(480, 640, CV_8UC3);
  for (const auto& [ext, format] : {std::pair{".png", "png"}, {".jpg", "jpeg"}})
    for (const cv::Mat* m : {&grey, &colour}) {
      const auto h = read_image_header(encode(ext, *m));
      ASSERT_TRUE(h) << ext;
      EXPECT_EQ(h->format, format);
      EXPECT_EQ(h->width, static_cast<std::uint32_t>(m->cols));
      EXPECT_EQ(h->height, static_cast<std::uint32_t>(m->rows));
    }
  const auto progressive = read_image_header(encode(".jpg", colour, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  ASSERT_TRUE(progressive);
  EXPECT_EQ(progressive->width, 640u);
}

TEST(ImageHeader, AForgedHugeSizeIsReadAsClaimed) {
  std::string png = encode(".png", cv::Mat::zeros(4, 4, CV_8U));
  // IHDR width and height at bytes 16..23, big-endian: claim 100000 x 100000.
  for (int k : {16, 20}) {
    png[static_cast<std::size_t>(k)] = 0;
    png[static_cast<std::size_t>(k + 1)] = 0x01;
    png[static_cast<std::size_t>(k + 2)] = static_cast<char>(0x86);
    png[static_cast<std::size_t>(k + 3)] = static_cast<char>(0xA0);
  }
  const auto h = read_image_header(png);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->pixels(), 10'000'000'000ull);
}

TEST(ImageHeader, OtherFormatsAndTruncatedHeadersAreNotImages) {
  std::string why;
  EXPECT_FALSE(read_image_header(encode(".bmp", cv::Mat::zeros(8, 8, CV_8U)), &why));
  EXPECT_EQ(why, "not a PNG or JPEG image");
  EXPECT_FALSE(read_image_header(encode(".png", cv::Mat::zeros(8, 8, CV_8U)).substr(0, 20), &why));
  EXPECT_FALSE(read_image_header(encode(".jpg", cv::Mat::zeros(8, 8, CV_8U)).substr(0, 40), &why));
  EXPECT_FALSE(read_image_header("", &why));
  EXPECT_FALSE(read_image_header(std::string("\xff\xd8\xff", 3), &why));
}

}  // namespace
}  // namespace vgrasp::io

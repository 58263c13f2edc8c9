// The calibrate tool end to end: rendered chessboard PNGs on disk → YAML → loaded back.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "../support/temp_dir.hpp"
#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/vision/renderer.hpp"

namespace vgrasp {
namespace {

namespace fs = std::filesystem;

class CalibrateTool : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "images");
  }

  void write_views(const vision::CameraIntrinsics& cam, int n) {
    vision::RenderWorkspace ws;
    vision::RenderOptions ro;
    ro.noise_sigma = 2;
    ro.blur_sigma_px = 0.6;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> U(-1, 1);
    vision::ChessboardScene cb;
    int written = 0;
    while (written < n) {
      const double z = 0.6 + 0.15 * U(rng);
      Pose X = Pose::Identity();
      const Vec3 axis = Vec3(U(rng), U(rng), 0).normalized();
      X.linear() = Eigen::AngleAxisd(0.25 * U(rng), Vec3::UnitZ()).toRotationMatrix() *
                   Eigen::AngleAxisd(0.75 * std::abs(U(rng)), axis).toRotationMatrix();
      X.translation() = Vec3(0.12 * U(rng) * z, 0.1 * U(rng) * z, z) - X.linear() * Vec3(4 * cb.square_m, 2.5 * cb.square_m, 0);
      ro.seed = rng();
      cb.X_CB = X;
      const auto r = vision::render_chessboard(cam, cb, ro, ws);
      if (!r.all_corners_in_image) continue;
      char name[32];
      std::snprintf(name, sizeof name, "view_%02d.png", written++);
      cv::imwrite((dir_ / "images" / name).string(), r.image);
    }
  }

  int run(const std::string& args, std::string* out = nullptr) {
    const auto log = dir_ / "out.txt";
    const int rc = std::system((std::string(VGRASP_CALIBRATE_BIN) + " " + args + " > " + log.string() + " 2>&1").c_str());
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (out) *out = text;
    return WEXITSTATUS(rc);
  }
};

TEST_F(CalibrateTool, RecoversRenderedIntrinsicsAndWritesLoadableYaml) {
  const auto truth = vision::default_synthetic_camera();
  write_views(truth, 12);
  std::ofstream(dir_ / "images" / "zz_not_an_image.png") << "garbage";
  // A stray image of another size sorted first must not veto the set (seen on OpenCV's own samples).
  cv::imwrite((dir_ / "images" / "aa_other_size.png").string(), cv::Mat(459, 612, CV_8UC3, cv::Scalar(90, 90, 90)));
  const auto yaml = dir_ / "cam.yaml";
  std::string out;
  ASSERT_EQ(run("--board 9x6 --square 0.025 --dir " + (dir_ / "images").string() + " -o " + yaml.string(), &out), 0)
      << out;
  EXPECT_THAT(out, ::testing::HasSubstr("zz_not_an_image.png"));
  EXPECT_THAT(out, ::testing::HasSubstr("unreadable image, skipped"));
  EXPECT_THAT(out, ::testing::HasSubstr("sub-pixel window"));
  EXPECT_THAT(out, ::testing::HasSubstr("size 612x459 differs from most images' 640x480"));
  const auto f = io::load_camera_calibration(yaml.string());
  EXPECT_NEAR(f.intrinsics.fx, truth.fx, 2.0);
  EXPECT_NEAR(f.intrinsics.fy, truth.fy, 2.0);
  EXPECT_NEAR(f.intrinsics.cx, truth.cx, 2.0);
  EXPECT_NEAR(f.intrinsics.cy, truth.cy, 2.0);
  EXPECT_NEAR(f.intrinsics.distortion[0], truth.distortion[0], 0.01);
  ASSERT_TRUE(f.rms_px);
  EXPECT_LT(*f.rms_px, 0.2);
}

TEST_F(CalibrateTool, WritesAReprojectionMapPerImage) {
  write_views(vision::default_synthetic_camera(), 6);
  const auto maps = dir_ / "maps";
  std::string out;
  ASSERT_EQ(run("--dir " + (dir_ / "images").string() + " --maps " + maps.string() + " -o " + (dir_ / "c.yaml").string(),
                &out), 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("worst corner"));
  for (int i = 0; i < 6; ++i) {
    const cv::Mat m = cv::imread((maps / ("view_0" + std::to_string(i) + ".residuals.png")).string());
    ASSERT_FALSE(m.empty()) << i;
    EXPECT_EQ(m.size(), cv::Size(640, 480));
  }
  EXPECT_FALSE(cv::imread((maps / "all.residuals.png").string()).empty());
}

// OpenCV's own real chessboard photos (Debian opencv-doc, not installed by scripts/setup:
// `apt-get install opencv-doc`, or VGRASP_OPENCV_DATA=folder). Skipped when absent.
TEST_F(CalibrateTool, OpenCvRealChessboardsReachTwoTenthsOfAPixel) {
  const char* env = std::getenv("VGRASP_OPENCV_DATA");
  const fs::path data = env ? env : "/usr/share/doc/opencv-doc/examples/data";
  if (!fs::exists(data / "left01.jpg")) GTEST_SKIP() << "OpenCV's sample chessboards not in " << data;
  for (const std::string side : {"left", "right"}) {
    std::string files;
    for (int n = 1; n <= 14; ++n) {
      char name[16];
      std::snprintf(name, sizeof name, "%02d.jpg", n);
      if (fs::exists(data / (side + name))) files += " " + (data / (side + name)).string();
    }
    const auto yaml = dir_ / (side + ".yaml");
    std::string out;
    ASSERT_EQ(run(files + " -o " + yaml.string(), &out), 0) << out;
    EXPECT_THAT(out, ::testing::HasSubstr("calibration from 13 images"));
    const auto f = io::load_camera_calibration(yaml.string());
    ASSERT_TRUE(f.rms_px);
    EXPECT_LE(*f.rms_px, 0.20) << side;
    std::printf("%s: rms %.3f px\n", side.c_str(), *f.rms_px);
  }
}

TEST_F(CalibrateTool, CorruptedImageSetIsAClearError) {
  for (int i = 0; i < 4; ++i) std::ofstream(dir_ / "images" / ("bad" + std::to_string(i) + ".png")) << "not a png";
  cv::imwrite((dir_ / "images" / "blank.png").string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)));
  std::string out;
  EXPECT_EQ(run("--board 9x6 --dir " + (dir_ / "images").string() + " -o " + (dir_ / "x.yaml").string(), &out), 2);
  EXPECT_THAT(out, ::testing::HasSubstr("board not found"));
  EXPECT_THAT(out, ::testing::HasSubstr("calibrate: error:"));
  EXPECT_FALSE(fs::exists(dir_ / "x.yaml"));
  EXPECT_EQ(run("--board 9by6 a.png", &out), 2);
  EXPECT_THAT(out, ::testing::HasSubstr("--board: expected COLSxROWS"));
}

}  // namespace
}  // namespace vgrasp

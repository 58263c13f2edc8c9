#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"

#include <filesystem>
#include <fstream>

#include "../support/temp_dir.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace vgrasp::io {
namespace {

using ::testing::HasSubstr;

class CalibrationYaml : public vgrasp::testing::TempDirTest {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
};

// What OpenCV's calibration sample (samples/cpp/calibration.cpp) writes.
constexpr const char* kOpenCvSample = R"(%YAML:1.0
---
calibration_time: "Sat 12 Dec 2026"
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.0e+02, 0., 3.195e+02, 0., 6.01e+02, 2.395e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.12, 0.08, 5.e-04, -3.e-04, 0. ]
avg_reprojection_error: 0.21
)";

TEST_F(CalibrationYaml, LoadsWhatOpenCvCalibrationToolsWrite) {
  const auto f = load_camera_calibration(write("cam.yaml", kOpenCvSample));
  EXPECT_EQ(f.intrinsics.width, 640);
  EXPECT_EQ(f.intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(f.intrinsics.fx, 600.0);
  EXPECT_DOUBLE_EQ(f.intrinsics.fy, 601.0);
  EXPECT_DOUBLE_EQ(f.intrinsics.cx, 319.5);
  ASSERT_EQ(f.intrinsics.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(f.intrinsics.distortion[0], -0.12);
  ASSERT_TRUE(f.rms_px);
  EXPECT_DOUBLE_EQ(*f.rms_px, 0.21);
}

TEST_F(CalibrationYaml, SaveThenLoadRoundTrips) {
  const auto cam = vision::default_synthetic_camera();
  const auto path = (dir_ / "rt.yaml").string();
  save_camera_calibration(path, cam, 0.3);
  const auto f = load_camera_calibration(path);
  EXPECT_EQ(f.intrinsics.K(), cam.K());
  EXPECT_EQ(f.intrinsics.distortion, cam.distortion);
  EXPECT_EQ(f.intrinsics.frame_id, cam.frame_id);
  EXPECT_DOUBLE_EQ(*f.rms_px, 0.3);
}

TEST_F(CalibrationYaml, MissingFieldIsNamed) {
  std::string text = kOpenCvSample;
  text.replace(text.find("image_height: 480\n"), 18, "");
  try {
    load_camera_calibration(write("nowidth.yaml", text));
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("nowidth.yaml"));
    EXPECT_THAT(e.what(), HasSubstr("image_height: missing"));
  }
}

TEST_F(CalibrationYaml, MalformedFieldsAreNamed) {
  auto replace = [](std::string s, const std::string& from, const std::string& to) {
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  std::string text = replace(kOpenCvSample, "rows: 3\n   cols: 3", "rows: 2\n   cols: 3");
  text = replace(text, ", 0., 0., 1. ]", " ]");
  EXPECT_THAT([&] { load_camera_calibration(write("k23.yaml", text)); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("camera_matrix: expected 3x3, got 2x3")));

  std::string neg = kOpenCvSample;
  neg.replace(neg.find("6.0e+02"), 7, "-6.0e+02");
  EXPECT_THAT([&] { load_camera_calibration(write("neg.yaml", neg)); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("expected fx, fy > 0")));

  EXPECT_THAT([&] { load_camera_calibration(write("junk.yaml", "this: [is: not")); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("junk.yaml")));
  // Found by the calibration fuzzer: a huge declared shape used to be allocated before checking.
  EXPECT_THAT([&] { load_camera_calibration(write("huge.yaml", replace(kOpenCvSample, "cols: 3", "cols: 300000000"))); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("camera_matrix: expected 1..16 rows and cols")));
  // Found by the calibration fuzzer: a top-level sequence used to escape as cv::Exception.
  EXPECT_THAT([&] { load_camera_calibration(write("seq.yaml", "%YAML:1.0\n- 1\n- 2\n")); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("seq.yaml")));
  EXPECT_THAT([&] { load_camera_calibration((dir_ / "absent.yaml").string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("file not found")));
}

// Found by the calibration fuzzer: OpenCV 4.6's YAML parser never returns on this
// 18-byte text, so the loaders check the form OpenCV writes before parsing (without
// the check this test hangs until CTest's timeout). Each rule's message names the line.
TEST_F(CalibrationYaml, TextOpenCvWouldHangOnIsRefusedNamingTheLine) {
  EXPECT_THAT([&] { load_camera_calibration(write("hang.yaml", "%YAML:1.\n s:1\nM%\n-")); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("hang.yaml: line 1: expected the OpenCV FileStorage YAML header '%YAML:1.0'")));
  EXPECT_THAT([&] { load_camera_calibration(write("hang2.yaml", "%YAML:1.0\n s:1\nM%\n-")); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("hang2.yaml: line 3: expected 'key: value' at the start of the line, found 'M%'")));
  EXPECT_THAT([&] { load_camera_calibration(write("tab.yaml", "%YAML:1.0\nimage_width:\t640\n")); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("tab.yaml: line 2: unexpected byte 0x09")));
  EXPECT_THAT([&] { parse_stereo_calibration("%YAML:1.\n s:1\nM%\n-", "files['rig.yaml']"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("files['rig.yaml']: line 1: expected the OpenCV FileStorage YAML header")));
  // What OpenCV's own tools write still loads (comments, document markers, indented blocks).
  std::string edited = kOpenCvSample;
  edited.insert(edited.find("---"), "# edited by hand\n");
  edited += "   # an indented comment\n...\n";
  EXPECT_NO_THROW(load_camera_calibration(write("ok.yaml", edited)));
}

}  // namespace
}  // namespace vgrasp::io

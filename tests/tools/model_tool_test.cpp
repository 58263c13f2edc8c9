// The model tool end to end: `model example` renders a data set, `model run`
// models it and writes scene.json, scene.gltf, overlays and the view; broken
// inputs give the documented exit codes with the rest of the scene written;
// `model calibrate` from chessboard photos and from plate points.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../support/temp_dir.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/experiments/paper_constants.hpp"

namespace vgrasp {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class ModelTool : public testing::TempDirTest {
 protected:
  int run(const std::string& args, std::string* out = nullptr, const std::string& env = "") {
    const fs::path log = dir_ / "log.txt";
    const int rc = std::system((env + " " + VGRASP_MODEL_BIN + " " + args + " > " + log.string() + " 2>&1").c_str());
    if (out) {
      std::ifstream f(log);
      *out = std::string(std::istreambuf_iterator<char>(f), {});
    }
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  nlohmann::json scene(const fs::path& out) {
    std::ifstream f(out / "scene.json");
    return nlohmann::json::parse(f);
  }
};

TEST_F(ModelTool, ExampleThenRunWritesEverything) {
  std::string out;
  ASSERT_EQ(run("example " + (dir_ / "ex").string(), &out), 0) << out;
  ASSERT_EQ(run("run " + (dir_ / "ex" / "scene.yaml").string() + " --out " + (dir_ / "out").string(), &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("3/3 objects modelled"));
  for (const char* f : {"scene.json", "scene.gltf", "view.png", "front_left_overlay.png", "front_right_overlay.png",
                        "turned_left_overlay.png", "turned_right_overlay.png"})
    EXPECT_TRUE(fs::exists(dir_ / "out" / f)) << f;
  const auto j = scene(dir_ / "out");
  EXPECT_EQ(j["objects_ok"], 3);
  for (const auto& c : j["size_checks"]) EXPECT_LT(std::abs(c["error_m"].get<double>()), 0.6e-3) << c.dump();
}

TEST_F(ModelTool, MissingImageStillWritesTheRestAndExitsTwo) {
  std::string out;
  ASSERT_EQ(run("example " + (dir_ / "ex").string(), &out), 0) << out;
  fs::remove(dir_ / "ex" / "turned_right.png");
  EXPECT_EQ(run("run " + (dir_ / "ex" / "scene.yaml").string() + " --out " + (dir_ / "out").string(), &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("turned_right.png: file not found"));
  const auto j = scene(dir_ / "out");
  EXPECT_EQ(j["objects_ok"], 3);  // all measured in the front view
  EXPECT_FALSE(j["views"][1]["ok"].get<bool>());
}

TEST_F(ModelTool, UnusableScriptOrCalibrationExitsOneNamingTheProblem) {
  std::string out;
  ASSERT_EQ(run("example " + (dir_ / "ex").string(), &out), 0) << out;
  std::ofstream(dir_ / "bad.yaml") << "format: vgrasp.operator_script/1\ncalibration: ex/stereo_calibration.yaml\n"
                                      "views: [{name: v, left: a.png, right: b.png}]\nobjects: [{name: x, type: blob}]\n";
  EXPECT_EQ(run("run " + (dir_ / "bad.yaml").string() + " --out " + (dir_ / "out").string(), &out), 1);
  EXPECT_THAT(out, HasSubstr("bad.yaml: objects[0].type: unknown type 'blob'"));
  EXPECT_EQ(run("run " + (dir_ / "ex" / "scene.yaml").string() + " --calibration " + (dir_ / "nope.yaml").string(), &out), 1);
  EXPECT_THAT(out, HasSubstr("nope.yaml: file not found"));
}

TEST_F(ModelTool, InteractiveWithoutADisplaySaysSo) {
  std::string out;
  ASSERT_EQ(run("example " + (dir_ / "ex").string(), &out), 0) << out;
  const std::string ex = (dir_ / "ex").string();
  EXPECT_EQ(run("interactive --left " + ex + "/front_left.png --right " + ex + "/front_right.png --calibration " + ex +
                    "/stereo_calibration.yaml --save " + (dir_ / "s.yaml").string(),
                &out, "env -u DISPLAY -u WAYLAND_DISPLAY"),
            3);
  EXPECT_THAT(out, HasSubstr("no display"));
}

TEST_F(ModelTool, CalibrateFromPlatePointsWritesTheRigFile) {
  {
    std::ofstream csv(dir_ / "plate.csv");
    csv.precision(17);
    csv << "# camera, x, y, z (m), u, v (px)\n";
    for (const Vec3& p : stereo::paper::calibration_plate_points_m())
      for (int i = 0; i < 2; ++i) {
        const Vec2 uv = stereo::project(i ? stereo::paper::H_R_m() : stereo::paper::H_L_m(), p);
        csv << (i ? "R" : "L") << ", " << p.x() << ", " << p.y() << ", " << p.z() << ", " << uv.x() << ", " << uv.y() << "\n";
      }
  }
  std::string out;
  ASSERT_EQ(run("calibrate --points " + (dir_ / "plate.csv").string() + " --h34 -o " + (dir_ / "c.yaml").string(), &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("left: 99 points"));
  const stereo::StereoRig rig = io::load_stereo_calibration((dir_ / "c.yaml").string());
  EXPECT_LT((rig.left.P - stereo::paper::H_L_m()).norm(), 1e-6 * stereo::paper::H_L_m().norm());
  std::ofstream(dir_ / "bad.csv") << "L, 1, 2, 3, 4\n";
  EXPECT_EQ(run("calibrate --points " + (dir_ / "bad.csv").string() + " -o " + (dir_ / "d.yaml").string(), &out), 1);
  EXPECT_THAT(out, HasSubstr("bad.csv:1: expected 'L|R, x, y, z, u, v'"));
}

// A real stereo pair: OpenCV's sample chessboard photos (opencv-doc, which scripts/setup
// installs). The rig is calibrated through the command line with the square as the unit,
// then the shipped operator script models the board in pair 01 as the rectangle of its
// extreme inner corners: 8 × 5 squares, flat, square-cornered. Bounds: at 15 squares
// from a 3.3-square baseline (f ≈ 535 px) 0.1 px of disparity is 0.013 squares of depth,
// and the corners' lines come from JPEG edges good to about 0.3 px: 0.04 squares per
// corner, so sides within 0.1 and 0.08 squares, planarity rms within 0.06 squares,
// right angles within 2°.
TEST_F(ModelTool, CalibratesARealStereoPairAndModelsTheBoardInSquares) {
  const fs::path data = "/usr/share/doc/opencv-doc/examples/data";
  if (!fs::exists(data / "left01.jpg")) GTEST_SKIP() << "OpenCV's sample photos are missing: scripts/setup installs opencv-doc";
  std::vector<std::string> left, right;
  for (const auto& e : fs::directory_iterator(data)) {
    const std::string n = e.path().filename().string();
    if (n.size() == 10 && n.ends_with(".jpg") && n.rfind("left", 0) == 0) left.push_back(e.path().string());
    if (n.size() == 11 && n.ends_with(".jpg") && n.rfind("right", 0) == 0) right.push_back(e.path().string());
  }
  std::sort(left.begin(), left.end());
  std::sort(right.begin(), right.end());
  ASSERT_EQ(left.size(), right.size());
  std::string args = "calibrate --board 9x6 --square 1 -o " + (dir_ / "rig.yaml").string() + " --left";
  for (const auto& f : left) args += " " + f;
  args += " --right";
  for (const auto& f : right) args += " " + f;
  std::string out;
  ASSERT_EQ(run(args, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr(std::to_string(left.size()) + " pairs used"));
  const stereo::StereoRig rig = io::load_stereo_calibration((dir_ / "rig.yaml").string());
  ASSERT_TRUE(rig.left.intrinsics && rig.right.intrinsics);
  for (const auto* c : {&*rig.left.intrinsics, &*rig.right.intrinsics}) {
    EXPECT_NEAR(c->distortion[0], -0.29, 0.03);  // the sample lens's strong barrel distortion
    EXPECT_NEAR(c->fx, 535, 10);
  }

  ASSERT_EQ(run("run " VGRASP_SOURCE_DIR "/examples/stereo/opencv_board.yaml --calibration " + (dir_ / "rig.yaml").string() +
                    " --out " + (dir_ / "out").string(),
                &out),
            0)
      << out;
  const auto j = scene(dir_ / "out");
  ASSERT_EQ(j["objects_ok"], 1) << out;
  const auto& board = j["objects"][0]["primitives"][0];
  EXPECT_EQ(board["kind"], "rectangle");
  EXPECT_NEAR(board["dimensions_m"]["width"].get<double>(), 8.0, 0.1);
  EXPECT_NEAR(board["dimensions_m"]["height"].get<double>(), 5.0, 0.08);
  EXPECT_LT(board["residuals"]["planarity_rms_m"].get<double>(), 0.06);
  EXPECT_LT(board["residuals"]["orthogonality_rad"].get<double>(), 2 * M_PI / 180);
}

}  // namespace
}  // namespace vgrasp

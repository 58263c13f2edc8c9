// The detect tool end to end: rendered photos, a video and a camera recording on disk →
// JSON lines, checked against the renderer's ground truth.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../support/temp_dir.hpp"
#include "vgrasp/inspect/recording.hpp"
#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision/renderer.hpp"
#include "vgrasp/vision/wild_scenes.hpp"

namespace vgrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Truth {
  std::array<Vec2, 4> corners_px;
  bool visible = false;
};

class DetectTool : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_ / "photos");
    io::save_camera_calibration((dir_ / "camera.yaml").string(), cam_, 0.0);
  }

  // Held-out cluttered scenes with a 10 cm marker (the tool takes one marker side).
  void write_photos(std::uint64_t first_seed, int visible, int absent) {
    vision::RenderWorkspace ws;
    int written_visible = 0;
    for (std::uint64_t seed = first_seed; written_visible < visible; ++seed) {
      const auto sc = vision::sample_wild_scene(seed, vision::WildKind::kVisible, cam_);
      if (sc.scene.marker_side_m != 0.10) continue;
      const auto r = vision::render_wild_scene(cam_, sc, ws);
      const std::string name = "visible_" + std::to_string(seed) + ".png";
      cv::imwrite((dir_ / "photos" / name).string(), r.image);
      truth_[name] = {r.truth.corners_px, true};
      clicks_[name] = r.click_px;
      ++written_visible;
    }
    for (int k = 0; k < absent; ++k) {
      const auto sc = vision::sample_wild_scene(first_seed + k, vision::WildKind::kAbsent, cam_);
      const auto r = vision::render_wild_scene(cam_, sc, ws);
      const std::string name = "absent_" + std::to_string(first_seed + k) + ".png";
      cv::imwrite((dir_ / "photos" / name).string(), r.image);
      truth_[name] = {{}, false};
    }
  }

  int run(const std::string& args, std::vector<json>* lines, std::string* err = nullptr) {
    const auto out = dir_ / "out.jsonl", log = dir_ / "err.txt";
    const int rc = std::system((std::string(VGRASP_DETECT_BIN) + " " + args + " > " + out.string() + " 2> " +
                                log.string()).c_str());
    if (lines) {
      lines->clear();
      std::ifstream in(out);
      for (std::string line; std::getline(in, line);) lines->push_back(json::parse(line));
    }
    if (err) {
      std::ifstream in(log);
      *err = std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    }
    return WEXITSTATUS(rc);
  }

  std::string calib() const { return "--calib " + (dir_ / "camera.yaml").string(); }

  static double corner_error(const json& line, const std::array<Vec2, 4>& truth) {
    // Modulo the square's four-fold labelling: the best cyclic shift.
    double best = 1e9;
    for (int shift = 0; shift < 4; ++shift) {
      double e = 0;
      for (int i = 0; i < 4; ++i) {
        const auto& c = line["corners_px"][static_cast<std::size_t>((i + shift) % 4)];
        e += (Vec2(c[0].get<double>(), c[1].get<double>()) - truth[static_cast<std::size_t>(i)]).norm() / 4;
      }
      best = std::min(best, e);
    }
    return best;
  }

  vision::CameraIntrinsics cam_ = vision::default_synthetic_camera();
  std::map<std::string, Truth> truth_;
  std::map<std::string, Vec2> clicks_;
};

TEST_F(DetectTool, OneLinePerPhotoInOrderWithCornersOnTheTruthAndNothingOnEmptyScenes) {
  write_photos(300001, 10, 4);
  std::ofstream(dir_ / "photos" / "broken.png") << "not a png";
  std::vector<json> lines;
  std::string err;
  ASSERT_EQ(run(calib() + " --max-surround-change 0.3 " + (dir_ / "photos").string(), &lines, &err), 0) << err;
  ASSERT_EQ(lines.size(), truth_.size() + 1);  // every file once, the broken one included
  std::vector<std::string> names;
  int found = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const json& l = lines[i];
    EXPECT_EQ(l["index"].get<std::size_t>(), i);
    const std::string name = fs::path(l["input"].get<std::string>()).filename().string();
    names.push_back(name);
    if (name == "broken.png") {
      EXPECT_EQ(l["status"], "UNREADABLE");
      continue;
    }
    const Truth& t = truth_.at(name);
    const std::string status = l["status"];
    ASSERT_THAT(status, ::testing::AnyOf("FOUND", "AMBIGUOUS", "LOST")) << name;
    if (!t.visible) {
      EXPECT_NE(status, "FOUND") << name;
      continue;
    }
    if (status == "LOST") {
      EXPECT_FALSE(l["lost_reason"].get<std::string>().empty());
      continue;
    }
    found += status == "FOUND";
    EXPECT_LT(corner_error(l, t.corners_px), 0.5) << name;
    ASSERT_EQ(l["covariance"].size(), 36u);
    EXPECT_GT(l["covariance"][0].get<double>(), 0);
    EXPECT_EQ(l["X_CO"]["q_wxyz"].size(), 4u);
    EXPECT_THAT(l["corner_refinement"].get<std::string>(), ::testing::AnyOf("edge_lines", "pixel_fit")) << name;
  }
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_GE(found, 4);  // held-out scenes: about 65 % FOUND, 15 % AMBIGUOUS
  EXPECT_THAT(err, ::testing::HasSubstr("detect: 15 frames: FOUND"));
  EXPECT_THAT(err, ::testing::HasSubstr("unreadable 1"));
}

TEST_F(DetectTool, APhotoGivesTheSameAnswerAloneAndAfterOthers) {
  write_photos(300101, 8, 0);
  std::vector<json> all, alone;
  ASSERT_EQ(run(calib() + " --no-summary " + (dir_ / "photos").string(), &all), 0);
  ASSERT_EQ(all.size(), 8u);
  for (const json& l : all) {
    ASSERT_EQ(run(calib() + " --no-summary " + l["input"].get<std::string>(), &alone), 0);
    ASSERT_EQ(alone.size(), 1u);
    json a = l, b = alone[0];
    for (json* j : {&a, &b}) {
      j->erase("index");
      j->erase("time_ms");
    }
    EXPECT_EQ(a, b) << "no state may carry from one photo to the next: " << l["input"];
  }
}

TEST_F(DetectTool, ReplayedClicksPickTheSquareAndABadPickListIsAClearError) {
  write_photos(300201, 8, 0);
  {
    std::ofstream csv(dir_ / "picks.csv");
    csv << "file,u,v\n";
    for (const auto& [name, uv] : clicks_) csv << name << "," << uv.x() << "," << uv.y() << "\n";
  }
  std::vector<json> lines;
  std::string err;
  ASSERT_EQ(run(calib() + " --picks " + (dir_ / "picks.csv").string() + " " + (dir_ / "photos").string(), &lines, &err),
            0)
      << err;
  ASSERT_EQ(lines.size(), 8u);
  for (const json& l : lines) {
    ASSERT_TRUE(l.contains("pick_px")) << l.dump();
    if (l["status"] != "LOST") {
      EXPECT_LT(corner_error(l, truth_.at(fs::path(l["input"].get<std::string>()).filename().string()).corners_px), 0.5);
    }
  }
  std::ofstream(dir_ / "typo.csv") << "visible_9.png,10,10\n";
  EXPECT_EQ(run(calib() + " --picks " + (dir_ / "typo.csv").string() + " " + (dir_ / "photos").string(), nullptr, &err),
            2);
  EXPECT_THAT(err, ::testing::HasSubstr("typo.csv: 'visible_9.png' is not among the inputs"));
  std::ofstream(dir_ / "bad.csv") << "file,u,v\nvisible_1.png,ten,10\n";
  EXPECT_EQ(run(calib() + " --picks " + (dir_ / "bad.csv").string() + " " + (dir_ / "photos").string(), nullptr, &err),
            2);
  EXPECT_THAT(err, ::testing::HasSubstr("bad.csv:2: u and v must be numbers"));
  EXPECT_EQ(run(calib() + " " + (dir_ / "missing").string(), nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("missing: no such file or folder"));
  EXPECT_EQ(run((dir_ / "photos").string(), nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("no calibration: give --calib"));
}

// An approach: the camera moves towards the marker over 40 frames.
std::vector<vision::RenderResult> approach(const vision::CameraIntrinsics& cam, int frames) {
  vision::RenderWorkspace ws;
  vision::RenderOptions ro;
  ro.noise_sigma = 2;
  ro.blur_sigma_px = 0.7;  // a real lens: the unblurred renderer's edges alias
  std::vector<vision::RenderResult> out;
  for (int k = 0; k < frames; ++k) {
    vision::MarkerScene scene;
    scene.X_CO.translation() = Vec3(0.05 - 0.002 * k, 0.02, 1.6 - 0.02 * k);
    // Facing the camera (R_CO = diag(1, -1, -1)), turned 17° about its vertical axis.
    scene.X_CO.linear() = Mat3(Vec3(1, -1, -1).asDiagonal()) * Eigen::AngleAxisd(0.3, Vec3::UnitY()).toRotationMatrix();
    ro.seed = static_cast<std::uint64_t>(k + 1);
    out.push_back(vision::render_marker_scene(cam, scene, ro, ws));
  }
  return out;
}

TEST_F(DetectTool, EveryFrameOfAVideoOnceAndTrackedAfterTheFirst) {
  const auto frames = approach(cam_, 40);
  const auto video = dir_ / "approach.avi";
  {
    cv::VideoWriter w(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30, {cam_.width, cam_.height});
    if (!w.isOpened()) GTEST_SKIP() << "OpenCV cannot write MJPG here";
    for (const auto& f : frames) w.write(f.image);
  }
  std::vector<json> lines;
  std::string err;
  const auto annotated = dir_ / "annotated";
  ASSERT_EQ(run(calib() + " --annotate " + annotated.string() + " " + video.string(), &lines, &err), 0) << err;
  ASSERT_EQ(lines.size(), frames.size()) << err;
  int tracked = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k]["frame"].get<std::size_t>(), k);
    ASSERT_EQ(lines[k]["status"], "FOUND") << k << ": " << lines[k].dump();
    EXPECT_LT(corner_error(lines[k], frames[k].corners_px), 0.3) << k;  // through MJPG compression
    tracked += lines[k]["tracked"].get<bool>();
  }
  EXPECT_GE(tracked, 38);
  EXPECT_TRUE(fs::exists(annotated / "approach_0.jpg"));
  EXPECT_TRUE(fs::exists(annotated / "approach_39.jpg"));
  // --independent: the same frames with no tracking.
  ASSERT_EQ(run(calib() + " --independent " + video.string(), &lines, &err), 0) << err;
  ASSERT_EQ(lines.size(), frames.size());
  for (const json& l : lines) EXPECT_FALSE(l.value("tracked", false));
}

TEST_F(DetectTool, ACameraRecordingBringsItsOwnCalibration) {
  const auto frames = approach(cam_, 12);
  const auto rec = dir_ / "camera.rec";
  {
    inspect::RecordingWriter w(rec.string());
    v1::Envelope info;
    proto::to_proto(cam_, 1, *info.mutable_camera_info());
    w.write_frame(info.SerializeAsString());
    for (std::size_t k = 0; k < frames.size(); ++k) {
      v1::Envelope e;
      auto* f = e.mutable_sim_camera_frame();
      f->set_sequence(k + 1);
      f->set_width_px(static_cast<std::uint32_t>(cam_.width));
      f->set_height_px(static_cast<std::uint32_t>(cam_.height));
      f->set_bgr8(frames[k].image.data, frames[k].image.total() * 3);
      if (k == 5) f->set_bgr8("short");  // damaged frame: reported, not skipped
      w.write_frame(e.SerializeAsString());
    }
  }
  std::vector<json> lines;
  std::string err;
  ASSERT_EQ(run(rec.string(), &lines, &err), 0) << err;  // no --calib: the recording's CameraInfo
  ASSERT_EQ(lines.size(), frames.size());
  for (std::size_t k = 0; k < lines.size(); ++k) {
    if (k == 5) {
      EXPECT_EQ(lines[k]["status"], "UNREADABLE");
      EXPECT_THAT(lines[k]["error"].get<std::string>(), ::testing::HasSubstr("5 bytes for 640x480 BGR"));
      continue;
    }
    ASSERT_EQ(lines[k]["status"], "FOUND") << k;
    EXPECT_LT(corner_error(lines[k], frames[k].corners_px), 0.1) << k;
  }
  // A recording of the vision server's stream has no images: said so, not silently empty.
  {
    inspect::RecordingWriter w((dir_ / "observations.rec").string());
    v1::Envelope e;
    e.mutable_heartbeat()->set_sender_time_ns(1);
    w.write_frame(e.SerializeAsString());
  }
  ASSERT_EQ(run(calib() + " " + (dir_ / "observations.rec").string(), &lines, &err), 0);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["status"], "UNREADABLE");
  EXPECT_THAT(lines[0]["error"].get<std::string>(), ::testing::HasSubstr("inspect record --camera"));
}

}  // namespace
}  // namespace vgrasp

// detect: the vision server's marker processing, offline. Images (files, folders, globs),
// video files or recordings of a camera stream in; one JSON line per input frame out
// (status, LOST reason, corners, pose, covariance, the ambiguity); every frame exactly once,
// in order, nothing dropped. Images are independent by default (no tracking state carries
// from one photo to the next); --track treats them as one sequence.
//   detect --calib camera.yaml photos/ > detections.jsonl
//   detect --calib camera.yaml --picks clicks.csv --annotate out/ photos/*.jpg
//   detect --calib camera.yaml --pick 320,240 approach.avi
//   detect camera_stream.rec        (inspect record --camera; its CameraInfo is the calibration)
#include <glob.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "vgrasp/inspect/recording.hpp"
#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/vision/marker_drawing.hpp"
#include "vgrasp/vision/marker_pipeline.hpp"

using namespace vgrasp;
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // keys in the order written: input, index, status first

namespace {

[[noreturn]] void fail(const std::string& what) { throw std::runtime_error(what); }

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

bool is_image(const fs::path& p) {
  static const std::vector<std::string> exts = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".webp"};
  return std::find(exts.begin(), exts.end(), lower_extension(p)) != exts.end();
}

bool is_video(const fs::path& p) {
  static const std::vector<std::string> exts = {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mjpg", ".mjpeg", ".m4v", ".mpg"};
  return std::find(exts.begin(), exts.end(), lower_extension(p)) != exts.end();
}

// One input: an image file, a video file or a recording (all frames of one stream).
struct Input {
  enum Kind { kImage, kVideo, kRecording } kind;
  std::string path;
};

std::vector<Input> expand_inputs(const std::vector<std::string>& args) {
  std::vector<Input> out;
  auto add_file = [&](const fs::path& p, bool from_folder) {
    if (is_image(p)) out.push_back({Input::kImage, p.string()});
    else if (is_video(p)) out.push_back({Input::kVideo, p.string()});
    else if (!from_folder) out.push_back({Input::kRecording, p.string()});  // checked when read
  };
  for (const std::string& a : args) {
    if (fs::is_directory(a)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(a))
        if (e.is_regular_file() && (is_image(e.path()) || is_video(e.path()))) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      if (files.empty()) fail(a + ": no images or videos in this folder");
      for (const auto& f : files) add_file(f, true);
    } else if (fs::exists(a)) {
      add_file(a, false);
    } else if (a.find_first_of("*?[") != std::string::npos) {
      glob_t g{};
      const int rc = ::glob(a.c_str(), 0, nullptr, &g);
      std::vector<std::string> matches(g.gl_pathv, g.gl_pathv + (rc == 0 ? g.gl_pathc : 0));
      ::globfree(&g);
      if (matches.empty()) fail(a + ": the pattern matches no file");
      std::sort(matches.begin(), matches.end());
      for (const auto& m : matches) add_file(m, false);
    } else {
      fail(a + ": no such file or folder");
    }
  }
  return out;
}

// The operator's clicks replayed: CSV lines "file,u,v" (pixels; '#' comments, an optional
// header). A file matches by the path as given or by its name alone.
std::map<std::string, Vec2> read_picks(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path + ": cannot be opened");
  std::map<std::string, Vec2> picks;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto c2 = line.rfind(','), c1 = c2 == std::string::npos ? c2 : line.rfind(',', c2 - 1);
    if (c1 == std::string::npos) fail(path + ":" + std::to_string(n) + ": expected file,u,v, got '" + line + "'");
    const std::string file = line.substr(0, c1);
    char* end = nullptr;
    const std::string su = line.substr(c1 + 1, c2 - c1 - 1), sv = line.substr(c2 + 1);
    const double u = std::strtod(su.c_str(), &end);
    const bool u_ok = end && *end == '\0' && !su.empty();
    const double v = std::strtod(sv.c_str(), &end);
    const bool v_ok = end && *end == '\0' && !sv.empty();
    if (!u_ok || !v_ok) {
      if (n == 1) continue;  // a header such as "file,u,v"
      fail(path + ":" + std::to_string(n) + ": u and v must be numbers (pixels), got '" + line + "'");
    }
    if (!std::isfinite(u) || !std::isfinite(v) || u < 0 || v < 0)
      fail(path + ":" + std::to_string(n) + ": u and v must be pixels >= 0, got '" + line + "'");
    picks[file] = Vec2(u, v);
  }
  return picks;
}

vision::HsvRange parse_hsv(const std::string& text) {
  try {
    return vision::parse_hsv_range(text);
  } catch (const std::invalid_argument& e) {
    fail(std::string("--hsv: ") + e.what());
  }
}

Vec2 parse_uv(const std::string& text) {
  double u, v;
  char extra;
  if (std::sscanf(text.c_str(), "%lf,%lf%c", &u, &v, &extra) != 2 || !(u >= 0) || !(v >= 0))
    fail("--pick: expected U,V in pixels (>= 0), got '" + text + "'");
  return {u, v};
}

json pose_json(const Pose& X) {
  const Vec3 t = X.translation();
  const Eigen::Quaterniond q(X.linear());
  const Eigen::AngleAxisd aa(X.linear());
  const Vec3 r = aa.axis() * aa.angle();
  return {{"t_m", {t.x(), t.y(), t.z()}},
          {"q_wxyz", {q.w(), q.x(), q.y(), q.z()}},
          {"rotation_vector_rad", {r.x(), r.y(), r.z()}}};
}

const char* status_of(const vision::MarkerDetection& d) {
  if (!d.found) return "LOST";
  return d.pose_ambiguous ? "AMBIGUOUS" : "FOUND";
}

json detection_json(const vision::MarkerDetection& d) {
  json j;
  j["status"] = status_of(d);
  if (!d.found) {
    j["lost_reason"] = d.lost_reason;
    return j;
  }
  json corners = json::array();
  for (const Vec2& c : d.corners_px) corners.push_back({c.x(), c.y()});
  j["corners_px"] = corners;
  j["centre_px"] = {d.centre_px.x(), d.centre_px.y()};
  j["X_CO"] = pose_json(d.X_CO);
  std::vector<double> cov(36);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) cov[static_cast<std::size_t>(6 * r + c)] = d.covariance(r, c);
  j["covariance"] = cov;
  j["reprojection_rms_px"] = d.reprojection_rms_px;
  j["ambiguity_ratio"] = d.ambiguity_ratio;
  if (d.alternative_rms_px > 0 || d.pose_ambiguous) {
    j["alternative"] = pose_json(d.X_CO_alternative);
    j["alternative"]["rms_px"] = d.alternative_rms_px;
    j["alternative"]["angle_deg"] = d.alternative_angle_deg;
  }
  j["candidates"] = d.candidates;
  j["tracked"] = d.tracked;
  j["corner_refinement"] = d.pixel_fit ? "pixel_fit" : "edge_lines";
  return j;
}

// A bar on a terminal only; cleared at the end so the summary starts on a clean line.
class Progress {
 public:
  Progress(std::size_t total, bool enabled) : total_(total), enabled_(enabled && ::isatty(STDERR_FILENO)) {}
  void update(std::size_t done, const std::string& what) {
    if (!enabled_) return;
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * std::min(done, total_) / total_) : 0;
    std::cerr << "\r\033[K[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << done;
    if (total_) std::cerr << "/" << total_;
    std::cerr << " " << what << std::flush;
  }
  void finish() {
    if (enabled_) std::cerr << "\r\033[K" << std::flush;
  }

 private:
  std::size_t total_;
  bool enabled_;
};

struct Summary {
  std::size_t frames = 0, found = 0, ambiguous = 0, lost = 0, unreadable = 0, rejected = 0;
  std::map<std::string, std::size_t> lost_reasons;
  std::vector<double> ms;
};

// A LOST reason without its numbers and details, for counting: "edge 2: only 59% of it has
// a clean contrast step (occluded?)" -> "edge N: only N% of it has a clean contrast step".
std::string reason_kind(const std::string& reason) {
  std::string out;
  int depth = 0;
  for (std::size_t i = 0; i < reason.size(); ++i) {
    const char c = reason[i];
    if (c == '(') ++depth;
    else if (c == ')') depth = std::max(0, depth - 1);
    else if (depth > 0) continue;
    else if (std::isdigit(static_cast<unsigned char>(c))) {
      while (i + 1 < reason.size() && (std::isdigit(static_cast<unsigned char>(reason[i + 1])) || reason[i + 1] == '.'))
        ++i;
      out += 'N';
    } else {
      out += c;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  std::string squeezed;
  for (char c : out)
    if (!(c == ' ' && !squeezed.empty() && squeezed.back() == ' ')) squeezed += c;
  for (std::size_t k; (k = squeezed.find(" :")) != std::string::npos;) squeezed.erase(k, 1);
  return squeezed;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(p, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp detect: marker detection and pose on images, videos or recordings, one JSON line per frame"};
  std::vector<std::string> args;
  std::string calib, output, annotate, picks_csv, hsv, pick, pipeline = "fast";
  bool track = false, independent = false, no_summary = false, no_adapt = false, scale_calibration = false;
  vision::MarkerPipelineOptions po;
  app.add_option("inputs", args, "image files, folders, globs, video files, or recordings with camera frames")
      ->required();
  app.add_option("--calib", calib, "camera calibration, OpenCV FileStorage YAML (a recording's CameraInfo otherwise)");
  app.add_flag("--scale-calibration", scale_calibration,
               "frames of another size with the same aspect ratio: scale the intrinsics (else the frame is REJECTED)");
  app.add_option("-o,--output", output, "write the JSON lines here (default: standard output)");
  app.add_option("--annotate", annotate, "write each frame with its detection drawn into this folder (JPEG)");
  app.add_option("--marker-side", po.marker_side_m, "marker side length, metres")->capture_default_str();
  app.add_option("--hsv", hsv, "target range HMIN,HMAX,SMIN,SMAX,VMIN,VMAX (OpenCV scale; HMIN>HMAX wraps)");
  app.add_option("--pick", pick, "the operator's click U,V on the first frame (colour and which square)");
  app.add_option("--picks", picks_csv, "CSV of file,u,v: the operator's click in each listed image");
  app.add_flag("--track", track, "images: the files are frames of one sequence (tracking carries over)");
  app.add_flag("--independent", independent, "videos and recordings: every frame on its own (no tracking)");
  app.add_option("--max-surround-change", po.detector.max_surround_change,
                 "reject a square whose surround differs along one edge by this fraction of its contrast "
                 "(0.3 for photos of markers with a margin; 0 = off)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--pipeline", pipeline, "fast | thesis (the plain OpenCV §6.1 pipeline)")
      ->check(CLI::IsMember({"fast", "thesis"}))
      ->capture_default_str();
  app.add_flag("--no-adapt", no_adapt, "after a pick, do not follow slow illumination changes");
  app.add_flag("--no-summary", no_summary, "no summary and no progress bar on standard error");
  CLI11_PARSE(app, argc, argv);

  try {
    if (track && independent) fail("--track and --independent contradict each other");
    if (!hsv.empty()) po.initial_range = parse_hsv(hsv);
    po.thesis_pipeline = pipeline == "thesis";
    po.adapt_to_lighting = !no_adapt;
    std::optional<Vec2> first_pick;
    if (!pick.empty()) first_pick = parse_uv(pick);
    const std::map<std::string, Vec2> picks = picks_csv.empty() ? std::map<std::string, Vec2>{} : read_picks(picks_csv);
    const std::vector<Input> inputs = expand_inputs(args);
    std::optional<vision::CameraIntrinsics> camera;
    if (!calib.empty()) {
      camera = io::load_camera_calibration(calib).intrinsics;
    } else {
      for (const Input& in : inputs)
        if (in.kind != Input::kRecording) fail(in.path + ": no calibration: give --calib (only recordings bring one)");
    }
    // Every pick must name an input: a typo would silently lose the operator's click.
    for (const auto& [file, uv] : picks) {
      const bool used = std::any_of(inputs.begin(), inputs.end(), [&](const Input& in) {
        return in.path == file || fs::path(in.path).filename().string() == file;
      });
      if (!used) fail(picks_csv + ": '" + file + "' is not among the inputs");
    }
    std::ofstream file_out;
    if (!output.empty()) {
      file_out.open(output);
      if (!file_out) fail(output + ": cannot be opened for writing");
    }
    std::ostream& out = output.empty() ? std::cout : file_out;
    if (!annotate.empty()) fs::create_directories(annotate);

    vision::MarkerPipeline mp(po);
    Summary sum;
    std::size_t total = 0;
    for (const Input& in : inputs) total += in.kind == Input::kImage ? 1 : 0;
    const bool only_images = total == inputs.size();
    Progress bar(only_images ? total : 0, !no_summary);
    std::size_t index = 0;  // over all frames of all inputs
    bool first_frame = true;

    // One frame through the pipeline; `frame_no` is the frame's index inside its input
    // (nullopt for an image file).
    auto process = [&](const Input& in, std::optional<std::size_t> frame_no, const cv::Mat& bgr, bool frame_independent,
                       const std::string& read_error) {
      json j;
      j["input"] = in.path;
      if (frame_no) j["frame"] = *frame_no;
      j["index"] = index++;
      ++sum.frames;
      const std::string label = fs::path(in.path).filename().string() + (frame_no ? "#" + std::to_string(*frame_no) : "");
      bar.update(index, label);
      if (!read_error.empty()) {
        ++sum.unreadable;
        j["status"] = "UNREADABLE";
        j["error"] = read_error;
        out << j.dump() << "\n";
        return;
      }
      if (!camera) fail(in.path + ": the recording has no CameraInfo before its first camera frame: give --calib");
      if (bgr.cols != camera->width || bgr.rows != camera->height) {
        const bool same_aspect =
            static_cast<long>(bgr.cols) * camera->height == static_cast<long>(bgr.rows) * camera->width;
        if (scale_calibration && same_aspect) {
          camera = camera->scaled_to(bgr.cols, bgr.rows);
          mp.reset_tracking();
        } else {
          ++sum.rejected;
          j["status"] = "REJECTED";
          j["error"] = "frame is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                       " but the calibration is " + std::to_string(camera->width) + "x" +
                       std::to_string(camera->height) + (same_aspect ? " (--scale-calibration scales it)" : "");
          out << j.dump() << "\n";
          return;
        }
      }
      std::optional<Vec2> click;
      if (first_frame && first_pick) click = first_pick;
      if (!frame_no || *frame_no == 0) {
        auto it = picks.find(in.path);
        if (it == picks.end()) it = picks.find(fs::path(in.path).filename().string());
        if (it != picks.end()) click = it->second;
      }
      first_frame = false;
      if (click) {
        j["pick_px"] = {click->x(), click->y()};
        try {
          mp.pick(bgr, click->x(), click->y());
        } catch (const std::invalid_argument& e) {
          j["pick_error"] = e.what();
        }
      }
      const auto t0 = std::chrono::steady_clock::now();
      const vision::MarkerDetection& d = mp.process(bgr, *camera, frame_independent);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      sum.ms.push_back(ms);
      if (!d.found) {
        ++sum.lost;
        ++sum.lost_reasons[reason_kind(d.lost_reason)];
      } else if (d.pose_ambiguous) {
        ++sum.ambiguous;
      } else {
        ++sum.found;
      }
      j.update(detection_json(d));
      j["time_ms"] = ms;
      const auto notes = mp.take_notes();
      if (!notes.empty()) j["notes"] = notes;
      out << j.dump() << "\n";
      if (!annotate.empty()) {
        cv::Mat canvas = bgr.clone();
        vision::draw_detection(canvas, *camera, d, po.marker_side_m);
        std::string name = fs::path(in.path).stem().string();
        if (frame_no) name += "_" + std::to_string(*frame_no);
        const std::string path = (fs::path(annotate) / (name + ".jpg")).string();
        if (!cv::imwrite(path, canvas)) fail("--annotate: cannot write " + path);
      }
    };

    for (const Input& in : inputs) {
      if (in.kind == Input::kImage) {
        cv::Mat bgr = cv::imread(in.path, cv::IMREAD_COLOR);
        process(in, std::nullopt, bgr, !track, bgr.empty() ? "not a readable image" : "");
      } else if (in.kind == Input::kVideo) {
        cv::VideoCapture cap(in.path);
        if (!cap.isOpened()) {
          process(in, std::nullopt, {}, true, "not a readable video");
          continue;
        }
        mp.reset_tracking();  // a new video is a new sequence
        cv::Mat bgr;
        for (std::size_t f = 0; cap.read(bgr) && !bgr.empty(); ++f) process(in, f, bgr, independent, "");
      } else {
        inspect::Recording rec;
        try {
          rec = inspect::read_recording(in.path);
        } catch (const std::exception& e) {
          process(in, std::nullopt, {}, true, e.what());
          continue;
        }
        mp.reset_tracking();
        std::size_t f = 0, camera_frames = 0;
        for (const auto& r : rec.frames) {
          if (r.envelope.has_camera_info() && calib.empty()) {
            const std::string problem = proto::validate(r.envelope.camera_info());
            if (problem.empty()) camera = proto::from_proto(r.envelope.camera_info());
          }
          if (!r.envelope.has_sim_camera_frame()) continue;
          ++camera_frames;
          const auto& sf = r.envelope.sim_camera_frame();
          const std::size_t w = sf.width_px(), h = sf.height_px();
          if (w == 0 || h == 0 || w > 16384 || h > 16384 || sf.bgr8().size() != w * h * 3) {
            process(in, f++, {}, true, "camera frame " + std::to_string(sf.sequence()) + ": " +
                                           std::to_string(sf.bgr8().size()) + " bytes for " + std::to_string(w) + "x" +
                                           std::to_string(h) + " BGR");
            continue;
          }
          const cv::Mat bgr(static_cast<int>(h), static_cast<int>(w), CV_8UC3,
                            const_cast<char*>(sf.bgr8().data()));  // read only
          process(in, f++, bgr, independent, "");
        }
        if (camera_frames == 0)
          process(in, std::nullopt, {}, true,
                  rec.frames.empty() ? "not an image, a video or a recording"
                                     : "a recording without camera frames (record the camera: inspect record --camera)");
        if (rec.damaged) std::cerr << "detect: " << in.path << ": " << rec.damage << "; the frames before it were used\n";
      }
    }
    bar.finish();
    out.flush();
    if (!no_summary) {
      std::cerr << std::fixed << std::setprecision(1) << "detect: " << sum.frames << " frames: FOUND " << sum.found
                << ", AMBIGUOUS " << sum.ambiguous << ", LOST " << sum.lost;
      if (sum.unreadable) std::cerr << ", unreadable " << sum.unreadable;
      if (sum.rejected) std::cerr << ", rejected " << sum.rejected;
      std::cerr << std::setprecision(2) << "; per frame median " << percentile(sum.ms, 0.5) << " ms, p95 "
                << percentile(sum.ms, 0.95) << " ms\n";
      std::vector<std::pair<std::size_t, std::string>> reasons;
      for (const auto& [why, n] : sum.lost_reasons) reasons.emplace_back(n, why);
      std::sort(reasons.rbegin(), reasons.rend());
      for (const auto& [n, why] : reasons) std::cerr << "  LOST " << std::setw(5) << n << "  " << why << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "detect: error: " << e.what() << "\n";
    return 2;
  }
}

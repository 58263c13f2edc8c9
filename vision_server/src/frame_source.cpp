#include "vgrasp/vision_server/frame_source.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "vgrasp/io/log.hpp"
#include "vgrasp/net/session.hpp"
#include "vgrasp/vision/renderer.hpp"
#include "vgrasp/vision_server/sim_source.hpp"
#include "vgrasp/vision_server/synthetic_scene.hpp"

namespace vgrasp::vision_server {

namespace {

// Sleeps until the next tick of a fixed-rate schedule (no drift accumulation).
class Pacer {
 public:
  explicit Pacer(double fps) : period_(fps > 0 ? std::chrono::nanoseconds(static_cast<long long>(1e9 / fps)) : std::chrono::nanoseconds(0)) {}
  void wait() {
    if (period_.count() == 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (next_ == std::chrono::steady_clock::time_point{} || now - next_ > 10 * period_) next_ = now;
    std::this_thread::sleep_until(next_);
    next_ += period_;
  }

 private:
  std::chrono::nanoseconds period_;
  std::chrono::steady_clock::time_point next_{};
};

cv::Mat to_bgr(const cv::Mat& img) {
  if (img.type() == CV_8UC3) return img;
  cv::Mat out;
  if (img.channels() == 1) cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  else if (img.channels() == 4) cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
  else img.convertTo(out, CV_8UC3);
  return out;
}

class SyntheticSource final : public FrameSource {
 public:
  explicit SyntheticSource(const SourceOptions& o) : pacer_(o.fps), seed_(o.seed), fps_(o.fps) {
    options_.noise_sigma = 2.0;
    options_.blur_sigma_px = 0.5;
  }
  std::optional<Frame> next() override {
    pacer_.wait();
    const double t = static_cast<double>(frame_index_) / (fps_ > 0 ? fps_ : 30.0);
    scene_.X_CO = synthetic_trajectory_X_CO(t);
    options_.seed = seed_ * 1000003 + frame_index_++;
    Frame f;
    f.bgr = vision::render_marker_scene(camera_, scene_, options_, workspace_).image;
    f.capture_time_ns = net::wall_time_ns();  // the image exists from now on
    return f;
  }
  std::optional<vision::CameraIntrinsics> own_calibration() const override { return camera_; }
  std::string name() const override { return "synthetic"; }

 private:
  Pacer pacer_;
  std::uint64_t seed_;
  double fps_;
  std::uint64_t frame_index_ = 0;
  vision::CameraIntrinsics camera_ = vision::default_synthetic_camera();
  vision::MarkerScene scene_;
  vision::RenderOptions options_;
  vision::RenderWorkspace workspace_;
};

class VideoSource final : public FrameSource {
 public:
  VideoSource(std::string spec, cv::VideoCapture cap, double fps, bool loop, bool live)
      : spec_(std::move(spec)), cap_(std::move(cap)), pacer_(live ? 0.0 : fps), loop_(loop) {}
  std::optional<Frame> next() override {
    pacer_.wait();
    cv::Mat img;
    if (!cap_.read(img) || img.empty()) {
      if (!loop_ || !cap_.set(cv::CAP_PROP_POS_FRAMES, 0) || !cap_.read(img) || img.empty()) return std::nullopt;
    }
    return Frame{to_bgr(img), net::wall_time_ns()};
  }
  std::string name() const override { return spec_; }

 private:
  std::string spec_;
  cv::VideoCapture cap_;
  Pacer pacer_;
  bool loop_;
};

class ImageSequenceSource final : public FrameSource {
 public:
  ImageSequenceSource(std::string spec, std::vector<cv::String> files, double fps, bool loop, bool sequence)
      : spec_(std::move(spec)), files_(std::move(files)), pacer_(fps), loop_(loop), sequence_(sequence),
        unreadable_(files_.size(), false) {}
  std::optional<Frame> next() override {
    while (true) {
      if (index_ >= files_.size()) {
        if (!loop_) return std::nullopt;
        index_ = 0;
      }
      const std::size_t k = index_++;
      if (unreadable_[k]) continue;  // known bad: skipped on every pass, counted once
      cv::Mat img = cv::imread(files_[k], cv::IMREAD_COLOR);
      if (img.empty()) {
        unreadable_[k] = true;
        ++unreadable_count_;
        log::warn("--source {}: cannot read {} as an image; skipped", spec_, std::string(files_[k]));
        if (unreadable_count_ >= files_.size()) return std::nullopt;
        continue;
      }
      pacer_.wait();
      Frame f{to_bgr(img), net::wall_time_ns()};
      f.independent = !sequence_;
      f.name = files_[k];
      return f;
    }
  }
  std::string name() const override { return spec_; }

 private:
  std::string spec_;
  std::vector<cv::String> files_;
  Pacer pacer_;
  bool loop_;
  bool sequence_;
  std::vector<bool> unreadable_;
  std::size_t unreadable_count_ = 0;
  std::size_t index_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> open_source(const std::string& spec, const SourceOptions& o) {
  if (spec == "synthetic") return std::make_unique<SyntheticSource>(o);
  auto starts = [&](const char* p) { return spec.rfind(p, 0) == 0; };
  if (starts("video:")) {
    const std::string path = spec.substr(6);
    if (!std::filesystem::exists(path)) throw std::runtime_error("--source " + spec + ": file not found");
    cv::VideoCapture cap(path);
    if (!cap.isOpened()) throw std::runtime_error("--source " + spec + ": cannot be opened as a video");
    const double file_fps = cap.get(cv::CAP_PROP_FPS);
    return std::make_unique<VideoSource>(spec, std::move(cap), o.fps > 0 ? (file_fps > 0 ? file_fps : o.fps) : 0.0,
                                         o.loop, false);
  }
  if (starts("images:")) {
    std::vector<cv::String> files;
    try {
      cv::glob(spec.substr(7), files, false);
    } catch (const cv::Exception&) {
      files.clear();
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw std::runtime_error("--source " + spec + ": no file matches the pattern");
    return std::make_unique<ImageSequenceSource>(spec, std::move(files), o.fps, o.loop, o.images_are_sequence);
  }
  if (starts("camera:")) {
    int index = -1;
    try {
      std::size_t used = 0;
      index = std::stoi(spec.substr(7), &used);
      if (used != spec.size() - 7) index = -1;
    } catch (const std::exception&) {
      index = -1;
    }
    if (index < 0) throw std::runtime_error("--source " + spec + ": expected camera:INDEX with INDEX >= 0");
    cv::VideoCapture cap(index);
    if (!cap.isOpened()) throw std::runtime_error("--source " + spec + ": camera " + std::to_string(index) + " cannot be opened");
    return std::make_unique<VideoSource>(spec, std::move(cap), 0.0, false, true);
  }
  if (starts("sim://")) return open_sim_source(spec, o);
  throw std::runtime_error("--source '" + spec +
                           "': expected synthetic, video:PATH, images:GLOB, camera:INDEX or sim://HOST:PORT");
}

}  // namespace vgrasp::vision_server

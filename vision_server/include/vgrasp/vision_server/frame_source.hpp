#pragma once
// Frame sources behind one interface: synthetic, video file, image sequence and
// live camera (cv::VideoCapture). A source yields BGR frames with a capture
// time; it knows its calibration when it brings its own (synthetic, simulator).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "vgrasp/vision/camera_model.hpp"

#include "vgrasp/net/tls.hpp"

namespace vgrasp::vision_server {

struct Frame {
  cv::Mat bgr;                     ///< CV_8UC3
  std::int64_t capture_time_ns = 0;  ///< wall clock, Unix epoch
  double source_time_s = 0.0;      ///< on the source's own clock (simulator seconds), 0 if none
  /// Unrelated to the previous frame (a folder of photos): no tracking state carries over.
  bool independent = false;
  std::string name;                ///< the file it came from, when it came from one
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Blocks until the next frame (paced by the source); nullopt at end of stream.
  virtual std::optional<Frame> next() = 0;
  /// The calibration this source brings with it, if any.
  virtual std::optional<vision::CameraIntrinsics> own_calibration() const { return std::nullopt; }
  virtual std::string name() const = 0;
  /// Makes a blocked next() return nullopt soon (called from another thread at shutdown).
  virtual void interrupt() {}
};

struct SourceOptions {
  double fps = 30.0;       ///< pacing for synthetic / files; 0 = as fast as possible
  bool loop = false;       ///< restart video / image sequence at the end
  /// images:: the files are frames of one sequence (tracking carries over); by default
  /// each image is independent.
  bool images_are_sequence = false;
  std::uint64_t seed = 1;  ///< synthetic noise
  double connect_timeout_s = 10.0;  ///< sim://: wait this long for the simulator's CameraInfo
  /// sim://: the simulator's token and TLS (--source-auth-token-file, --source-tls-*).
  std::string sim_auth_token;
  std::shared_ptr<net::ssl::context> sim_tls;
  std::string sim_tls_server_name;
};

/// Opens "synthetic", "video:PATH", "images:GLOB", "camera:INDEX" or "sim://HOST:PORT"
/// (robot_sim's head camera over TCP, sim_source.hpp).
/// Throws std::runtime_error naming the source when it cannot be opened.
std::unique_ptr<FrameSource> open_source(const std::string& spec, const SourceOptions& options);

}  // namespace vgrasp::vision_server

#pragma once
// The vision server: a frame source, the marker pipeline on its own thread, and
// a protocol server fanning CameraInfo and MarkerObservation out to every
// client. Clients can send SetTarget (pick a pixel or give HSV ranges). Runs on
// the caller's io_context; the pipeline thread only posts into it.

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "vgrasp/io/model_inputs.hpp"
#include "vgrasp/net/server.hpp"
#include "vgrasp/vision_server/image_streamer.hpp"
#include "vgrasp/vision_server/modelling_service.hpp"
#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/naive_pipeline.hpp"
#include "vgrasp/vision/marker_pipeline.hpp"
#include "vgrasp/vision/target_selection.hpp"
#include "vgrasp/vision_server/frame_source.hpp"

namespace vgrasp::vision_server {

namespace asio = net::asio;

struct VisionServerOptions {
  std::string source = "synthetic";
  SourceOptions source_options;
  std::string calibration_path;          ///< OpenCV YAML; required unless the source brings its own
  bool scale_calibration = false;        ///< frames of another size with the same aspect: scale K
  net::ServerOptions server;
  std::string name = "vision_server";
  /// Marker side, initial range, pick and adaptation options, the detector (or
  /// --pipeline thesis): the per-frame processing, as `detect` runs it too.
  vision::MarkerPipelineOptions marker;
  std::optional<std::pair<double, double>> pick_first_frame;  ///< --pick U,V
  std::uint64_t max_frames = 0;          ///< 0 = until the source ends or stop()
  bool show = false;                     ///< --show: operator window (needs a display); click = pick
  std::string annotate_dir;              ///< --annotate DIR: every annotate_every-th frame as JPEG, detection drawn
  std::uint64_t annotate_every = 3;
  std::string stereo_calibration_path;   ///< --stereo-calibration: the rig ModelRequests use by default
  bool modelling = true;                 ///< answer ModelRequest
  io::ImageLimits model_limits;          ///< what one ModelRequest may ask of the decoder
  std::size_t model_queue = 2;           ///< ModelRequests waiting, over all clients
  /// Hold the source until this many clients are connected (--wait-clients): a file
  /// source's first frames are then not processed before anyone listens. 0 = start at once.
  std::size_t wait_for_clients = 0;
  ImageStreamerOptions images;           ///< camera images for clients that send ImageRequest
};

struct VisionServerStats {
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> found{0};
  std::atomic<std::uint64_t> rejected_frames{0};
};

class VisionServer {
 public:
  /// Opens the source and calibration and binds the port; throws std::runtime_error
  /// naming the source, file or address at fault.
  VisionServer(asio::io_context& io, VisionServerOptions options);
  ~VisionServer();

  void start();
  /// Stops the pipeline and closes every client. Call on the io thread.
  void stop();
  /// Calls `done` on the io thread once every client's queued frames are written (the last
  /// observations of a source that ended), or after `timeout`.
  void after_drain(std::function<void()> done, std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));

  std::uint16_t port() const { return server_.port(); }
  const VisionServerStats& stats() const { return stats_; }
  net::Server& server() { return server_; }
  const ImageStreamer& images() const { return *images_; }
  vision::HsvRange current_range() const;
  /// Called on the io thread when the source has no more frames (or max_frames reached).
  std::function<void()> on_source_end;

 private:
  // The pipeline thread's loop and its stages, in order (vision_server.cpp).
  struct PipelineState;
  void pipeline_loop();
  void take_up_target(PipelineState& st, const cv::Mat& bgr);
  std::optional<vision::CameraIntrinsics> camera_for(PipelineState& st, const cv::Mat& bgr);
  void apply_operator_click(PipelineState& st, const cv::Mat& bgr);
  void annotate(PipelineState& st, const Frame& frame, const vision::CameraIntrinsics& camera,
                const vision::MarkerDetection& d);
  void publish(PipelineState& st, const Frame& frame, const vision::CameraIntrinsics& camera,
               const vision::MarkerDetection& d);
  void start_pipeline();
  struct Drain;
  void drain_step(const std::shared_ptr<Drain>& d);
  void on_client_ready(const net::Session::Ptr& s);
  void on_client_message(const net::Session::Ptr& s, const v1::Envelope& e);
  void handle_set_target(const net::Session::Ptr& s, const v1::SetTarget& t);
  v1::Envelope camera_info_envelope() const;

  asio::io_context& io_;
  VisionServerOptions options_;
  std::unique_ptr<FrameSource> source_;
  vision::CameraIntrinsics camera_;
  std::uint64_t camera_revision_ = 1;
  net::Server server_;
  std::thread pipeline_;
  std::atomic<bool> stopping_{false};
  mutable std::mutex mutex_;  // guards range_, latest_frame_, camera_ (pipeline ↔ io thread)
  vision::HsvRange range_;
  std::optional<vision::PickResult> new_pick_;  // handed from a SetTarget pick to the pipeline
  std::optional<Vec2> new_pick_px_;             // and where it was
  std::uint64_t range_revision_ = 0;
  cv::Mat latest_frame_;
  VisionServerStats stats_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
  std::unique_ptr<ModellingService> modelling_;
  std::unique_ptr<ImageStreamer> images_;  ///< its thread joins before the members above go
};

}  // namespace vgrasp::vision_server

#pragma once
// One camera's marker processing, frame after frame: the target colour (an explicit range
// or the operator's click), the click as the choice among candidate squares, tracking state
// (reset for independent images), slow illumination adaptation after a pick, and the
// detector (the fast one, or the thesis's plain pipeline). The vision server and the
// offline `detect` tool run this same object, so a photo gives the same answer in both.
// Pure: no I/O, no logging; what the caller should tell the user comes back as `notes`.

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/marker_detector.hpp"
#include "vgrasp/vision/naive_pipeline.hpp"
#include "vgrasp/vision/target_selection.hpp"

namespace vgrasp::vision {

struct MarkerPipelineOptions {
  double marker_side_m = 0.10;
  HsvRange initial_range = default_red_range();
  PickOptions pick_options;
  bool adapt_to_lighting = true;  ///< after a pick, follow slow illumination changes
  AdaptOptions adapt_options;
  bool thesis_pipeline = false;   ///< the plain OpenCV §6.1 pipeline instead of the fast detector
  MarkerDetectorConfig detector;  ///< hsv, marker side and click are set by the pipeline
};

class MarkerPipeline {
 public:
  explicit MarkerPipeline(const MarkerPipelineOptions& options);

  /// An explicit colour range (no click): adaptation off, tracking kept.
  void set_range(const HsvRange& range);
  /// The operator's click at (u, v) in `bgr`: the colour under it becomes the range and the
  /// next full-frame searches take the square under it. Throws std::invalid_argument (from
  /// hsv_range_from_pick) when the patch is unusable; the range is then unchanged.
  const PickResult& pick(const cv::Mat& bgr, double u, double v, const PickOptions& options);
  const PickResult& pick(const cv::Mat& bgr, double u, double v) { return pick(bgr, u, v, options_.pick_options); }
  /// A pick computed elsewhere (e.g. on another thread from the latest frame).
  void apply_pick(const PickResult& pick, double u, double v);
  /// Forget the track (the camera moved, the calibration changed).
  void reset_tracking() { workspace_.reset_tracking(); }

  /// Processes one frame. `independent`: unrelated to the previous frame (a folder of
  /// photos): nothing carries over, and a click applies to this frame only.
  const MarkerDetection& process(const cv::Mat& bgr, const CameraIntrinsics& camera, bool independent);

  const MarkerDetection& last() const { return detection_; }
  const HsvRange& range() const { return config_.hsv; }
  /// Messages for the user since the last call (e.g. why adaptation gave up), then cleared.
  std::vector<std::string> take_notes();

 private:
  MarkerPipelineOptions options_;
  MarkerDetectorConfig config_;
  NaivePipelineParams naive_;
  MarkerWorkspace workspace_;
  MarkerDetection detection_;
  std::optional<AdaptState> adapt_;
  PickResult last_pick_;
  std::vector<std::string> notes_;
};

}  // namespace vgrasp::vision

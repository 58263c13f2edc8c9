#include "vgrasp/vision/marker_pipeline.hpp"

#include <cmath>
#include <sstream>

namespace vgrasp::vision {

MarkerPipeline::MarkerPipeline(const MarkerPipelineOptions& options) : options_(options), config_(options.detector) {
  config_.marker_side_m = options.marker_side_m;
  config_.hsv = options.initial_range;
  config_.click_px.reset();
  naive_.marker_side_m = options.marker_side_m;
}

void MarkerPipeline::set_range(const HsvRange& range) {
  config_.hsv = range;
  config_.click_px.reset();
  adapt_.reset();
}

const PickResult& MarkerPipeline::pick(const cv::Mat& bgr, double u, double v, const PickOptions& options) {
  last_pick_ = hsv_range_from_pick(bgr, static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)), options);
  apply_pick(last_pick_, u, v);
  return last_pick_;
}

void MarkerPipeline::apply_pick(const PickResult& pick, double u, double v) {
  last_pick_ = pick;
  config_.hsv = pick.range;
  config_.click_px = Vec2(u, v);
  adapt_.reset();
  if (options_.adapt_to_lighting) adapt_ = make_adapt_state(pick);
  workspace_.reset_tracking();
}

const MarkerDetection& MarkerPipeline::process(const cv::Mat& bgr, const CameraIntrinsics& camera, bool independent) {
  if (independent) workspace_.reset_tracking();  // a photo unrelated to the last
  if (options_.thesis_pipeline) {
    naive_.range = config_.hsv;
    detection_ = detect_marker_naive(bgr, camera, naive_);
  } else {
    detect_marker(bgr, camera, config_, workspace_, detection_);
    // A click picks among candidates until the track has its square; a photo's click is
    // for that photo.
    if (detection_.found || independent) config_.click_px.reset();
  }
  if (adapt_ && detection_.found && !adapt_->gave_up) {
    if (adapt_hsv_range(bgr, detection_.corners_px, options_.adapt_options, *adapt_)) {
      config_.hsv = adapt_->range;
    } else {
      std::ostringstream note;
      note << "illumination adaptation gave up: " << adapt_->reason << "; keeping range hue " << config_.hsv.hue_min
           << ".." << config_.hsv.hue_max << " sat " << config_.hsv.sat_min << ".." << config_.hsv.sat_max << " val "
           << config_.hsv.val_min << ".." << config_.hsv.val_max;
      notes_.push_back(note.str());
    }
  }
  return detection_;
}

std::vector<std::string> MarkerPipeline::take_notes() {
  std::vector<std::string> out;
  out.swap(notes_);
  return out;
}

}  // namespace vgrasp::vision

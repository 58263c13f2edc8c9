#pragma once
// The thesis's marker pipeline (§6.1, Fig. 6.1) written plainly with full-frame
// OpenCV calls: BGR→HSV, inRange on hue, saturation (and value), opening and
// dilation with 3×3 elements, largest external contour filled into a mask,
// Harris corners (goodFeaturesToTrack, useHarris) inside the mask, the four
// strongest ordered clockwise from top-left around their centroid, then
// cv::solvePnP (iterative LM). It is the vision server's first pipeline and the
// benchmark baseline for the fast detector; it allocates per call.
//
// Input: a BGR 8-bit image of the calibrated size. Output: MarkerDetection with
// X_CO in metres (marker frame O as in marker_types.hpp). Never throws for
// image content; throws std::invalid_argument for a wrong image type or size.

#include <opencv2/core.hpp>

#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::vision {

struct NaivePipelineParams {
  HsvRange range = default_red_range();
  double marker_side_m = 0.10;
  double harris_k = 0.04;
  double corner_quality = 0.01;   ///< goodFeaturesToTrack qualityLevel
  double min_corner_distance_px = 8;
  double min_area_px = 150;       ///< smaller blobs are "too small"
  int border_margin_px = 2;       ///< blobs touching this margin are "partly outside the image"
};

MarkerDetection detect_marker_naive(const cv::Mat& bgr, const CameraIntrinsics& camera,
                                    const NaivePipelineParams& params);

/// Orders four points clockwise in the image starting at the one closest to the
/// top-left diagonal of their centroid (labels 1..4). Shared by all detectors.
std::array<Vec2, 4> order_corners_clockwise_from_top_left(const std::array<Vec2, 4>& pts);

/// The binary mask (255 = selected) of `hsv` within `range`, handling hue wrap-around (the
/// thesis pipeline's threshold; one BGR pixel at a time: hsv_in_range in marker_detector.hpp).
void hsv_range_mask(const cv::Mat& hsv, const HsvRange& range, cv::Mat& mask);

}  // namespace vgrasp::vision

#pragma once
// The thesis's operator click (§4.1): the HSV range around the colour at one
// pixel. Hue from the circular mean of a small patch (robust to the 0/180 wrap
// of red), saturation and value from the patch median, widened by offsets.

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::vision_server {

struct PickOffsets {
  int patch_radius_px = 4;
  int hue = 10;   ///< OpenCV hue units (2° each)
  int sat = 70;
  int val = 90;
};

/// nullopt with `why` set when (u, v) is outside the image or the patch is grey
/// (no usable hue: saturation below 40).
std::optional<vision::HsvRange> pick_hsv_range(const cv::Mat& bgr, double u, double v, const PickOffsets& offsets,
                                               std::string& why);

}  // namespace vgrasp::vision_server

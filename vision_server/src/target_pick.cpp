#include "vgrasp/vision_server/target_pick.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace vgrasp::vision_server {

std::optional<vision::HsvRange> pick_hsv_range(const cv::Mat& bgr, double u, double v, const PickOffsets& o,
                                               std::string& why) {
  const int cu = static_cast<int>(std::lround(u)), cv_ = static_cast<int>(std::lround(v));
  if (bgr.empty() || cu < 0 || cv_ < 0 || cu >= bgr.cols || cv_ >= bgr.rows) {
    why = "pick pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside the " +
          std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " image";
    return std::nullopt;
  }
  const cv::Rect patch = cv::Rect(cu - o.patch_radius_px, cv_ - o.patch_radius_px, 2 * o.patch_radius_px + 1,
                                  2 * o.patch_radius_px + 1) &
                         cv::Rect(0, 0, bgr.cols, bgr.rows);
  cv::Mat hsv;
  cv::cvtColor(bgr(patch), hsv, cv::COLOR_BGR2HSV);
  std::vector<int> sats, vals;
  double cx = 0, cy = 0;
  for (int r = 0; r < hsv.rows; ++r) {
    for (int c = 0; c < hsv.cols; ++c) {
      const auto p = hsv.at<cv::Vec3b>(r, c);
      const double a = p[0] * (M_PI / 90.0);
      cx += std::cos(a);
      cy += std::sin(a);
      sats.push_back(p[1]);
      vals.push_back(p[2]);
    }
  }
  auto median = [](std::vector<int>& x) {
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    return x[x.size() / 2];
  };
  const int sat = median(sats), val = median(vals);
  if (sat < 40) {
    why = "picked colour has no usable hue (saturation " + std::to_string(sat) +
          " < 40); give an explicit HSV range with a value band instead";
    return std::nullopt;
  }
  double hue_deg = std::atan2(cy, cx) * 180.0 / M_PI;
  if (hue_deg < 0) hue_deg += 360.0;
  const int hue = static_cast<int>(std::lround(hue_deg / 2.0)) % 180;
  vision::HsvRange r;
  r.hue_min = (hue - o.hue + 180) % 180;
  r.hue_max = (hue + o.hue) % 180;
  r.sat_min = std::max(0, sat - o.sat);
  r.sat_max = 255;
  r.val_min = std::max(0, val - o.val);
  r.val_max = 255;
  return r;
}

}  // namespace vgrasp::vision_server

#include "vgrasp/vision/target_selection.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace vgrasp::vision {
namespace {

int circ_dist(int a, int b) {
  const int d = std::abs(a - b) % 180;
  return std::min(d, 180 - d);
}

int percentile(std::vector<int> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::lround(p * (v.size() - 1))));
  return v[i];
}

void check_image(const cv::Mat& bgr, const char* who) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument(std::string(who) + ": expected a non-empty CV_8UC3 image, got type " +
                                std::to_string(bgr.type()) + " size " + std::to_string(bgr.cols) + "x" +
                                std::to_string(bgr.rows));
}

struct Hsv {
  std::vector<int> h, s, v;
};

void to_hsv(const cv::Mat& pixels_bgr, Hsv& out) {
  cv::Mat hsv;
  cv::cvtColor(pixels_bgr, hsv, cv::COLOR_BGR2HSV);
  for (int i = 0; i < hsv.cols; ++i) {
    const cv::Vec3b p = hsv.at<cv::Vec3b>(0, i);
    out.h.push_back(p[0]);
    out.s.push_back(p[1]);
    out.v.push_back(p[2]);
  }
}

}  // namespace

int circular_median_hue(const std::vector<int>& hues, double* spread) {
  if (hues.empty()) return 0;
  int best = hues[0];
  long best_cost = -1;
  for (int c : hues) {
    long cost = 0;
    for (int h : hues) cost += circ_dist(h, c);
    if (best_cost < 0 || cost < best_cost) best_cost = cost, best = c;
  }
  if (spread) *spread = static_cast<double>(best_cost) / hues.size();
  return best;
}

PickResult hsv_range_from_pick(const cv::Mat& bgr, int u, int v, const PickOptions& opt) {
  check_image(bgr, "hsv_range_from_pick");
  if (u < 0 || v < 0 || u >= bgr.cols || v >= bgr.rows)
    throw std::invalid_argument("hsv_range_from_pick: pick (" + std::to_string(u) + ", " + std::to_string(v) +
                                ") is outside the " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " image");
  if (opt.patch_radius_px < 0 || opt.patch_radius_px > 50 || opt.hue_margin < 0 || opt.hue_margin > 89)
    throw std::invalid_argument("hsv_range_from_pick: patch_radius_px must be 0..50 and hue_margin 0..89, got " +
                                std::to_string(opt.patch_radius_px) + ", " + std::to_string(opt.hue_margin));
  const int r = opt.patch_radius_px;
  const cv::Rect roi = cv::Rect(u - r, v - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, bgr.cols, bgr.rows);
  cv::Mat patch = bgr(roi).clone().reshape(3, 1);
  Hsv hsv;
  to_hsv(patch, hsv);
  PickResult p;
  p.hue_median = circular_median_hue(hsv.h, &p.hue_spread);
  p.sat_lo = percentile(hsv.s, opt.percentile_lo);
  p.sat_hi = percentile(hsv.s, opt.percentile_hi);
  p.val_lo = percentile(hsv.v, opt.percentile_lo);
  p.val_hi = percentile(hsv.v, opt.percentile_hi);
  const int sat_med = percentile(hsv.s, 0.5);
  std::vector<int> chroma(static_cast<std::size_t>(patch.cols));
  for (int i = 0; i < patch.cols; ++i) {
    const cv::Vec3b c = patch.at<cv::Vec3b>(0, i);
    chroma[static_cast<std::size_t>(i)] = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]});
  }
  p.hue_used = sat_med >= opt.low_sat_threshold && percentile(chroma, 0.5) >= opt.low_chroma_threshold;
  if (p.hue_used) {
    p.range.hue_min = (p.hue_median - opt.hue_margin + 180) % 180;
    p.range.hue_max = (p.hue_median + opt.hue_margin) % 180;
    if (2 * opt.hue_margin + 1 >= 180) p.range.hue_min = 0, p.range.hue_max = 179;
    p.range.sat_min = std::clamp(p.sat_lo - opt.sat_margin, 0, 255);
    p.range.sat_max = 255;
    p.range.val_min = std::clamp(p.val_lo - opt.val_margin, 0, 255);
    p.range.val_max = 255;
  } else {
    p.range.hue_min = 0;
    p.range.hue_max = 179;
    p.range.sat_min = 0;
    p.range.sat_max = std::clamp(p.sat_hi + opt.sat_margin, 0, 255);
    p.range.val_min = std::clamp(p.val_lo - opt.val_margin, 0, 255);
    p.range.val_max = std::clamp(p.val_hi + opt.val_margin, 0, 255);
  }
  return p;
}

AdaptState make_adapt_state(const PickResult& pick) {
  AdaptState s;
  s.range = pick.range;
  s.hue_anchor = pick.hue_median;
  s.hue_used = pick.hue_used;
  s.sat_lo = pick.sat_lo;
  s.val_lo = pick.val_lo;
  s.sat_hi = pick.sat_hi;
  s.val_hi = pick.val_hi;
  return s;
}

bool adapt_hsv_range(const cv::Mat& bgr, const std::array<Vec2, 4>& c, const AdaptOptions& opt, AdaptState& st) {
  check_image(bgr, "adapt_hsv_range");
  if (st.gave_up) return false;
  // 8×8 samples on the square's interior (bilinear in the corners, 20 %..80 %).
  cv::Mat px(1, 64, CV_8UC3);
  int n = 0;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      const double a = 0.2 + 0.6 * i / 7.0, b = 0.2 + 0.6 * j / 7.0;
      const Vec2 top = c[0] + a * (c[1] - c[0]), bot = c[3] + a * (c[2] - c[3]);
      const Vec2 p = top + b * (bot - top);
      const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
      if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
      px.at<cv::Vec3b>(0, n++) = bgr.at<cv::Vec3b>(y, x);
    }
  if (n < 16) return true;  // too little of the square visible: keep the range, try again later
  Hsv hsv;
  to_hsv(px.colRange(0, n), hsv);
  char buf[160];
  if (st.hue_used) {
    const int h = circular_median_hue(hsv.h);
    const int drift = circ_dist(h, st.hue_anchor);
    if (drift > opt.max_hue_drift) {
      std::snprintf(buf, sizeof buf, "hue drifted by %d (now %d, anchored at %d): not the picked colour any more", drift,
                    h, st.hue_anchor);
      st.gave_up = true;
      st.reason = buf;
      return false;
    }
  }
  const int s10 = percentile(hsv.s, 0.1), v10 = percentile(hsv.v, 0.1);
  const int s90 = percentile(hsv.s, 0.9), v90 = percentile(hsv.v, 0.9);
  if (!st.hue_used) {
    // A value window (black, grey, white): follow both ends and the saturation bound. A dark
    // target is what this range is for, so darkness is no reason to give up.
    st.sat_hi = (1 - opt.rate) * st.sat_hi + opt.rate * s90;
    st.val_lo = (1 - opt.rate) * st.val_lo + opt.rate * v10;
    st.val_hi = (1 - opt.rate) * st.val_hi + opt.rate * v90;
    st.range.sat_max = std::clamp(static_cast<int>(std::lround(st.sat_hi)) + opt.sat_margin, 0, 255);
    st.range.val_min = std::clamp(static_cast<int>(std::lround(st.val_lo)) - opt.val_margin, 0, 255);
    st.range.val_max = std::clamp(static_cast<int>(std::lround(st.val_hi)) + opt.val_margin, 0, 255);
    ++st.updates;
    return true;
  }
  std::vector<int> chroma(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const cv::Vec3b c = px.at<cv::Vec3b>(0, i);
    chroma[static_cast<std::size_t>(i)] = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]});
  }
  const int c10 = percentile(chroma, 0.1);
  if (c10 < opt.min_chroma) {
    std::snprintf(buf, sizeof buf, "target too dark for its colour (chroma p10 %d < %d, value p10 %d)", c10,
                  opt.min_chroma, v10);
    st.gave_up = true;
    st.reason = buf;
    return false;
  }
  if (st.hue_used && s10 < opt.min_sat) {
    std::snprintf(buf, sizeof buf, "target colour washed out (saturation p10 %d < %d)", s10, opt.min_sat);
    st.gave_up = true;
    st.reason = buf;
    return false;
  }
  st.sat_lo = (1 - opt.rate) * st.sat_lo + opt.rate * s10;
  st.val_lo = (1 - opt.rate) * st.val_lo + opt.rate * v10;
  if (st.hue_used) st.range.sat_min = std::clamp(static_cast<int>(std::lround(st.sat_lo)) - opt.sat_margin, 0, 255);
  // Value margin: absolute, but never below half the tracked level (keeps dark clutter out).
  const int vl = static_cast<int>(std::lround(st.val_lo));
  st.range.val_min = std::clamp(std::max(vl - opt.val_margin, vl / 2), 0, 255);
  ++st.updates;
  return true;
}

}  // namespace vgrasp::vision

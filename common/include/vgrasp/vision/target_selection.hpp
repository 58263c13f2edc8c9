#pragma once
// Target selection from an operator click (thesis §6.1: "one-time user input") and slow
// illumination adaptation (beyond the thesis, which assumed constant lighting).
//
// hsv_range_from_pick: HSV statistics of a (2r+1)² patch around pixel (u, v) (OpenCV's
// 8-bit HSV scale): the circular median of hue (robust to the 0/179 wrap of red), and
// low/high percentiles of saturation and value; the range is median ± hue_margin (wrapping),
// [p_lo(S) − sat_margin, 255] and [p_lo(V) − val_margin, 255]. A weakly saturated patch
// (median S < low_sat_threshold: white, grey, black markers) selects by value instead: full
// hue range, S ≤ p_hi(S) + sat_margin, V within [p_lo − margin, p_hi + margin].
// adapt_hsv_range: from the tracked square's interior, follows the saturation and value
// lower bounds with an exponential moving average (S: p10 − margin; V: p10 − margin but at
// least p10 / 2; hue stays anchored to the pick) and
// gives up, with a reason, when the hue drifts, or the target becomes too dark / washed out.
// Pure functions; throw std::invalid_argument for a click outside the image or a bad image.

#include <array>
#include <string>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::vision {

struct PickOptions {
  int patch_radius_px = 3;
  int hue_margin = 8;            ///< hue units (2°)
  int sat_margin = 50;
  int val_margin = 60;
  double low_sat_threshold = 45; ///< median saturation below: hue is meaningless, select by value
  /// Median chroma (max − min of B, G, R, 0..255) below: the same. On a dark patch sensor
  /// noise alone gives a high saturation (S = chroma / value) and a random hue.
  double low_chroma_threshold = 20;
  double percentile_lo = 0.1, percentile_hi = 0.9;
};

struct PickResult {
  HsvRange range;
  int hue_median = 0;            ///< 0..179
  double hue_spread = 0;         ///< mean circular distance to the median, hue units
  int sat_lo = 0, sat_hi = 0, val_lo = 0, val_hi = 0;  ///< percentiles of the patch
  bool hue_used = true;          ///< false for a weakly saturated patch
};

PickResult hsv_range_from_pick(const cv::Mat& bgr, int u, int v, const PickOptions& opt = {});

struct AdaptOptions {
  double rate = 0.15;            ///< EMA weight of the new frame
  int sat_margin = 50, val_margin = 60;
  /// Coloured target: chroma (max − min of B, G, R; p10 over the square) below this, its hue
  /// is mostly noise: give up ("too dark for its colour"). Chroma, not value: a dark blue
  /// at value 40 still has a clear hue, a red at value 40 under noise may not.
  int min_chroma = 15;
  int min_sat = 50;              ///< saturation (p10) below this: give up ("washed out")
  int max_hue_drift = 10;        ///< hue units from the anchor
};

struct AdaptState {
  HsvRange range;                ///< the range to use now
  int hue_anchor = 0;
  bool hue_used = true;
  double sat_lo = 0, val_lo = 0;  ///< smoothed p10 of the tracked region
  double sat_hi = 0, val_hi = 0;  ///< smoothed p90 (a grey, black or white target's upper bounds)
  bool gave_up = false;
  std::string reason;            ///< why it gave up (empty otherwise)
  int updates = 0;
};

AdaptState make_adapt_state(const PickResult& pick);

/// Updates `state` from the interior of the tracked square (corners in pixels, any order
/// around the square). Returns true while adapting; false once it has given up (the range
/// is then left as it was). A coloured target (hue used) adapts sat_min and val_min and
/// gives up when too dark or washed out; a weakly saturated one (black, grey, white: the
/// range is a value window) adapts val_min, val_max and sat_max, whatever its brightness.
bool adapt_hsv_range(const cv::Mat& bgr, const std::array<Vec2, 4>& corners_px, const AdaptOptions& opt,
                     AdaptState& state);

/// Circular median of hues (0..179, period 180); `spread` = mean circular distance.
int circular_median_hue(const std::vector<int>& hues, double* spread = nullptr);

}  // namespace vgrasp::vision

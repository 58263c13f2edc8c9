#pragma once
// Is an object of assumed size really that size? A pose from one view of a square of
// assumed side s is exact only if the square is that big: a square of side s / k yields the
// same image with everything scaled by k about the camera centre, so its position estimate
// is p = c + k (p_true - c). For a static object seen from camera positions c_i, the
// estimates then move with the camera:
//     p_i = (1 - k) c_i + k p_true,
// still for k = 1 (the right size) and receding as the camera approaches for k > 1 (a
// smaller square taken for the marker). fit_static_scale() fits a = 1 - k and b = k p_true
// to the pairs (c_i, p_i) by least squares (closed form: a = sum dc.dp / sum |dc|^2 over the
// deviations from the means), and says how well the camera's own motion constrains it.
// Pure math, no I/O.
#include <vector>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp {

struct StaticScaleFit {
  int samples = 0;
  double spread_m = 0.0;        ///< rms distance of the camera positions from their mean
  double scale = 1.0;           ///< k: the object is 1 / k of its assumed size
  double scale_sigma = 0.0;     ///< 1-sigma of k from the fit's residuals (0 with fewer than 3 samples)
  Vec3 p_true = Vec3::Zero();   ///< b / k: where the object really is
  double residual_rms_m = 0.0;  ///< of p_i - (a c_i + b)
};

/// c_W: camera centres, p_W: the object's estimated positions, in one world frame (same
/// length). With fewer than 2 samples or no camera motion: scale 1, spread 0.
StaticScaleFit fit_static_scale(const std::vector<Vec3>& c_W, const std::vector<Vec3>& p_W);

/// Where an object that fit_static_scale() described appears, estimated at its assumed size,
/// from camera centre c_W: c + k (p_true - c).
inline Vec3 apparent_position(const StaticScaleFit& fit, const Vec3& c_W) { return c_W + fit.scale * (fit.p_true - c_W); }

}  // namespace vgrasp

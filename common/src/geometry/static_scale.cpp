// Scale of a static object from the camera's motion (see static_scale.hpp).
#include "vgrasp/geometry/static_scale.hpp"

#include <cmath>
#include <stdexcept>

namespace vgrasp {

StaticScaleFit fit_static_scale(const std::vector<Vec3>& c_W, const std::vector<Vec3>& p_W) {
  if (c_W.size() != p_W.size()) throw std::invalid_argument("fit_static_scale: as many camera centres as positions needed");
  StaticScaleFit f;
  f.samples = static_cast<int>(c_W.size());
  if (f.samples < 2) {
    if (f.samples == 1) f.p_true = p_W[0];
    return f;
  }
  const double n = static_cast<double>(f.samples);
  Vec3 c_mean = Vec3::Zero(), p_mean = Vec3::Zero();
  for (int i = 0; i < f.samples; ++i) {
    c_mean += c_W[static_cast<std::size_t>(i)];
    p_mean += p_W[static_cast<std::size_t>(i)];
  }
  c_mean /= n;
  p_mean /= n;
  double scc = 0, scp = 0;
  for (std::size_t i = 0; i < c_W.size(); ++i) {
    const Vec3 dc = c_W[i] - c_mean, dp = p_W[i] - p_mean;
    scc += dc.squaredNorm();
    scp += dc.dot(dp);
  }
  f.spread_m = std::sqrt(scc / n);
  if (!(scc > 1e-12)) {
    f.p_true = p_mean;
    return f;
  }
  const double a = scp / scc;
  const Vec3 b = p_mean - a * c_mean;
  f.scale = 1.0 - a;
  f.p_true = std::abs(f.scale) > 1e-9 ? Vec3(b / f.scale) : p_mean;
  double r2 = 0;
  for (std::size_t i = 0; i < c_W.size(); ++i) r2 += (p_W[i] - a * c_W[i] - b).squaredNorm();
  f.residual_rms_m = std::sqrt(r2 / n);
  // Least squares with 3 n equations and 4 unknowns: var(a) = sigma^2 / scc.
  if (f.samples >= 3) f.scale_sigma = std::sqrt(r2 / (3.0 * n - 4.0)) / std::sqrt(scc);
  return f;
}

}  // namespace vgrasp

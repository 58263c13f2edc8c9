#include "vgrasp/vision/marker_types.hpp"

#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace vgrasp::vision {

std::string HsvRange::validate() const {
  std::ostringstream err;
  auto check = [&](const char* name, int v, int hi) {
    if (v < 0 || v > hi) err << name << ": expected 0.." << hi << ", got " << v << "; ";
  };
  check("hue_min", hue_min, 179);
  check("hue_max", hue_max, 179);
  check("sat_min", sat_min, 255);
  check("sat_max", sat_max, 255);
  check("val_min", val_min, 255);
  check("val_max", val_max, 255);
  if (sat_min > sat_max) err << "sat_min > sat_max (" << sat_min << " > " << sat_max << "); ";
  if (val_min > val_max) err << "val_min > val_max (" << val_min << " > " << val_max << "); ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

HsvRange default_red_range() { return HsvRange{170, 10, 120, 255, 60, 255}; }

HsvRange parse_hsv_range(const std::string& text) {
  HsvRange r;
  char extra;
  if (std::sscanf(text.c_str(), "%d,%d,%d,%d,%d,%d%c", &r.hue_min, &r.hue_max, &r.sat_min, &r.sat_max, &r.val_min,
                  &r.val_max, &extra) != 6)
    throw std::invalid_argument("expected HMIN,HMAX,SMIN,SMAX,VMIN,VMAX (six integers), got '" + text + "'");
  if (const std::string problem = r.validate(); !problem.empty())
    throw std::invalid_argument(problem + " (in '" + text + "')");
  return r;
}

std::array<Vec3, 4> marker_corners_O(double side_m) {
  const double h = side_m / 2;
  return {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
}

}  // namespace vgrasp::vision

#include "vgrasp/vision/marker_types.hpp"

#include <sstream>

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

std::array<Vec3, 4> marker_corners_O(double side_m) {
  const double h = side_m / 2;
  return {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
}

}  // namespace vgrasp::vision

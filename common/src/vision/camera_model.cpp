#include "vgrasp/vision/camera_model.hpp"

#include <cmath>
#include <sstream>

namespace vgrasp::vision {

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, skew, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

cv::Matx33d CameraIntrinsics::K_cv() const { return {fx, skew, cx, 0, fy, cy, 0, 0, 1}; }

cv::Mat CameraIntrinsics::distortion_cv() const {
  if (distortion.empty()) return cv::Mat::zeros(1, 4, CV_64F);
  cv::Mat d(1, static_cast<int>(distortion.size()), CV_64F);
  for (size_t i = 0; i < distortion.size(); ++i) d.at<double>(0, static_cast<int>(i)) = distortion[i];
  return d;
}

std::string CameraIntrinsics::validate() const {
  std::ostringstream err;
  if (width <= 0 || height <= 0 || width > 20000 || height > 20000)
    err << "image_width/image_height: expected 1..20000 pixels, got " << width << "x" << height << "; ";
  for (auto [name, v] : {std::pair{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}, {"skew", skew}})
    if (!std::isfinite(v)) err << "camera_matrix." << name << ": not finite; ";
  if (!(fx > 0) || !(fy > 0)) err << "camera_matrix: expected fx, fy > 0, got " << fx << ", " << fy << "; ";
  if (!distortion.empty() && distortion.size() != 4 && distortion.size() != 5 && distortion.size() != 8)
    err << "distortion_coefficients: expected 4, 5 or 8 values, got " << distortion.size() << "; ";
  for (size_t i = 0; i < distortion.size(); ++i)
    if (!std::isfinite(distortion[i])) err << "distortion_coefficients[" << i << "]: not finite; ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

CameraIntrinsics CameraIntrinsics::scaled_to(int new_width, int new_height) const {
  CameraIntrinsics c = *this;
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  // Pixel centres at integer coordinates: u' + 0.5 = sx (u + 0.5).
  c.fx *= sx;
  c.skew *= sx;
  c.cx = sx * (cx + 0.5) - 0.5;
  c.fy *= sy;
  c.cy = sy * (cy + 0.5) - 0.5;
  c.width = new_width;
  c.height = new_height;
  return c;
}

CameraIntrinsics default_synthetic_camera() {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = 600.0;
  c.fy = 600.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.distortion = {-0.12, 0.08, 0.0005, -0.0003, 0.0};
  c.frame_id = "synthetic_camera";
  return c;
}

}  // namespace vgrasp::vision

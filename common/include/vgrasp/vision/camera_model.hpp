#pragma once
// A calibrated pinhole camera with Brown distortion (thesis Eqs. 4.6–4.20).
// Pixel convention: OpenCV's — the centre of pixel (i, j) is at u = i, v = j.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vgrasp::vision {

struct CameraIntrinsics {
  int width = 0;   ///< image width, pixels
  int height = 0;  ///< image height, pixels
  double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;  ///< pixels
  /// Brown model in OpenCV's order: k1, k2, p1, p2[, k3[, k4, k5, k6]]; empty = none.
  std::vector<double> distortion;
  std::string frame_id = "camera";

  Eigen::Matrix3d K() const;
  cv::Matx33d K_cv() const;
  cv::Mat distortion_cv() const;  ///< 1×N CV_64F (N = 4, 5 or 8); 1×4 zeros when empty

  /// Empty string when usable; otherwise what is wrong, naming the field.
  std::string validate() const;

  /// The same camera at another resolution (intrinsics scaled, distortion kept).
  CameraIntrinsics scaled_to(int new_width, int new_height) const;
};

/// A plausible 640×480 webcam-like calibration, used by the synthetic source and tests.
CameraIntrinsics default_synthetic_camera();

}  // namespace vgrasp::vision

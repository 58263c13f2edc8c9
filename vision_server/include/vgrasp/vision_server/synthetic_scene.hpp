#pragma once
// The built-in synthetic scene: a white box face with a red square marker moving
// slowly in front of the default synthetic camera, drawn by projecting finely
// subdivided polygon edges through the camera's distortion (anti-aliased fill,
// Gaussian noise). A stand-in until the full ground-truth renderer is wired in.

#include <cstdint>
#include <random>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::vision_server {

struct SyntheticScene {
  double marker_side_m = 0.10;
  double face_side_m = 0.20;
  double noise_sigma = 2.0;  ///< grey levels
};

/// The marker pose at time t (seconds): a slow Lissajous drift around 1 m ahead.
Pose synthetic_trajectory_X_CO(double t_s);

/// Renders the scene with the marker at X_CO into `out` (camera size, BGR).
void render_synthetic(const SyntheticScene& scene, const vision::CameraIntrinsics& camera, const Pose& X_CO,
                      std::mt19937& rng, cv::Mat& out);

}  // namespace vgrasp::vision_server

#pragma once
// The built-in synthetic scene: the ground-truth renderer's white box with a red
// square on a table (vision/renderer.hpp), moving slowly in front of the default
// synthetic camera.

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::vision_server {

/// The marker pose at time t (seconds): a slow Lissajous drift around 1 m ahead,
/// the marked face towards the camera with gentle tilts.
Pose synthetic_trajectory_X_CO(double t_s);

}  // namespace vgrasp::vision_server

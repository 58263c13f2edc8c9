#pragma once
// Draws a marker detection on a BGR image (Fig. 6.1): outline, labelled corners, the
// object frame (axes of length side_m), the status and translation, or the LOST reason.
// For an AMBIGUOUS pose the other solution's axes are drawn too, thinner.

#include <opencv2/core.hpp>

#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::vision {

void draw_detection(cv::Mat& canvas, const CameraIntrinsics& cam, const MarkerDetection& d, double side_m);

}  // namespace vgrasp::vision

#include "vgrasp/vision/marker_drawing.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace vgrasp::vision {

namespace {
void draw_axes(cv::Mat& canvas, const CameraIntrinsics& cam, const Pose& X_CO, double side_m, int thickness) {
  const Eigen::AngleAxisd aa(X_CO.linear());
  const Vec3 r = aa.axis() * aa.angle();
  const Vec3 t = X_CO.translation();
  cv::drawFrameAxes(canvas, cv::Mat(cam.K_cv()), cam.distortion_cv(), cv::Vec3d(r.x(), r.y(), r.z()),
                    cv::Vec3d(t.x(), t.y(), t.z()), static_cast<float>(side_m), thickness);
}
}  // namespace

void draw_detection(cv::Mat& canvas, const CameraIntrinsics& cam, const MarkerDetection& d, double side_m) {
  if (!d.found) {
    cv::putText(canvas, "LOST: " + d.lost_reason, {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 255}, 1, cv::LINE_AA);
    return;
  }
  std::vector<cv::Point> outline;
  for (const auto& c : d.corners_px)
    outline.emplace_back(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
  cv::polylines(canvas, outline, true, {0, 255, 255}, 1, cv::LINE_AA);
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d p(d.corners_px[i].x(), d.corners_px[i].y());
    cv::circle(canvas, p, 4, {0, 255, 255}, 1, cv::LINE_AA);
    cv::putText(canvas, std::to_string(i + 1), p + cv::Point2d(5, -5), cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 255, 255}, 1,
                cv::LINE_AA);
  }
  if (d.pose_ambiguous) draw_axes(canvas, cam, d.X_CO_alternative, side_m, 1);
  draw_axes(canvas, cam, d.X_CO, side_m, 3);
  const Vec3 t = d.X_CO.translation();
  char text[160];
  std::snprintf(text, sizeof text, "%s  X_CO t = [%.3f, %.3f, %.3f] m", d.pose_ambiguous ? "AMBIGUOUS" : "FOUND",
                t.x(), t.y(), t.z());
  cv::putText(canvas, text, {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              d.pose_ambiguous ? cv::Scalar(0, 200, 255) : cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
}

}  // namespace vgrasp::vision

#include "vgrasp/vision/naive_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/vision/marker_detector.hpp"

namespace vgrasp::vision {

namespace {

class StageClock {
 public:
  explicit StageClock(StageTimes& out) : out_(out), t_(std::chrono::steady_clock::now()) {}
  void mark(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    out_.emplace_back(stage, static_cast<std::uint32_t>(
                                 std::chrono::duration_cast<std::chrono::microseconds>(now - t_).count()));
    t_ = now;
  }

 private:
  StageTimes& out_;
  std::chrono::steady_clock::time_point t_;
};

MarkerDetection lost(MarkerDetection d, std::string reason) {
  d.found = false;
  d.lost_reason = std::move(reason);
  return d;
}

}  // namespace

void hsv_range_mask(const cv::Mat& hsv, const HsvRange& r, cv::Mat& mask) {
  if (!r.wraps()) {
    cv::inRange(hsv, cv::Scalar(r.hue_min, r.sat_min, r.val_min), cv::Scalar(r.hue_max, r.sat_max, r.val_max), mask);
    return;
  }
  cv::Mat upper;
  cv::inRange(hsv, cv::Scalar(r.hue_min, r.sat_min, r.val_min), cv::Scalar(179, r.sat_max, r.val_max), upper);
  cv::inRange(hsv, cv::Scalar(0, r.sat_min, r.val_min), cv::Scalar(r.hue_max, r.sat_max, r.val_max), mask);
  cv::bitwise_or(mask, upper, mask);
}

std::array<Vec2, 4> order_corners_clockwise_from_top_left(const std::array<Vec2, 4>& pts) {
  const Vec2 c = (pts[0] + pts[1] + pts[2] + pts[3]) / 4.0;
  std::array<int, 4> idx{0, 1, 2, 3};
  std::array<double, 4> ang{};
  for (int i = 0; i < 4; ++i) ang[i] = std::atan2(pts[i].y() - c.y(), pts[i].x() - c.x());
  // Image v points down, so increasing atan2 angle is clockwise on screen.
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return ang[a] < ang[b]; });
  std::array<Vec2, 4> clockwise;
  for (int k = 0; k < 4; ++k) clockwise[k] = pts[idx[k]];
  // Start where the fast detector's labels start: the corner nearest the top-left diagonal.
  const int start = first_label_index(clockwise);
  std::array<Vec2, 4> out;
  for (int k = 0; k < 4; ++k) out[k] = clockwise[(start + k) % 4];
  return out;
}

MarkerDetection detect_marker_naive(const cv::Mat& bgr, const CameraIntrinsics& camera,
                                    const NaivePipelineParams& p) {
  if (bgr.type() != CV_8UC3)
    throw std::invalid_argument("detect_marker_naive: expected an 8-bit BGR image (CV_8UC3), got type " +
                                std::to_string(bgr.type()));
  if (bgr.cols != camera.width || bgr.rows != camera.height)
    throw std::invalid_argument("detect_marker_naive: image is " + std::to_string(bgr.cols) + "x" +
                                std::to_string(bgr.rows) + ", calibration is " + std::to_string(camera.width) +
                                "x" + std::to_string(camera.height));
  MarkerDetection d;
  StageClock clock(d.stage_times);

  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  hsv_range_mask(hsv, p.range, mask);
  clock.mark("threshold");

  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {3, 3});
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
  cv::dilate(mask, mask, kernel);
  clock.mark("morphology");

  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  if (contours.empty()) return lost(d, "no pixel in the target colour range");
  std::size_t best = 0;
  double best_area = -1;
  for (std::size_t i = 0; i < contours.size(); ++i) {
    const double a = cv::contourArea(contours[i]);
    if (a > best_area) {
      best_area = a;
      best = i;
    }
  }
  if (best_area < p.min_area_px)
    return lost(d, "largest blob too small (" + std::to_string(static_cast<int>(best_area)) + " px²)");
  const cv::Rect box = cv::boundingRect(contours[best]);
  if (box.x <= p.border_margin_px || box.y <= p.border_margin_px ||
      box.x + box.width >= bgr.cols - p.border_margin_px || box.y + box.height >= bgr.rows - p.border_margin_px)
    return lost(d, "marker partly outside the image");
  cv::Mat blob = cv::Mat::zeros(mask.size(), CV_8U);
  cv::drawContours(blob, contours, static_cast<int>(best), cv::Scalar(255), cv::FILLED);
  clock.mark("contour");

  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  // Corners sit on the blob's boundary: widen the mask so Harris sees both sides.
  cv::dilate(blob, blob, kernel, {-1, -1}, 2);
  std::vector<cv::Point2f> harris;
  cv::goodFeaturesToTrack(gray, harris, 4, p.corner_quality, p.min_corner_distance_px, blob, 3, true, p.harris_k);
  clock.mark("corners");
  if (harris.size() < 4) return lost(d, "fewer than 4 corners found (" + std::to_string(harris.size()) + ")");

  std::array<Vec2, 4> raw;
  for (int i = 0; i < 4; ++i) raw[i] = Vec2(harris[i].x, harris[i].y);
  d.corners_px = order_corners_clockwise_from_top_left(raw);
  std::vector<cv::Point2d> image_pts;
  for (const auto& c : d.corners_px) image_pts.emplace_back(c.x(), c.y());
  if (!cv::isContourConvex(std::vector<cv::Point2f>(image_pts.begin(), image_pts.end())))
    return lost(d, "corners do not form a convex quadrilateral");

  std::vector<cv::Point3d> object_pts;
  for (const auto& P : marker_corners_O(p.marker_side_m)) object_pts.emplace_back(P.x(), P.y(), P.z());
  cv::Vec3d rvec, tvec;
  const cv::Mat K(camera.K_cv()), D = camera.distortion_cv();
  if (!cv::solvePnP(object_pts, image_pts, K, D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE))
    return lost(d, "solvePnP failed");
  std::vector<cv::Point2d> reproj;
  cv::Mat J;
  cv::projectPoints(object_pts, rvec, tvec, K, D, reproj, J);
  double sq = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d e = reproj[i] - image_pts[i];
    sq += e.dot(e);
  }
  d.reprojection_rms_px = std::sqrt(sq / 4);
  // Covariance of [t; rvec] from the Gauss–Newton normal matrix, sigma from residuals
  // with a 0.1 px floor (8 residuals, 6 parameters: sigma² = SSE / 2).
  Eigen::Matrix<double, 8, 6> Jt;
  for (int r = 0; r < 8; ++r) {
    for (int c = 0; c < 3; ++c) {
      Jt(r, c) = J.at<double>(r, 3 + c);  // dp/dt
      Jt(r, 3 + c) = J.at<double>(r, c);  // dp/drot
    }
  }
  const double sigma2 = std::max(sq / 2.0, 0.01);
  const Mat6 N = Jt.transpose() * Jt;
  const Mat6 cov_t_rvec = sigma2 * N.ldlt().solve(Mat6::Identity());
  // The published covariance is over [t; δω] (R ← exp(δω)·R, as the fast detector's): the
  // Rodrigues vector's perturbation maps through the left Jacobian, δω = J_l(rvec)·δrvec.
  Mat6 T = Mat6::Identity();
  T.bottomRightCorner<3, 3>() = rotation_left_jacobian(Vec3(rvec[0], rvec[1], rvec[2]));
  d.covariance = T * cov_t_rvec * T.transpose();
  d.covariance = 0.5 * (d.covariance + d.covariance.transpose()).eval();
  d.X_CO = pose_from_rvec_tvec(Vec3(rvec[0], rvec[1], rvec[2]), Vec3(tvec[0], tvec[1], tvec[2]));
  // Centre: intersection of the diagonals 1–3 and 2–4.
  const Eigen::Vector3d l1 = Eigen::Vector3d(d.corners_px[0].x(), d.corners_px[0].y(), 1)
                                 .cross(Eigen::Vector3d(d.corners_px[2].x(), d.corners_px[2].y(), 1));
  const Eigen::Vector3d l2 = Eigen::Vector3d(d.corners_px[1].x(), d.corners_px[1].y(), 1)
                                 .cross(Eigen::Vector3d(d.corners_px[3].x(), d.corners_px[3].y(), 1));
  const Eigen::Vector3d x = l1.cross(l2);
  d.centre_px = std::abs(x.z()) > 1e-12 ? Vec2(x.x() / x.z(), x.y() / x.z())
                                        : (d.corners_px[0] + d.corners_px[2]) / 2.0;
  clock.mark("pose");
  if (tvec[2] <= 0) return lost(d, "pose behind the camera");
  d.found = true;
  return d;
}

}  // namespace vgrasp::vision

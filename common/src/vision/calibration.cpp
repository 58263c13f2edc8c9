#include "vgrasp/vision/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace vgrasp::vision {

std::string CalibrationOptions::validate() const {
  std::ostringstream err;
  if (inner_cols < 2 || inner_rows < 2) err << "inner_cols/inner_rows: expected >= 2, got " << inner_cols << "x" << inner_rows << "; ";
  if (!(square_m > 0)) err << "square_m: expected > 0, got " << square_m << "; ";
  if (min_window < 1 || max_window < min_window) err << "min_window/max_window: expected 1 <= min <= max, got " << min_window << ", " << max_window << "; ";
  if (!(window_factor > 0)) err << "window_factor: expected > 0, got " << window_factor << "; ";
  if (!(outlier_factor > 1)) err << "outlier_factor: expected > 1, got " << outlier_factor << "; ";
  if (min_images < 1) err << "min_images: expected >= 1, got " << min_images << "; ";
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

namespace {
// Reprojection residuals (projected − detected) of one view; returns their RMS.
double per_view_residuals(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img, const cv::Mat& K,
                          const cv::Mat& dist, const cv::Mat& rvec, const cv::Mat& tvec,
                          std::vector<cv::Point2f>& residuals) {
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, dist, proj);
  residuals.resize(img.size());
  double s = 0;
  for (size_t i = 0; i < img.size(); ++i) {
    residuals[i] = proj[i] - img[i];
    s += residuals[i].x * residuals[i].x + residuals[i].y * residuals[i].y;
  }
  return std::sqrt(s / img.size());
}
}  // namespace

CalibrationResult calibrate_chessboard(const std::vector<cv::Mat>& images, const CalibrationOptions& opt) {
  const std::string err = opt.validate();
  if (!err.empty()) throw std::invalid_argument("calibrate_chessboard: invalid options: " + err);
  CalibrationResult res;
  res.images.resize(images.size());
  const cv::Size pattern(opt.inner_cols, opt.inner_rows);
  cv::Size image_size(0, 0);
  std::vector<cv::Point3f> board;
  for (int j = 0; j < opt.inner_rows; ++j)
    for (int i = 0; i < opt.inner_cols; ++i)
      board.emplace_back(static_cast<float>(i * opt.square_m), static_cast<float>(j * opt.square_m), 0.f);
  // The calibration's image size is the most common one among usable images, so a
  // stray image of another size (even the first) cannot veto the whole set.
  {
    std::vector<std::pair<cv::Size, int>> counts;
    for (const cv::Mat& im : images) {
      if (im.empty() || (im.type() != CV_8UC3 && im.type() != CV_8UC1)) continue;
      auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& c) { return c.first == im.size(); });
      if (it == counts.end()) counts.emplace_back(im.size(), 1);
      else ++it->second;
    }
    int best = 0;
    for (const auto& [size, n] : counts)
      if (n > best) {
        best = n;
        image_size = size;
      }
  }
  for (size_t n = 0; n < images.size(); ++n) {
    CalibrationImageInfo& info = res.images[n];
    const cv::Mat& im = images[n];
    if (im.empty()) {
      info.skip_reason = "empty image";
      continue;
    }
    if (im.type() != CV_8UC3 && im.type() != CV_8UC1) {
      info.skip_reason = "unsupported image type " + std::to_string(im.type()) + " (expected 8-bit grey or BGR)";
      continue;
    }
    if (im.size() != image_size) {
      info.skip_reason = "size " + std::to_string(im.cols) + "x" + std::to_string(im.rows) + " differs from most images' " +
                         std::to_string(image_size.width) + "x" + std::to_string(image_size.height);
      continue;
    }
    cv::Mat grey;
    if (im.channels() == 3)
      cv::cvtColor(im, grey, cv::COLOR_BGR2GRAY);
    else
      grey = im;
    std::vector<cv::Point2f> corners;
    const bool found = cv::findChessboardCorners(grey, pattern, corners,
                                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!found) {
      info.skip_reason = "board not found";
      continue;
    }
    info.found = true;
    // Sub-pixel window from the smallest distance between neighbouring corners.
    double dmin = 1e30;
    for (int j = 0; j < opt.inner_rows; ++j)
      for (int i = 0; i < opt.inner_cols; ++i) {
        const cv::Point2f p = corners[static_cast<size_t>(j * opt.inner_cols + i)];
        if (i + 1 < opt.inner_cols) dmin = std::min(dmin, static_cast<double>(cv::norm(p - corners[static_cast<size_t>(j * opt.inner_cols + i + 1)])));
        if (j + 1 < opt.inner_rows) dmin = std::min(dmin, static_cast<double>(cv::norm(p - corners[static_cast<size_t>((j + 1) * opt.inner_cols + i)])));
      }
    info.min_corner_distance_px = dmin;
    info.subpix_half_window = std::clamp(static_cast<int>(std::lround(opt.window_factor * dmin)), opt.min_window, opt.max_window);
    cv::cornerSubPix(grey, corners, cv::Size(info.subpix_half_window, info.subpix_half_window), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
    info.corners = corners;
  }
  auto solve = [&](CalibrationResult& r) -> bool {
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    std::vector<size_t> idx;
    for (size_t n = 0; n < r.images.size(); ++n)
      if (r.images[n].found && !(opt.drop_outliers && r.images[n].outlier)) {
        obj.push_back(board);
        img.push_back(r.images[n].corners);
        idx.push_back(n);
      }
    if (static_cast<int>(idx.size()) < opt.min_images) {
      std::ostringstream e;
      e << "only " << idx.size() << " usable chessboard image(s), need " << opt.min_images << ":";
      for (size_t n = 0; n < r.images.size(); ++n)
        if (!r.images[n].skip_reason.empty()) e << " [" << n << "] " << r.images[n].skip_reason << ";";
      r.error = e.str();
      return false;
    }
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
    std::vector<cv::Mat> rvecs, tvecs;
    int flags = 0;
    if (!opt.use_k3) flags |= cv::CALIB_FIX_K3;
    r.rms_px = cv::calibrateCamera(obj, img, image_size, K, dist, rvecs, tvecs, flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
    for (auto& info : r.images) info.used = false;
    for (size_t k = 0; k < idx.size(); ++k) {
      CalibrationImageInfo& info = r.images[idx[k]];
      info.used = true;
      info.rms_px = per_view_residuals(board, info.corners, K, dist, rvecs[k], tvecs[k], info.residuals_px);
    }
    r.images_used = static_cast<int>(idx.size());
    CameraIntrinsics& c = r.camera;
    c.width = image_size.width;
    c.height = image_size.height;
    c.fx = K.at<double>(0, 0);
    c.fy = K.at<double>(1, 1);
    c.cx = K.at<double>(0, 2);
    c.cy = K.at<double>(1, 2);
    c.skew = K.at<double>(0, 1);
    c.distortion.assign(5, 0.0);
    for (int i = 0; i < 5; ++i) c.distortion[static_cast<size_t>(i)] = dist.at<double>(0, i);
    if (!opt.use_k3) c.distortion.resize(4);
    r.ok = true;
    return true;
  };
  if (!solve(res)) return res;
  // Outliers: RMS far above the median of the used images.
  std::vector<double> rms;
  for (const auto& info : res.images)
    if (info.used) rms.push_back(info.rms_px);
  std::nth_element(rms.begin(), rms.begin() + static_cast<long>(rms.size() / 2), rms.end());
  const double med = rms[rms.size() / 2];
  const double limit = std::max(opt.outlier_factor * med, med + opt.outlier_min_px);
  bool any = false;
  for (auto& info : res.images)
    if (info.used && info.rms_px > limit) info.outlier = any = true;
  if (any && opt.drop_outliers) {
    CalibrationResult again = res;
    if (solve(again)) {
      again.recalibrated = true;
      for (size_t n = 0; n < again.images.size(); ++n)
        if (again.images[n].outlier) {
          again.images[n].skip_reason = "outlier (RMS " + std::to_string(res.images[n].rms_px) + " px > " + std::to_string(limit) + " px)";
          again.images[n].rms_px = res.images[n].rms_px;
          again.images[n].residuals_px = res.images[n].residuals_px;
        }
      return again;
    }
  }
  return res;
}

}  // namespace vgrasp::vision

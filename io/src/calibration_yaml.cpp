#include "vgrasp/io/calibration_yaml.hpp"

#include <stdexcept>

#include <opencv2/core/persistence.hpp>

#include "filestorage_util.hpp"

namespace vgrasp::io {

namespace {

using detail::fail;
using detail::read_int;
using detail::read_mat;

CameraCalibrationFile read_fields(const cv::FileStorage& fs, const std::string& path);

}  // namespace

CameraCalibrationFile load_camera_calibration(const std::string& path) {
  cv::FileStorage fs;
  detail::open_read(fs, path, path, false);
  try {
    return read_fields(fs, path);
  } catch (const cv::Exception& e) {
    fail(path, "not valid OpenCV FileStorage YAML (" + e.msg + ")");
  }
}

namespace {

CameraCalibrationFile read_fields(const cv::FileStorage& fs, const std::string& path) {
  CameraCalibrationFile out;
  auto& c = out.intrinsics;
  c.width = read_int(fs, path, "image_width");
  c.height = read_int(fs, path, "image_height");
  const cv::Mat K = read_mat(fs, path, "camera_matrix");
  if (K.rows != 3 || K.cols != 3)
    fail(path, "camera_matrix: expected 3x3, got " + std::to_string(K.rows) + "x" + std::to_string(K.cols));
  if (K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 || K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1)
    fail(path, "camera_matrix: expected the form [fx s cx; 0 fy cy; 0 0 1]");
  c.fx = K.at<double>(0, 0);
  c.skew = K.at<double>(0, 1);
  c.cx = K.at<double>(0, 2);
  c.fy = K.at<double>(1, 1);
  c.cy = K.at<double>(1, 2);
  const cv::Mat D = read_mat(fs, path, "distortion_coefficients");
  if (D.rows != 1 && D.cols != 1)
    fail(path, "distortion_coefficients: expected a 1xN or Nx1 matrix, got " + std::to_string(D.rows) + "x" +
                   std::to_string(D.cols));
  c.distortion.assign(D.begin<double>(), D.end<double>());
  const cv::FileNode rms = fs["rms"].empty() ? fs["avg_reprojection_error"] : fs["rms"];
  if (!rms.empty()) {
    if (!rms.isReal() && !rms.isInt()) fail(path, "rms: expected a number");
    out.rms_px = static_cast<double>(rms);
  }
  const cv::FileNode frame = fs["frame_id"];
  if (!frame.empty() && frame.isString()) c.frame_id = static_cast<std::string>(frame);
  const std::string problem = c.validate();
  if (!problem.empty()) fail(path, problem);
  return out;
}

}  // namespace

void save_camera_calibration(const std::string& path, const vision::CameraIntrinsics& intrinsics,
                             std::optional<double> rms_px) {
  const std::string problem = intrinsics.validate();
  if (!problem.empty()) throw std::runtime_error(path + ": refusing to write an invalid calibration: " + problem);
  cv::FileStorage fs;
  detail::open_write(fs, path);
  fs << "image_width" << intrinsics.width;
  fs << "image_height" << intrinsics.height;
  fs << "camera_matrix" << cv::Mat(intrinsics.K_cv());
  fs << "distortion_coefficients" << intrinsics.distortion_cv();
  if (rms_px) fs << "rms" << *rms_px;
  fs << "frame_id" << intrinsics.frame_id;
  fs.release();
}

}  // namespace vgrasp::io

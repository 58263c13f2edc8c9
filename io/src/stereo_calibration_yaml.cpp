#include "vgrasp/io/stereo_calibration_yaml.hpp"

#include <stdexcept>

#include <opencv2/core/eigen.hpp>
#include <opencv2/core/persistence.hpp>

#include "filestorage_util.hpp"

namespace vgrasp::io {
namespace {

using detail::fail;
using stereo::Mat34;

constexpr const char* kFormat = "vgrasp.stereo_calibration/1";

Mat34 read_P(const cv::FileStorage& fs, const std::string& name, const char* key) {
  const cv::Mat m = detail::read_mat(fs, name, key);
  if (m.rows != 3 || m.cols != 4)
    fail(name, std::string(key) + ": expected 3x4, got " + std::to_string(m.rows) + "x" + std::to_string(m.cols));
  Mat34 P;
  cv::cv2eigen(m, P);
  if (!P.allFinite()) fail(name, std::string(key) + ": expected finite numbers");
  return P;
}

std::optional<vision::CameraIntrinsics> read_intrinsics(const cv::FileStorage& fs, const std::string& name,
                                                        const char* suffix, int w, int h) {
  const std::string kk = std::string("camera_matrix_") + suffix, dk = std::string("distortion_coefficients_") + suffix;
  if (fs[kk].empty() && fs[dk].empty()) return std::nullopt;
  const cv::Mat K = detail::read_mat(fs, name, kk.c_str());
  if (K.rows != 3 || K.cols != 3) fail(name, kk + ": expected 3x3");
  if (K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 || K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1)
    fail(name, kk + ": expected the form [fx s cx; 0 fy cy; 0 0 1]");
  const cv::Mat D = detail::read_mat(fs, name, dk.c_str());
  if (D.rows != 1 && D.cols != 1) fail(name, dk + ": expected a 1xN or Nx1 matrix");
  vision::CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = K.at<double>(0, 0);
  c.skew = K.at<double>(0, 1);
  c.cx = K.at<double>(0, 2);
  c.fy = K.at<double>(1, 1);
  c.cy = K.at<double>(1, 2);
  c.distortion.assign(D.begin<double>(), D.end<double>());
  c.frame_id = std::string("camera_") + suffix;
  return c;
}

stereo::StereoRig read_rig(const cv::FileStorage& fs, const std::string& name) {
  const cv::FileNode f = fs["format"];
  if (f.empty() || !f.isString()) fail(name, std::string("format: missing (expected \"") + kFormat + "\")");
  if (static_cast<std::string>(f) != kFormat)
    fail(name, "format: expected \"" + std::string(kFormat) + "\", found \"" + static_cast<std::string>(f) + "\"");
  stereo::StereoRig rig;
  rig.width = detail::read_int(fs, name, "image_width");
  rig.height = detail::read_int(fs, name, "image_height");
  if (rig.width <= 0 || rig.height <= 0 || rig.width > 100000 || rig.height > 100000)
    fail(name, "image_width/image_height: expected 1..100000");
  if (const cv::FileNode w = fs["world_frame"]; !w.empty()) {
    if (!w.isString()) fail(name, "world_frame: expected a string");
    rig.world_frame = static_cast<std::string>(w);
  }
  rig.left.P = read_P(fs, name, "P_L");
  rig.right.P = read_P(fs, name, "P_R");
  rig.left.intrinsics = read_intrinsics(fs, name, "L", rig.width, rig.height);
  rig.right.intrinsics = read_intrinsics(fs, name, "R", rig.width, rig.height);
  rig.rms_px = detail::read_real_or(fs, name, "rms", -1);
  if (std::string e = stereo::validate(rig); !e.empty()) {
    // Name the file's fields, not the struct's.
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"left.P:", "P_L:"}, {"right.P:", "P_R:"},
                                   {"left.intrinsics:", "camera_matrix_L/distortion_coefficients_L:"},
                                   {"right.intrinsics:", "camera_matrix_R/distortion_coefficients_R:"}})
      if (e.rfind(from, 0) == 0) e = to + e.substr(from.size());
    fail(name, e);
  }
  return rig;
}

}  // namespace

stereo::StereoRig load_stereo_calibration(const std::string& path) {
  cv::FileStorage fs;
  detail::open_read(fs, path, path, false);
  try {
    return read_rig(fs, path);
  } catch (const cv::Exception& e) {
    fail(path, "not valid OpenCV FileStorage YAML (" + e.msg + ")");
  }
}

stereo::StereoRig parse_stereo_calibration(const std::string& text, const std::string& name) {
  if (text.empty()) fail(name, "empty calibration");
  cv::FileStorage fs;
  detail::open_read(fs, text, name, true);
  try {
    return read_rig(fs, name);
  } catch (const cv::Exception& e) {
    fail(name, "not valid OpenCV FileStorage YAML (" + e.msg + ")");
  }
}

void save_stereo_calibration(const std::string& path, const stereo::StereoRig& rig,
                             const std::optional<std::pair<Mat3, Vec3>>& R_T) {
  if (const std::string e = stereo::validate(rig); !e.empty())
    throw std::runtime_error(path + ": refusing to write an invalid calibration: " + e);
  cv::FileStorage fs;
  detail::open_write(fs, path);
  auto mat = [](const auto& m) {
    cv::Mat c;
    cv::eigen2cv(Eigen::MatrixXd(m), c);
    return c;
  };
  fs << "format" << kFormat;
  fs << "image_width" << rig.width << "image_height" << rig.height;
  fs << "world_frame" << rig.world_frame;
  fs << "P_L" << mat(rig.left.P) << "P_R" << mat(rig.right.P);
  if (rig.rms_px >= 0) fs << "rms" << rig.rms_px;
  const char* sfx[2] = {"L", "R"};
  for (int i = 0; i < 2; ++i)
    if (const auto& in = rig.camera(i).intrinsics) {
      fs << (std::string("camera_matrix_") + sfx[i]) << cv::Mat(in->K_cv());
      fs << (std::string("distortion_coefficients_") + sfx[i]) << in->distortion_cv();
    }
  if (R_T) fs << "R" << mat(R_T->first) << "T" << mat(R_T->second);
  fs.release();
}

}  // namespace vgrasp::io

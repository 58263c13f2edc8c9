#include "vgrasp/stereo/stereo_calibration.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace vgrasp::stereo {

StereoChessboardResult calibrate_stereo_chessboard(const std::vector<cv::Mat>& left,
                                                   const std::vector<cv::Mat>& right,
                                                   const vision::CalibrationOptions& opt) {
  StereoChessboardResult r;
  if (left.size() != right.size()) {
    r.error = std::to_string(left.size()) + " left images but " + std::to_string(right.size()) + " right images";
    return r;
  }
  r.left = vision::calibrate_chessboard(left, opt);
  r.right = vision::calibrate_chessboard(right, opt);
  if (!r.left.ok) {
    r.error = "left camera: " + r.left.error;
    return r;
  }
  if (!r.right.ok) {
    r.error = "right camera: " + r.right.error;
    return r;
  }
  std::vector<cv::Point3f> board;
  for (int j = 0; j < opt.inner_rows; ++j)
    for (int i = 0; i < opt.inner_cols; ++i)
      board.emplace_back(static_cast<float>(i * opt.square_m), static_cast<float>(j * opt.square_m), 0.f);
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pl, pr;
  for (size_t k = 0; k < left.size(); ++k) {
    if (!r.left.images[k].used || !r.right.images[k].used) continue;
    obj.push_back(board);
    pl.push_back(r.left.images[k].corners);
    pr.push_back(r.right.images[k].corners);
  }
  r.pairs_used = static_cast<int>(obj.size());
  if (r.pairs_used < opt.min_images) {
    r.error = "only " + std::to_string(r.pairs_used) + " pairs with the board found in both images (need " +
              std::to_string(opt.min_images) + ")";
    return r;
  }
  cv::Mat KL(r.left.camera.K_cv()), KR(r.right.camera.K_cv());
  cv::Mat DL = r.left.camera.distortion_cv(), DR = r.right.camera.distortion_cv();
  cv::Mat R, T, E, F;
  const cv::Size size(r.left.camera.width, r.left.camera.height);
  r.rms_px = cv::stereoCalibrate(obj, pl, pr, KL, DL, KR, DR, size, R, T, E, F, cv::CALIB_FIX_INTRINSIC,
                                 cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
  cv::cv2eigen(R, r.R_RL);
  Eigen::Vector3d t;
  cv::cv2eigen(T, t);
  r.t_RL_m = t;
  r.rig = rig_from_opencv(r.left.camera, r.right.camera, r.R_RL, r.t_RL_m, r.rms_px);
  if (const std::string e = validate(r.rig); !e.empty()) {
    r.error = "the calibrated rig is unusable: " + e;
    return r;
  }
  r.ok = true;
  return r;
}

LinearStereoResult calibrate_stereo_linear(const std::vector<Vec3>& pwl, const std::vector<Vec2>& uvl,
                                           const std::vector<Vec3>& pwr, const std::vector<Vec2>& uvr, int width,
                                           int height, LinearMethod method) {
  LinearStereoResult out;
  out.rig.width = width;
  out.rig.height = height;
  out.rig.world_frame = "calibration_points";
  const std::vector<Vec3>* pw[2] = {&pwl, &pwr};
  const std::vector<Vec2>* uv[2] = {&uvl, &uvr};
  double ss = 0;
  size_t n = 0;
  for (int i = 0; i < 2; ++i) {
    const Mat34 P = method == LinearMethod::kH34 ? calibrate_h34(*pw[i], *uv[i]) : calibrate_dlt(*pw[i], *uv[i]);
    (i == 0 ? out.rig.left : out.rig.right).P = P;
    out.report[i] = reprojection_error(P, *pw[i], *uv[i]);
    out.decomposition[i] = decompose(P);
    ss += out.report[i].rms_px * out.report[i].rms_px * pw[i]->size();
    n += pw[i]->size();
  }
  out.rig.rms_px = std::sqrt(ss / static_cast<double>(n));
  return out;
}

}  // namespace vgrasp::stereo

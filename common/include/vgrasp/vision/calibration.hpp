#pragma once
// Camera calibration core (thesis §4.6, Eqs. 4.21–4.31: Zhang's method), pure and in memory.
// Per image: findChessboardCorners, then cornerSubPix with a window chosen from the detected
// square size (half-size = clamp(round(0.3 · smallest neighbouring-corner distance),
// min_window, max_window) — a window reaching towards the neighbouring corners drags the
// corner onto their edges. Measured on OpenCV's real 9×6 set (opencv-doc's left01…14,
// chosen there; right01…14 held out): factor 0.4 → RMS 0.211 / 0.314 px, 0.3 → 0.179 /
// 0.186 px, a fixed half-size 5 (OpenCV's sample) → 0.196 / 0.208 px), then one calibrateCamera over all good images with the Brown
// model k1, k2, p1, p2 (k3 optional). Per-image RMS; an image whose RMS exceeds
// max(outlier_factor · median, median + outlier_min_px) is an outlier, optionally dropped
// before recalibrating. Board frame: inner corner (i, j) at (i·square, j·square, 0).
// Unusable images (empty, wrong type, a size other than the most common one, board not
// found) are skipped with a reason;
// fewer than min_images usable → ok = false with `error` (an expected outcome, no throw).
// Throws std::invalid_argument only for invalid options (values printed).

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::vision {

struct CalibrationOptions {
  int inner_cols = 9, inner_rows = 6;  ///< inner corners per row / column
  double square_m = 0.025;
  bool use_k3 = false;
  int min_window = 2, max_window = 11;  ///< cornerSubPix half-size clamp, pixels
  double window_factor = 0.3;
  double outlier_factor = 3.0;
  double outlier_min_px = 0.2;
  bool drop_outliers = false;
  int min_images = 3;
  std::string validate() const;
};

struct CalibrationImageInfo {
  bool used = false;             ///< contributed to the final calibration
  bool found = false;            ///< board found
  bool outlier = false;
  std::string skip_reason;       ///< why not used (empty when used)
  int subpix_half_window = 0;    ///< the cornerSubPix half-size chosen, pixels
  double min_corner_distance_px = 0;
  double rms_px = 0;             ///< reprojection RMS of this image in the final solve (or the first, if dropped)
  std::vector<cv::Point2f> corners;
  std::vector<cv::Point2f> residuals_px;  ///< per corner: reprojected − detected, pixels (same solve as rms_px)
};

struct CalibrationResult {
  bool ok = false;
  std::string error;
  CameraIntrinsics camera;
  double rms_px = 0;             ///< overall RMS reprojection error of the final solve
  int images_used = 0;
  std::vector<CalibrationImageInfo> images;  ///< one per input image, same order
  bool recalibrated = false;     ///< outliers were dropped and the solve repeated
};

CalibrationResult calibrate_chessboard(const std::vector<cv::Mat>& images, const CalibrationOptions& opt);

}  // namespace vgrasp::vision

#pragma once
// Point projection through CameraIntrinsics with the Brown model (thesis Eqs. 4.6–4.20,
// OpenCV's formulas and coefficient order k1, k2, p1, p2[, k3[, k4, k5, k6]]).
// Frames: p_C in the camera optical frame C (metres); pixels in OpenCV's convention
// (centre of pixel (i, j) at u = i, v = j). "Normalised" = (x/z, y/z) before distortion.
// Pure functions, no allocation; undistortion is an exact fixed-point/Newton solve
// (not OpenCV's 5-iteration approximation), accurate to ~1e-12 in normalised units.

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/vision/camera_model.hpp"

namespace vgrasp::vision {

/// Brown distortion of a normalised point (x, y) → distorted normalised point.
Vec2 distort_normalized(const CameraIntrinsics& cam, const Vec2& xn);

/// Normalised point → distorted pixel (applies K incl. skew).
Vec2 normalized_to_pixel(const CameraIntrinsics& cam, const Vec2& xn);

/// Camera-frame point (z > 0) → distorted pixel.
Vec2 project_point_px(const CameraIntrinsics& cam, const Vec3& p_C);

/// Distorted pixel → undistorted normalised point (inverse of normalized_to_pixel).
Vec2 undistort_pixel(const CameraIntrinsics& cam, const Vec2& uv);

/// True when the radial distortion is monotonic (invertible) up to normalised radius r_max.
bool distortion_monotonic_up_to(const CameraIntrinsics& cam, double r_max);

}  // namespace vgrasp::vision

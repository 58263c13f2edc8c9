#pragma once
// Synthetic grey images with exact sub-pixel geometry, for tests and
// benchmarks of the modelling pipeline: anti-aliased polygons and conics by
// supersampling (area coverage), blur and Gaussian noise, and the images of
// primitives (cuboid faces, sphere silhouette) through a 3×4 camera P
// (world in metres). Pixel convention: OpenCV's (pixel (i, j) centred at u = i, v = j).

#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/stereo/camera_matrix.hpp"

namespace vgrasp::stereo {

/// Blends `value` into the CV_8UC1 image with the polygon's area coverage.
void fill_polygon_aa(cv::Mat& image, const std::vector<Vec2>& polygon_px, double value,
                     int supersample = 8);

/// Blends `value` into the image inside the ellipse x̃ᵀQx̃ < 0 (Q an ellipse
/// conic in pixels, any sign/scale).
void fill_ellipse_aa(cv::Mat& image, const Mat3& Q_px, double value, int supersample = 8);

/// Gaussian blur (sigma in px; 0 = none) then additive Gaussian noise (grey
/// levels), fixed seed.
void blur_and_noise(cv::Mat& image, double blur_sigma_px, double noise_sigma, unsigned seed);

/// The image conic (pixels) of a sphere's silhouette through P:
/// Q = K⁻ᵀ·(−(c·cᵀ − (‖c‖² − r²)·I))·K⁻¹ with c the centre in the camera
/// frame — negative inside. Throws std::invalid_argument when the camera is
/// inside the sphere.
Mat3 sphere_image_conic(const Mat34& P, const Vec3& centre_W, double radius_m);

/// The image conic (pixels) of a 3-D circle (centre, unit normal, radius in
/// metres) through P, negative inside.
Mat3 circle_image_conic(const Mat34& P, const Vec3& centre_W, const Vec3& normal_W, double radius_m);

/// A box by its pose X_WO (centre, axes along the edges) and edge lengths.
struct BoxSpec {
  Pose X_WO = Pose::Identity();
  Vec3 size_m = Vec3(0.05, 0.03, 0.02);
};
/// The 8 corners in W: index bits (x, y, z) → corner (±sx/2, ±sy/2, ±sz/2),
/// bit 0 = x, bit 1 = y, bit 2 = z (0 → −, 1 → +).
std::array<Vec3, 8> box_corners(const BoxSpec& box);

/// Draws the visible faces of the box (back faces culled), each face with
/// its own grey level from `face_values` (−x, +x, −y, +y, −z, +z).
void render_box(cv::Mat& image, const Mat34& P, const BoxSpec& box,
                const std::array<double, 6>& face_values, int supersample = 8);

}  // namespace vgrasp::stereo

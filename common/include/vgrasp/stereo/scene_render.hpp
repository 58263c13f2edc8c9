#pragma once
// Seeing the model (§2, §4.2.3 of the paper): triangle meshes of the
// primitives (the same meshes go into the glTF file), a simple mobile robot
// with a manipulator to place in the scene, a z-buffered flat-shaded
// rendering of the scene from any camera pose, and the overlay images on
// which the paper verifies its models (fitted edges, vertices and the model
// re-projected onto the input images). Pure image computation, no files.

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vgrasp/stereo/modelling.hpp"

namespace vgrasp::stereo {

struct TriangleMesh {
  std::string name;
  std::vector<Vec3> vertices_W;                 ///< metres, scene frame
  std::vector<std::array<int, 3>> triangles;   ///< counter-clockwise seen from outside
  std::array<double, 3> rgb{0.8, 0.8, 0.8};     ///< linear 0..1
};

/// Closed (watertight, outward-facing) meshes of a primitive, without
/// zero-area triangles; a rectangle is one quad (its +z side outward; glTF
/// materials are double-sided and render_view draws both sides). `segments` sets the tessellation of round shapes.
TriangleMesh mesh_of(const Primitive& p, int segments = 32);

/// Every ok object's primitives as meshes, coloured by object.
std::vector<TriangleMesh> scene_meshes(const Scene& scene, int segments = 32);

/// A mobile robot with a two-link manipulator (§4.2.3's "known model of the
/// mobile robot and the manipulator"), base on the plane z = 0 of its frame
/// R, x forward, z up, at X_WR. `scale` = 1 is a 0.5 m long base.
std::vector<TriangleMesh> robot_meshes(const Pose& X_WR, double scale = 1.0);

struct ViewCamera {
  Mat3 K = Mat3::Identity();     ///< pixels
  Pose X_WC = Pose::Identity();  ///< camera optical frame (z forward, y down) in W
  int width = 800, height = 600;
};

/// A camera at `eye` looking at `target` with world `up` (optical frame
/// z = forward, y = −up), horizontal field of view `hfov_rad`.
ViewCamera look_at(const Vec3& eye_W, const Vec3& target_W, const Vec3& up_W, double hfov_rad,
                   int width, int height);

/// Flat-shaded z-buffer rendering (BGR, 8 bit), light from the camera's
/// upper left, with an optional checkered floor: the plane z = 0 of
/// X_W_floor, 20 × 20 tiles of `grid_m` around its origin (0 disables).
cv::Mat render_view(const std::vector<TriangleMesh>& meshes, const ViewCamera& camera,
                    double grid_m = 0.0, const Pose& X_W_floor = Pose::Identity());

/// The scene's vertical (unit, in the scene frame) as the operator's
/// cameras saw it: up in the left image of view 0 (−y of that camera).
Vec3 scene_up_from_cameras(const StereoRig& rig);

/// The paper's verification image for image `image_index` (0 left, 1 right)
/// of a view: the grey input in colour, every operator rectangle (green ok,
/// red failed, with its label), the edge points kept, the fitted lines and
/// ellipses, the vertices, and each object's model re-projected (through P
/// and the distortion) in its colour. `objects` are in that view's world.
cv::Mat draw_overlay(const cv::Mat& gray, int image_index, const std::vector<ObjectResult>& objects,
                     const StereoRig& rig);

/// The colour given to object number k (BGR 0..255), shared by overlays and meshes.
cv::Scalar object_colour(size_t k);

}  // namespace vgrasp::stereo

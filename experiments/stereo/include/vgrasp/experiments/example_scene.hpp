#pragma once
// A rendered stereo scene with ground truth, for the tests, the benchmark
// figures and the example that ships with the `model` tool: a box, a
// sphere and a cylinder on a common support, seen from two viewpoints of
// the same stereo rig (the second one rotated about the scene's vertical
// axis, as the paper's multi-viewpoint experiment moves the rig), images
// rendered with anti-aliasing, blur and noise (and the rig's distortion
// when it has any), plus the operator script an operator would have
// written for it: rectangles placed around the middle of each visible
// edge and around each outline. Deterministic for a given seed.

#include <string>
#include <vector>

#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {

enum class ExampleRig {
  kPaper,   ///< the paper's printed H_L / H_R (16 mm lenses, objects ~0.36 m away)
  kOpenCv,  ///< two 640×480 cameras, f = 600 px, Brown distortion, 12 cm baseline, 0.55 m away
};

struct ExampleOptions {
  ExampleRig rig = ExampleRig::kPaper;
  double view2_rotation_rad = 76.4 * 3.14159265358979323846 / 180;  ///< about the scene's vertical (the paper's 76.4°)
  double blur_sigma_px = 0.8;
  double noise_sigma = 2.0;  ///< grey levels
  unsigned seed = 1;
  EdgeOperator op = EdgeOperator::kSobel;
  double threshold = 15.0;
  bool two_views = true;
  /// When not 0 (and two_views), a third view turned this far from view 1 about the same
  /// axis; it registers to view 2, so the scene is a chain of three viewpoints.
  double view3_rotation_rad = 0;
};

struct ExampleTruth {
  BoxSpec box;
  Vec3 sphere_centre_W = Vec3::Zero();
  double sphere_radius_m = 0;
  Vec3 cylinder_base_W = Vec3::Zero(), cylinder_axis_W = Vec3::UnitZ();  ///< end 1 centre, unit axis to end 2
  double cylinder_radius_m = 0, cylinder_height_m = 0;
  Pose X_W_view2 = Pose::Identity();  ///< view 2's world in the scene frame (view 1's world)
  Pose X_W_view3 = Pose::Identity();  ///< view 3's, when there is one
  Vec3 up_W = Vec3::UnitY();          ///< the scene's vertical (the support's normal)
};

struct ExampleScene {
  StereoRig rig;
  OperatorScript script;
  std::vector<ViewImages> images;  ///< one per script view
  ExampleTruth truth;
};

/// Renders the scene. Throws std::logic_error if a box vertex the script
/// needs is hidden in an image (a bug in the placement, not bad input).
ExampleScene make_example_scene(const ExampleOptions& options = {});

/// The camera matrix of `rig` camera i when the rig's world is moved to
/// X_W_view (points of the scene frame W seen from that view).
Mat34 camera_in_view(const StereoRig& rig, int i, const Pose& X_W_view);

}  // namespace vgrasp::stereo

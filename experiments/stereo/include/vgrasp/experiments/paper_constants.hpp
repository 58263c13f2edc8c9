#pragma once
// Constants printed in the paper "Human-assisted virtual environment modeling
// for robots" (§4.1, §4.2.2), in the paper's units (world in centimetres,
// image in pixels), plus converters to SI. Use the *_m() versions in code.

#include <utility>
#include <vector>

#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/stereo/camera_matrix.hpp"

namespace vgrasp::stereo::paper {

/// Left camera matrix H_L of §4.1 (16 mm lenses); maps [x y z 1] in cm to pixels.
inline Mat34 H_L_cm() {
  Mat34 H;
  H << 39.126310, 8.214318, 16.881193, -100.456096,  //
      -3.622237, 43.831757, -12.297145, 331.765558,   //
      -0.006779, 0.006904, 0.019769, 1.000000;
  return H;
}

/// Right camera matrix H_R of §4.1.
inline Mat34 H_R_cm() {
  Mat34 H;
  H << 47.205679, -2.942710, -11.715263, -310.788084,  //
      0.584861, 49.994324, -13.079590, 324.279067,     //
      0.009651, 0.007713, 0.021737, 1.000000;
  return H;
}

/// A camera matrix for a world in cm rewritten for a world in metres:
/// P_m = P_cm · diag(100, 100, 100, 1) (h34 stays 1).
inline Mat34 camera_cm_to_m(const Mat34& P_cm) {
  Mat34 P = P_cm;
  P.leftCols<3>() *= 100.0;
  return P;
}

inline Mat34 H_L_m() { return camera_cm_to_m(H_L_cm()); }
inline Mat34 H_R_m() { return camera_cm_to_m(H_R_cm()); }

/// Rotation R and translation T (cm) of §4.2.2 (viewpoint 2 → viewpoint 1,
/// W'' = R·W' + T, Eq. (11)).
inline Mat3 R_multiview() {
  Mat3 R;
  R << 0.234953, 0.030250, 0.971536,  //
      -0.008533, 0.999541, -0.029057,  //
      -0.971969, -0.001468, 0.235104;
  return R;
}
inline Vec3 T_multiview_cm() { return Vec3(-5.481626, 0.455810, 21.924350); }

/// Table 1: sphere radius 1.885 cm; measured centres (cm), positions 1 and 2.
inline constexpr double kSphereRadius_m = 0.01885;
inline Vec3 sphere_centre_pos1_m() { return Vec3(5.79, 5.43, 17.46) * 0.01; }
inline Vec3 sphere_centre_pos2_m() { return Vec3(5.57, 5.09, 31.09) * 0.01; }

/// §4.2.4: part sizes (m) and the true plane distances of Table 2 (m).
inline constexpr double kPart1Width_m = 0.0502, kPart1Height_m = 0.0199;
inline constexpr double kPart2Width_m = 0.1026, kPart2Height_m = 0.0203;
inline constexpr double kMatingDistances_m[3] = {0.091, 0.081, 0.071};


/// Image size assumed for the paper's cameras (not printed; 640×480 frame
/// grabber, consistent with the printed sphere pixels up to u ≈ 473).
inline constexpr int kImageWidth = 640, kImageHeight = 480;

/// The point where the optical axes of H_L and H_R come closest (midpoint of
/// the common perpendicular), in metres, and the distances (m) from each
/// camera centre to it along its axis.
struct AxesCrossing {
  Vec3 p_W;
  double distance_L_m, distance_R_m, gap_m, angle_rad;
};
AxesCrossing optical_axes_crossing(const Mat34& P_L, const Mat34& P_R);

/// H_L / H_R with the focal lengths halved (the paper's 8 mm lenses of the sphere
/// experiment, Table 1), same rotation and camera centres: {P_L, P_R} in metres.
std::pair<Mat34, Mat34> rig_8mm_m();

/// §4.1's calibration apparatus, simulated: a plate with a 3×3 grid of marks
/// (spacing `grid_step_m`) in the world x–y plane, moved in `positions` steps
/// of `plate_step_m` along world z, centred on the optical-axes crossing of
/// H_L/H_R moved along y to the image centre row (metres). 99 points with
/// the defaults, all inside both 640×480 images.
std::vector<Vec3> calibration_plate_points_m(int positions = 11, double plate_step_m = 0.010,
                                             double grid_step_m = 0.015);

/// The same apparatus placed for any rig (P_L, P_R in metres): centred on that
/// rig's optical-axes crossing moved along world y to the image centre row.
/// `offset_steps` shifts every point by (x, y in grid steps, z in plate steps):
/// (0.5, 0.5, 0.5) gives a second set of as many points lying between the
/// calibration points, for checking a calibration on points it was not fitted to.
std::vector<Vec3> plate_points_for_rig_m(const Mat34& P_L, const Mat34& P_R, int positions = 11,
                                         double plate_step_m = 0.010, double grid_step_m = 0.015,
                                         const Vec3& offset_steps = Vec3::Zero());

}  // namespace vgrasp::stereo::paper

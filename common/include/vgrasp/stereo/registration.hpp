#pragma once
// Multi-viewpoint registration (§3 of the paper): the rigid motion X_AB that
// takes a local model built from viewpoint B into viewpoint A's frame,
// p_A = X_AB · p_B (Eq. (11): W'' = R·W' + T), from common points.
//  * register_cayley: Eqs. (9)–(10) with the errata — Eq. (9)
//    (W − W′) = U·(W + W′) holds for *difference* vectors (here: points minus
//    their centroid), U skew, R = (I + U)(I − U)⁻¹, then T = W̄ − R·W̄′ (Eq. 8
//    read as W = M·W′). The Cayley form is singular at 180°: detected from the
//    conditioning of the stacked system and the recovered angle, and solved by
//    SVD instead, saying so.
//  * register_svd: Kabsch/Umeyama (no scale), valid for any rotation.
// Units: metres. Bad input (size mismatch, < 3 points) throws; degenerate
// geometry (collinear points) is a normal result with ok = false.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::stereo {

enum class RegistrationMethod { kCayley, kSvd };

struct RegistrationResult {
  bool ok = false;
  std::string reason;                 ///< why not ok, or the fallback note; empty otherwise
  RegistrationMethod method = RegistrationMethod::kSvd;  ///< what produced X_AB
  bool fell_back = false;             ///< Cayley requested, singular, SVD used
  Pose X_AB = Pose::Identity();
  /// Precision measure 1 of §3: |p_A,i − X_AB·p_B,i| for each common point (m).
  std::vector<double> residuals_m;
  double rms_m = 0, max_m = 0;
};

struct CayleyOptions {
  /// Singular when σ_min/σ_max of the stacked Eq. (9) system is below this.
  double min_conditioning = 1e-3;
  /// Also singular when the recovered rotation angle exceeds this (radians).
  double max_angle_rad = 179.0 * 3.14159265358979323846 / 180.0;
  bool fall_back_to_svd = true;
};

RegistrationResult register_cayley(const std::vector<Vec3>& p_A, const std::vector<Vec3>& p_B,
                                   const CayleyOptions& options = {});
RegistrationResult register_svd(const std::vector<Vec3>& p_A, const std::vector<Vec3>& p_B);

/// Chains pairwise registrations of consecutive viewpoints, X_{k,k+1}
/// (viewpoint k+1 into k), into poses of every viewpoint in viewpoint 0's
/// frame: result[0] = I, result[k] = X_01·X_12···X_{k−1,k}.
std::vector<Pose> chain_viewpoints(const std::vector<Pose>& X_prev_next);

/// Joint registration of several viewpoints: view v measured points
/// `points[v]` (name → p in its own frame). Minimises
/// Σ_v Σ_name |X_0v·p_v,name − q_name|² over the poses X_0v (view 0 fixed at I)
/// and the scene points q (names seen by ≥ 2 used views) by Gauss–Newton from
/// `initial` (e.g. pairwise Cayley/SVD solutions chained to view 0), q starting
/// at the mean of the initial estimates; a step that does not lower the sum ends it.
/// Views with use[v] false are left out (their pose is returned as given).
/// Throws std::invalid_argument when the sizes of points, initial and use differ.
struct JointRegistration {
  std::vector<Pose> X_0v;                          ///< adjusted poses, X_0v[0] = I
  /// Per view: the names used and |X_0v·p − q| for each (m), their RMS and maximum.
  std::vector<std::vector<std::string>> names;
  std::vector<std::vector<double>> residuals_m;
  std::vector<double> rms_m, max_m;
  double cost_initial_m2 = 0, cost_m2 = 0;         ///< the sum of squares before and after
  int iterations = 0;
};
JointRegistration register_jointly(const std::vector<std::map<std::string, Vec3>>& points,
                                   const std::vector<Pose>& initial, const std::vector<bool>& use,
                                   int max_iterations = 50, double tolerance_m2 = 1e-20);

std::vector<Vec3> transform_points(const Pose& X_AB, const std::vector<Vec3>& p_B);

/// Merges the local model of viewpoint B into A's frame (§3, Fig. 5(d)):
/// B's points are mapped by X_AB (Eq. 11); each common pair (i_A, i_B) becomes
/// the mean of p_A[i_A] and X_AB·p_B[i_B]; B's other points are appended.
/// index_of_B[j] is where B's point j ended up. Throws std::invalid_argument
/// on an index out of range or a point listed twice.
struct MergedModel {
  std::vector<Vec3> points_A;
  std::vector<int> index_of_B;
};
MergedModel merge_local_models(const std::vector<Vec3>& model_A, const std::vector<Vec3>& model_B,
                               const std::vector<std::pair<int, int>>& common, const Pose& X_AB);

/// Precision measure 2 of §3: measured vs known size. For each index pair
/// (i, j) with known length L: measured |p_i − p_j|, error measured − L.
struct SizeCheck {
  int i, j;
  double measured_m, known_m, error_m, relative_error;
};
/// Throws std::invalid_argument when the pairs and lengths differ in number
/// or an index is out of range.
std::vector<SizeCheck> size_errors(const std::vector<Vec3>& points,
                                   const std::vector<std::pair<int, int>>& pairs,
                                   const std::vector<double>& known_lengths_m);

}  // namespace vgrasp::stereo

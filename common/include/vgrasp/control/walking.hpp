#pragma once
// Walking reference generation (thesis ch. 3): LIPM with a constant CoM height z_c,
//   p = c - (z_c / g) c_ddot                                   Eqs. (3.1)-(3.2),
// forward-moving ZMP references with double support (Figs. 3.8-3.9; b = 0 gives the fixed
// ZMP of Fig. 3.8), foot trajectories (Fig. 3.11) and the circular-arc mapping of
// Eqs. (3.7)-(3.8). Two generators behind one interface:
//  - FourierWalkingGenerator: the thesis's method, Eqs. (3.3)-(3.6): the CoM of the
//    periodic steady gait as a Fourier series with a chosen number of harmonics. That is
//    only the steady-gait solution; for start and stop we add the LIPM's exact bounded
//    response to the difference between the plan's ZMP and the periodic ZMP (superposition;
//    the two-sided kernel (w/2) e^{-w|t|}, computed once per plan by a forward and a
//    backward recursive pass that is exact for piecewise-linear ZMP). On arcs, the same
//    bounded response cancels the ZMP error of the mapping (optional, ours).
//  - PreviewWalkingGenerator: ZMP preview control of Kajita et al. (2003) on the cart-table
//    model, jerk input, integral action, preview window of `preview_s`.
// Plans are built in path coordinates (s along the path, l to the left) and mapped to the
// world frame W by a PathMap (straight segments and arcs; positive r_c turns right).
// reset() allocates; next() (one control tick) does not.

#include <limits>
#include <string>
#include <vector>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

struct WalkingParams {
  double com_height_m = 0.70;      ///< z_c (ours; robot description com.height_m)
  double gravity_m_s2 = 9.81;
  double step_length_m = 0.10;     ///< B
  double foot_lateral_m = 0.10;    ///< A: foot centres at l = -A (right) and +A (left)
  double step_period_s = 1.0;      ///< T (walking period 2T)
  double double_support_s = 0.2;   ///< tau: ZMP moves from one foot to the other
  double zmp_forward_m = 0.04;     ///< b: forward ZMP travel under the sole in single support (0: fixed ZMP)
  double step_height_m = 0.04;     ///< h_s
  double start_time_s = 1.0;       ///< from standing, ZMP moves to the first support foot
  double stop_time_s = 1.0;        ///< after the last step, ZMP returns to the centre
  double standing_before_s = 2.0;  ///< standing still at the start (preview / transient window)
  double standing_after_s = 2.0;
  double dt_s = 0.005;             ///< control tick
  /// Throws std::invalid_argument naming the key and value of every bad field.
  void validate() const;
};

/// Eq. (3.7): distance between the start and end body positions, s = (N - 1) B.
double arc_path_length(int swings, double step_length_m);
/// Eq. (3.8): total heading change psi = (N - 1) B / r_c (positive r_c: right turn, heading decreases).
double arc_total_turn(int swings, double step_length_m, double turn_radius_m);

/// Sec. 6.2: the arc radius r_c from the object position. The circle tangent to the body's
/// heading (+x of B, through the pelvis) that passes through the ground point p_B_goal:
/// r_c = -(x^2 + y^2) / (2 y); > 0 turns right (goal at y < 0), +inf when y = 0.
double turn_radius_through(const Vec2& p_B_goal);
/// Arc length along that circle from the pelvis to the goal (x when straight ahead).
double arc_length_to(const Vec2& p_B_goal);

struct PathSegment {
  double length_m = std::numeric_limits<double>::infinity();
  double turn_radius_m = std::numeric_limits<double>::infinity();  ///< r_c; > 0 right turn, < 0 left, inf straight
};

/// Maps path coordinates (s, l) to the ground plane of W; the path starts at the origin
/// heading +x. The body and feet are kept tangent to the path (heading psi(s)).
class PathMap {
 public:
  PathMap();  ///< straight along +x
  explicit PathMap(std::vector<PathSegment> segments);  ///< throws for non-positive lengths / zero radius
  static PathMap arc(double turn_radius_m);             ///< one arc (Eqs. 3.7-3.8)

  double heading(double s) const;
  Vec2 position(double s, double l) const;
  /// Position, velocity and acceleration in W of a point moving in path coordinates.
  void map(double s, double l, double s_d, double l_d, double s_dd, double l_dd, Vec2& p, Vec2& v,
           Vec2& a) const;

 private:
  struct Seg {
    double s0, length, kappa, psi0;
    Vec2 p0;
  };
  const Seg& find(double s) const;
  std::vector<Seg> segs_;
};

/// Piecewise-linear function of time with values in R^2 (ZMP keyframes).
struct PiecewiseLinear2 {
  std::vector<double> t;
  std::vector<Vec2> v;
  /// Value (and slope) at time t; `hint` speeds up monotone queries (no allocation).
  Vec2 eval(double time, std::size_t& hint, Vec2* slope = nullptr) const;
};

enum class Foot { kRight, kLeft };
enum class SupportPhase { kDouble, kRightSupport, kLeftSupport };

struct Swing {
  Foot foot = Foot::kRight;
  double s_from_m = 0, s_to_m = 0, l_m = 0;  ///< path coordinates (l_m: where the foot lands sideways)
  double t_liftoff_s = 0, t_touchdown_s = 0;
  double l_from_m = 0;                        ///< where it lifts off sideways (= l_m but in a side step)
};

struct FootstepPlan {
  WalkingParams params;
  PathMap path;
  int swings = 0;                  ///< N of Eq. (3.7)
  std::vector<Swing> steps;        ///< in order; the right foot swings first
  PiecewiseLinear2 zmp_path;       ///< ZMP reference in path coordinates (s, l)
  double t_first_steady_s = 0.0;   ///< start of step 2 (the periodic gait's phase origin)
  double duration_s = 0.0;
};

/// Start (standing, ZMP to the left foot), N swings of B (the last one brings the feet
/// together, so the body travels (N - 1) B, Eq. 3.7), stop. Throws for bad params or N < 2.
FootstepPlan make_footstep_plan(const WalkingParams& params, int swings, const PathMap& path = PathMap());

/// A step sideways by lateral_m (+ left; |lateral_m| < 2 A): from standing, the foot on the
/// side of the motion swings out by lateral_m, then the other one follows, and the body
/// stands again lateral_m to the side — the same timing as make_footstep_plan's first two
/// swings (start, T - tau single support, tau double support), the ZMP on the support sole in
/// single support and at the middle of the new stance at the end. Throws for bad params.
FootstepPlan make_side_step_plan(const WalkingParams& params, double lateral_m);

/// Feet in W at time t: flat soles (parallel to the ground), yaw tangent to the path,
/// cycloidal swing of height h_s during single support. `hint` is the swing index.
void foot_poses(const FootstepPlan& plan, double t, std::size_t& hint, Pose& X_WF_right, Pose& X_WF_left,
                SupportPhase& phase);

struct WalkingReference {
  double t_s = 0.0;
  Vec3 p_W_com = Vec3::Zero(), v_W_com = Vec3::Zero(), a_W_com = Vec3::Zero();
  Vec2 p_W_zmp_ref = Vec2::Zero();   ///< ZMP reference
  Vec2 p_W_zmp_lipm = Vec2::Zero();  ///< ZMP of the generated CoM, c - (z_c/g) c_ddot
  Pose X_WF_right = Pose::Identity(), X_WF_left = Pose::Identity();
  double pelvis_yaw_rad = 0.0;
  SupportPhase phase = SupportPhase::kDouble;
};

class WalkingPatternGenerator {
 public:
  virtual ~WalkingPatternGenerator() = default;
  virtual const char* name() const = 0;
  /// Prepares the whole plan (may allocate); the first next() returns t = 0.
  virtual void reset(const FootstepPlan& plan) = 0;
  /// One control tick: fills `out` for the current time and advances by dt; returns false
  /// (leaving `out` untouched) once the plan is over. Never allocates.
  virtual bool next(WalkingReference& out) = 0;
  virtual double duration_s() const = 0;
};

/// Fourier-series coefficients of a periodic piecewise-linear signal, exact per segment.
struct FourierSeries {
  double period_s = 1.0, t0_s = 0.0, a0 = 0.0;
  std::vector<double> a, b;  ///< cos / sin coefficients of harmonics 1..K
  /// Value, first and second derivative of the truncated series at t.
  void eval(double t, double& f, double& f_d, double& f_dd) const;
};
/// `keyframes` cover exactly one period (first time t0, last time t0 + period).
FourierSeries fourier_of_piecewise_linear(const std::vector<double>& t, const std::vector<double>& v, int harmonics);

/// Eq. (3.6) as printed: sine coefficients b_k of the lateral CoM reference (period 2T,
/// t = 0 in the middle of a double support whose ramp from -A to +A spans [-tau, tau]).
double thesis_lateral_coefficient(int k, double A, double T, double tau, double omega_n);

class FourierWalkingGenerator final : public WalkingPatternGenerator {
 public:
  /// `correct_turn`: cancel the ZMP error that mapping the straight-walk CoM onto an arc
  /// causes (ours; false = the thesis's plain mapping of Eqs. 3.7-3.8).
  explicit FourierWalkingGenerator(int harmonics = 100, bool correct_turn = true);
  const char* name() const override { return "fourier"; }
  void reset(const FootstepPlan& plan) override;
  bool next(WalkingReference& out) override;
  double duration_s() const override { return plan_.duration_s; }

  /// Steady-gait CoM in path coordinates (the Fourier part alone, Eqs. 3.3-3.6), and the
  /// periodic ZMP it is the solution for; for tests and plots.
  void steady_com(double t, Vec2& c, Vec2& c_d, Vec2& c_dd) const;
  Vec2 periodic_zmp(double t) const;

 private:
  int harmonics_;
  bool correct_turn_;
  FootstepPlan plan_;
  double omega_ = 0.0, trend_slope_ = 0.0;
  FourierSeries fx_, fy_;
  std::vector<Vec2> trans_c_, trans_cd_, trans_cdd_;  ///< transient per tick (path coordinates)
  std::vector<Vec2> corr_c_, corr_cd_, corr_cdd_;     ///< turn correction per tick (W)
  std::size_t tick_ = 0, n_ticks_ = 0, zmp_hint_ = 0, foot_hint_ = 0;
};

struct PreviewOptions {
  double preview_s = 1.6;    ///< preview window
  double q_error = 1.0;      ///< weight of the ZMP error
  double r_input = 1e-7;     ///< weight of the jerk
};

class PreviewWalkingGenerator final : public WalkingPatternGenerator {
 public:
  explicit PreviewWalkingGenerator(PreviewOptions options = {});
  const char* name() const override { return "preview"; }
  void reset(const FootstepPlan& plan) override;
  bool next(WalkingReference& out) override;
  double duration_s() const override { return plan_.duration_s; }

 private:
  PreviewOptions opt_;
  FootstepPlan plan_;
  double g_i_ = 0.0;
  Eigen::RowVector3d g_x_ = Eigen::RowVector3d::Zero();
  std::vector<double> g_p_;    ///< preview gains, j = 1..N
  std::vector<Vec2> zmp_ref_;  ///< per tick, extended by the preview window
  Eigen::Matrix3d A_ = Eigen::Matrix3d::Identity();
  Vec3 B_ = Vec3::Zero();
  Eigen::RowVector3d C_ = Eigen::RowVector3d::Zero();
  Vec3 x_state_ = Vec3::Zero(), y_state_ = Vec3::Zero();
  Vec2 err_sum_ = Vec2::Zero();
  std::size_t tick_ = 0, n_ticks_ = 0, foot_hint_ = 0;
};

}  // namespace vgrasp::control

#pragma once
// A balance stabiliser for a position-controlled biped walking on the LIPM's references,
// closing the loop on what the robot measures (ankle force/torque sensors, joint encoders
// through the leg odometry). Three parts:
//  1. DCM feedback (Englsberger, Ott, Albu-Schäffer, "Three-dimensional bipedal walking
//     control based on divergent component of motion", IEEE T-RO 31(2), 2015, with
//     the LIPM's constant height): the divergent component xi = c + c_dot / omega of the
//     measured motion is driven back to the reference's by the desired ZMP
//         p_d = p_ref + (1 + k / omega) (xi - xi_ref),
//     where the CoM error is the pelvis's (the estimate against the command: the limbs move
//     as commanded, so the whole body's CoM is off by what the pelvis is).
//  2. ZMP distribution (Kajita et al., "Biped walking stabilization based on linear
//     inverted pendulum tracking", IROS 2010, simplified): in single support
//     the support sole's centre of pressure is p_d clamped into the sole; in double support
//     p_d's component along the line between the soles' centres picks nothing (the force
//     split is left to the gait), the rest moves both soles' centres of pressure.
//  3. Foot damping control (Kajita 2010): each loaded sole's commanded roll and
//     pitch yield to the error of its ankle moment,
//         d(theta)/dt = (tau_measured - tau_desired) / D - theta / T_recover,
//     so the ankle acts as a damper around the desired centre of pressure, and returns to
//     the reference posture when unloaded.
//  4. Foot force difference control (Kajita 2010): in double support the soles' heights
//     move apart until the difference of their normal forces is the one the distribution
//     asks for (the share of each sole from where p_d lies between them):
//         d(dz)/dt = K ((f_L,d - f_R,d) - (f_L - f_R)) - dz / T_recover,
//     the left sole lowered and the right raised by dz / 2 (dz > 0 loads the left).
// Pure math: the caller supplies the measurements and applies the offsets to the IK's foot
// targets (adjusted()).
#include <array>

#include "vgrasp/control/walking.hpp"
#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control {

/// The gains are ours, chosen on the thesis's gait (A = B = 0.1 m, T = 1 s, tau = 0.2 s)
/// and the control client's faster one (T = 0.5 s, tau = 0.1 s) under MuJoCo, by a scan of D in
/// 500-3000 N m s/rad and K in 5e-6 to 3e-4 m/(N s) (physics_walk; docs/simulator.md).
struct BalanceOptions {
  double dcm_gain_per_s = 3.0;         ///< k (1/s); 0 disables the DCM feedback (p_d = p_ref)
  double damping_n_m_s = 1000.0;       ///< D (N m s / rad) of the foot damping control; <= 0 disables it
  double recovery_time_s = 0.5;        ///< T_recover
  double max_foot_tilt_rad = 0.10;     ///< each offset clamped to +- this
  double rate_filter_s = 0.02;         ///< first-order low-pass on the pelvis error's rate
  double max_zmp_offset_m = 0.08;      ///< |p_d - p_ref| at most this
  double min_foot_force_n = 50.0;      ///< a sole with less is not controlled (in the air)
  double sole_margin_m = 0.01;         ///< desired centres of pressure this far inside the soles
  double force_gain_m_per_n_s = 1.5e-5; ///< K of the force difference control; <= 0 disables it
  double max_foot_height_m = 0.02;     ///< |dz| at most this
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// One sole's measurement: what the ground exerts, in the sole's frame F (x forward, z up,
/// origin at the sole's centre).
struct SoleMeasurement {
  double fz_n = 0.0;               ///< normal force (N, >= 0 when loaded)
  Vec2 cop_F = Vec2::Zero();       ///< centre of pressure in F (m)
  Pose X_WF = Pose::Identity();    ///< where the robot believes the sole is (odometry and encoders)
};

struct BalanceInput {
  Vec2 zmp_ref = Vec2::Zero();           ///< the gait's ZMP reference (W)
  Vec2 pelvis_error_m = Vec2::Zero();    ///< estimated minus commanded pelvis position (W, horizontal)
  SupportPhase phase = SupportPhase::kDouble;
  std::array<SoleMeasurement, 2> soles;  ///< right, left
};

struct BalanceOutput {
  Vec2 zmp_desired = Vec2::Zero();  ///< p_d (W)
  Vec2 zmp_measured = Vec2::Zero(); ///< the soles' combined centre of pressure (W); valid if loaded
  bool loaded = false;              ///< the soles carry more than min_foot_force_n together
  Vec2 dcm_error_m = Vec2::Zero();  ///< xi - xi_ref
  /// Per sole (right, left): roll and pitch to add to its commanded orientation (rad, about
  /// the sole's x and y axes), and its desired centre of pressure in F.
  std::array<Vec2, 2> foot_tilt_rad{Vec2::Zero(), Vec2::Zero()};
  std::array<Vec2, 2> cop_desired_F{Vec2::Zero(), Vec2::Zero()};
  /// Per sole (right, left): height to add to its commanded position (m, along W's z).
  std::array<double, 2> foot_dz_m{0.0, 0.0};
};

class BalanceStabiliser {
 public:
  BalanceStabiliser(double com_height_m, double gravity_m_s2, double sole_length_m, double sole_width_m,
                    BalanceOptions options = {});
  void reset();
  /// One control tick (dt > 0).
  const BalanceOutput& update(const BalanceInput& in, double dt);
  const BalanceOutput& output() const { return out_; }
  const BalanceOptions& options() const { return o_; }
  /// A commanded sole pose with the stabiliser's roll and pitch about its own axes, raised by dz.
  static Pose adjusted(const Pose& X_WF, const Vec2& tilt_rad, double dz_m);

 private:
  BalanceOptions o_;
  double omega_, half_length_, half_width_;
  Vec2 last_error_ = Vec2::Zero(), error_rate_ = Vec2::Zero();
  double dz_ = 0.0;
  bool first_ = true;
  BalanceOutput out_;
};

}  // namespace vgrasp::control

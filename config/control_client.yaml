# control_client configuration (vgrasp::control_client::load_client_config).
# Every key is optional (the defaults are the values below, also built into the code);
# unknown keys and invalid values are errors naming the key. SI units; angles in degrees
# only in keys ending _deg.
gaze:                        # thesis ch. 5 (IBVS of the marker centre with the neck)
  mode: full                 # full (our interaction-matrix law with depth) | thesis (Eq. 5.17)
  lambda_per_s: 3.0          # convergence rate of the image error
  feed_forward: true
  default_depth_m: 1.0
  limit_margin_deg: 0.0
search:                      # target lost / not yet seen: sweep the neck
  pan_amplitude_deg: 60
  pan_speed_deg_s: 30
  tilt_deg: 0
  timeout_s: 30              # searching longer -> LOST
  survey: true               # at the first sighting sweep the tilt range and track the nearest marker seen (ours)
  survey_tilt_speed_deg_s: 40
  survey_return_timeout_s: 3.0  # then back to the nearest sighting's neck angles, at most this long
walking:
  mode: single_step          # single_step (thesis: step, stop, re-observe) | continuous (replan at step boundaries)
  generator: preview         # preview (Kajita 2003) | fourier (thesis Eqs. 3.3-3.6); for bridges that run it
  max_step_m: 0.10           # B
  min_step_m: 0.02
  min_turn_radius_m: 0.30    # |r_c| never smaller
  max_back_step_m: 0.08      # corrective steps (ours) near the stand point when no forward arc
  max_side_step_m: 0.08      # reaches it: straight back, or forward/back plus sideways...
  max_fine_steps: 8          # ...at most this many...
  fine_zone_m: 0.6           # ...and only within this of the stand point
  step_period_s: 0.5         # T
  double_support_s: 0.1      # tau
  step_height_m: 0.04
  foot_lateral_m: 0.10       # A
  zmp_forward_m: 0.04        # b
  max_steps: 60
  normal_trust_near_m: 0.8   # plan the stand point along the face normal nearer than this,
  normal_trust_far_m: 1.6    # along the line of sight beyond this, blended between
  min_face_distance_m: 0.22  # no step ends with the pelvis nearer the box's face plane
  table_half_width_m: 0.8    # (within this sideways of the box: the table it stands on)
grasp:                       # thesis Sec. 6.2; the IK decision is decide_grasp (common/control)
  approach: front            # front | top
  pregrasp_distance_m: 0.08
  finger_clearance_m: 0.01
  limit_margin_deg: 5
  stand_x_m: 0.33            # box centre in the pelvis frame where the robot stops to grasp
  stand_y_m: -0.25           # (right of the pelvis, in the right arm's workspace)
  arrive_tol_m: 0.04
  arrive_tol_deg: 8          # and the heading; farther off, turning steps (two short arcs) on the spot
  arm_tol_deg: 1.0
  position_tol_m: 0.01       # measured gripper vs grasp point before the gripper may close
  squeeze_m: 0.01
  grip_tol_m: 0.004
  lift_height_m: 0.05
  table_clearance_m: 0.02    # the arm stays this far above the table top (the box's bottom)
  box_clearance_m: 0.015     # and this far outside the box (link radius + margin)...
  finger_length_m: 0.055     # ...except the fingers, this long before the gripper point (the palm counts)
  phase_timeout_s: 10
behaviour:
  tick_hz: 100
  settle_s: 0.3              # standing still this long before observations count (single step)
  observations_per_decision: 3
  freshness_s: 0.3           # no observation for this long -> target lost
  centred_tol: 0.05
  track_max_s: 2.0
  jump_gate_m: 0.25          # marker farther than this from the estimate (in W): ignored...
  jump_reset_s: 3.0          # ...unless only such observations came for this long...
  jump_reset_after_walking: true   # ...also after the first step (false: before it only; fewer walks to decoys, fewer grasps)
  scale_min_spread_m: 0.12   # once the camera moved this much (rms) seeing the target...
  scale_tolerance: 0.25      # ...estimates that fit another size (|k - 1| above this) are a smaller red square: ignored (0: off)
  target_min_height_m: 0.5   # the marker's centre above the floor (on a box on a table): sightings lower...
  target_max_height_m: 1.2   # ...or higher are another red object (both 0: off)
safety:                      # the safety layer between behaviour and robot (second, looser check)
  joint_margin_deg: 0.0      # commanded joints stay this far inside their limits
  max_step_length_m: 0.35    # longer steps are refused
  max_back_step_m: 0.15      # longer back steps are refused
  max_side_step_m: 0.15      # longer side steps are refused
  min_turn_radius_m: 0.15    # tighter arcs are refused
  pose_freshness_s: 0.4      # no steps while the object pose is older than this
  max_position_sigma_m: 0.10 # ... or more uncertain (1 sigma of the marker position)
  # ... or seems to move: against each observation of the last motion_window_s, the
  # displacement beyond motion_noise_sigmas x their combined sigma, over the time between
  # them, faster than this (defaults for a static object: odometry and gait error only)
  max_object_speed_m_s: 0.10
  max_object_turn_rate_deg_s: 30
  motion_noise_sigmas: 3.0
  motion_window_s: 1.0
  jump_settle_observations: 3        # consistent observations needed after such a motion
  max_clock_lead_s: 0.05     # an observation time ahead of the robot's clock by more is refused
  min_position_sigma_m: 0.0005       # uncertainties are never taken below these floors
  min_rotation_sigma_deg: 0.1        # (the detector's own floor is applied first)
  grasp_arm_tolerance_deg: 1.5   # the gripper closes only with the arm this close to the verified grasp
  fall_max_tilt_deg: 12.0        # a robot reporting its IMU: a pelvis tilted more is falling (safe stop) ...
  fall_onset_tilt_deg: 5.0       # ... and so is one tilted more than this
  fall_onset_rate_deg_s: 20.0    #     while tilting away faster than this
box:                         # the box carrying the marker (marker on the front face)
  width_m: 0.06
  height_m: 0.12
  depth_m: 0.06
marker:
  p_OF_face_m: [0.0, 0.0, 0.0]   # centre of the marked face in the marker frame O

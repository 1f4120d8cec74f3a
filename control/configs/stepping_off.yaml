# The default controller (default.yaml) with push recovery by stepping switched off: the
# reference for the stepping-off push sweep (scenarios/push_sweep_stepping_off.yaml).
# tests/test_stepping.py checks that it differs from default.yaml in stepping.enabled only.
# Whole-body controller configuration (validated by mimetic_control.config).
# Units: m, s, rad, Hz. Per-joint values: {default: x, joint_name: y, ...}.
rates:
  physics_hz: 1000        # MuJoCo timestep 0.001 s
  wbc_hz: 100             # whole-body QP rate
  decision_period_s: 0.03 # reference / decision loop period (paper: 30 ms)

tasks:
  posture:
    weight: 1.0
    joint_weights:
      default: 1.0
  trunk:
    weight: 10.0
  com:
    weight: 100.0
  swing_foot:
    weight: 50.0
  regularization: 0.0001

self_collision:
  enabled: true
  margin_m: 0.005    # keep pairs at least this far apart
  trigger_m: 0.03    # constraint active below this distance

support:
  com_margin_m: 0.01      # CoM kept this far inside the support polygon
  shift_margin_m: 0.0125  # CoM this far inside the stance foot before the swing foot lifts
  shift_timeout_s: 1.5    # give up lifting if the CoM is not over the stance foot by then
  shift_speed_mps: 0.08   # top speed of the nominal CoM target
  shift_accel_mps2: 0.5   # its acceleration limit
  double_lateral_limit_m: 0.02 # double support: reference weight shift kept this close to the centre
  min_single_s: 0.2       # shortest single-support phase
  lift_delay_s: 0.2       # the reference must ask for single support this long before a lift
  swing_clearance_m: 0.035 # minimum swing-foot sole height during single support
  land_time_s: 0.3        # swing foot descent to the floor
  settle_time_s: 0.6     # CoM back to the centre after landing, before the next lift
  emergency_capture_margin_m: 0.01 # capture point this far outside the stance sole: land now
  emergency_land_time_s: 0.12      # ... with this (faster) descent
  touchdown_force_n: 4.0  # swing-foot normal force that ends the descent (contact detected)
  com_height_m: 0.3       # nominal CoM height for the capture point (omega = sqrt(g/h))

balance:
  trunk_kp: 0.5           # trunk target tilted against the measured trunk tilt (hip strategy)
  com_kp: 0.3             # CoM target correction per metre of measured CoM error
  capture_kp: 1.25        # ... per metre of capture-point error
  max_correction_m: 0.03
  velocity_filter_hz: 20.0

smoothing:
  max_velocity:
    default: 3.0
  max_acceleration:
    default: 20.0
  max_jerk:
    default: 300.0

limits:
  joint_limits: true
  velocity_limits: true
  velocity_scale: 0.9     # fraction of the model's velocity limits used by the QP
  joint_margin_rad: 0.02  # QP joint limits shrunk by this much

failsafe:
  max_consecutive_failures: 50
  max_command_step_rad: 0.5   # a solution jumping more than this per tick is rejected

fall:
  min_trunk_height_m: 0.12
  max_tilt_deg: 45.0

metrics:
  joint_limit_tolerance_rad: 0.03
  torque_saturation_frac: 0.99
  self_contact_tolerance_m: 0.001 # [m] any two non-adjacent robot bodies closer than this
                                  # (all pairs, checked every WBC tick) count as a self-contact
  cop_edge_m: 0.002         # [m] the measured CoP nearer a sole edge counts in cop_edge_s

stepping:                   # push recovery by stepping (mimetic_control.stepping)
  enabled: false
  trigger_margin_m: -0.01   # step when the predicted capture point is less than this inside
  predict_s: 0.05           # ... the support polygon, predicted this far ahead [s]
  trigger_rate_mps: 0.4     # ... also from its measured rate, when that is faster (a push)
  step_time_min_s: 0.12     # step duration bounds (lift-off to touchdown) [s]
  step_time_max_s: 0.5
  step_time_nominal_s: 0.2
  swing_speed_mps: 1.0      # the step lasts at least swing distance / this
  reach_forward_m: 0.1      # landing relative to the stance foot: forward,
  reach_backward_m: 0.1     # ... backward,
  reach_outward_m: 0.2      # ... sideways (centre to centre),
  reach_diagonal_m: 0.16    # ... |dx| + |dy - nominal_width_m| (the corners)
  min_width_m: 0.06         # no crossing: at least this far to its own side
  min_foot_gap_m: 0.025     # soles at least this far apart (self-collision)
  nominal_width_m: 0.112    # the guard stance
  max_steps: 3              # recovery steps per push
  chain_margin_m: -0.01     # [m] after a step, another unless the capture point is this far
                            # inside (0.01 closes some holes, but costs mid-kick pushes)
  recovered_margin_m: -0.01 # [m] once recovered, the trigger margin (it was -0.02, twice:
                            # a robot standing pitched on one sole fell before it stepped)
  cop_fraction: 0.5         # the stance CoP assumed this far toward the capture point
  capture_margin_m: 0.005   # captured: the capture point this far inside after touchdown
  capture_blend: 0.0        # 0: aim the capture point at the new foot (0.5: between the feet)
  double_support_s: 0.05    # between two recovery steps
  weight_capture: 1.0       # QP weights: capture point at touchdown,
  weight_nominal: 0.05      # ... landing near the guard stance,
  weight_time: 0.001        # ... duration near step_time_nominal_s
  replan_every: 1           # re-plan the landing during the swing every n ticks (0: never)
  stance_load_fraction: 0.2 # a foot carrying less than this of the weight is not stood on
  clearance_m: 0.02         # recovery swing-foot height [m]
  land_fraction: 0.3        # part of the step spent descending
  return_step: false        # afterwards step back to guard (true: a mid-duck forward push of
                            # 2.5 N s still falls on the way back);
                            # false: a re-centred stance where the feet landed
  return_delay_s: 0.3       # ... after this long in double support [s]
  return_swing_s: 0.4
  return_tolerance_m: 0.01  # ... unless the foot is within this of its guard placement
  return_calm_mps: 0.05     # ... once the measured CoM moves slower than this [m/s]
  return_wait_s: 2.0        # ... or give up after this much longer [s]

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

# Ducks at twice the nominal depth, slowly: the knee and hip references reach the joint limits
# (the motion library clips them 0.01 rad inside), so the QP's joint limits (shrunk by
# limits.joint_margin_rad) are active -- the stability check's joint-limit probe.
name: duck_deep
description: duck at amplitude 2.0 and speed 0.6 (references at the joint limits)
duration_s: 10.0
reference:
  kind: repeat
  patterns: [duck]
  amplitude: [2.0, 2.0]
  speed: [0.6, 0.6]
  variation: 1.0
  gap_s: [0.0, 0.3]
expect:
  min_com_margin_m: {min: 0.01}
  max_tilt_deg: {max: 6.0}
  min_command_limit_margin_rad: {min: 0.015}   # the QP keeps joint_margin_rad (0.02)

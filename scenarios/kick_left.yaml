# Repeats the kick_left pattern with random varied demonstrations.
name: kick_left
description: kick_left repeated with random amplitude, speed and variation
duration_s: 10.0
reference:
  kind: repeat
  patterns: [kick_left]
  amplitude: [0.8, 1.2]
  speed: [0.85, 1.15]
  variation: 1.0
  gap_s: [0.0, 0.3]
expect:                      # checked by `mimetic run` (exit 1 when broken); also: no fall,
                             # the safety counters 0 (mimetic_scenarios.expect)
  min_com_margin_m: {min: 0.008}
  max_tilt_deg: {max: 8.0}
  max_swing_foot_height_m: {min: 0.05}
  single_support_s: {min: 2.0}

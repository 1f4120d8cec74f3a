# Random pattern switches every 0.2-1 s (mid-pattern), smoothed by Ruckig.
name: switch_storm
description: a new random pattern every 0.2-1.0 s, cutting the running one mid-way
duration_s: 60.0
reference:
  kind: switch_storm
  patterns: [guard, punch_left, punch_right, duck, leg_guard, kick_left, kick_right, step_back, idle_sway]
  amplitude: [0.8, 1.2]
  speed: [0.85, 1.15]
  variation: 1.0
  switch_interval_s: [0.2, 1.0]
expect:                      # checked by `mimetic run` (exit 1 when broken); also: no fall,
                             # the safety counters 0 (mimetic_scenarios.expect)
  min_com_margin_m: {min: 0.005}
  max_tilt_deg: {max: 8.0}

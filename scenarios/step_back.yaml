# Repeats the step_back pattern with random varied demonstrations.
name: step_back
description: step_back repeated with random amplitude, speed and variation
duration_s: 10.0
reference:
  kind: repeat
  patterns: [step_back]
  amplitude: [0.8, 1.2]
  speed: [0.85, 1.15]
  variation: 1.0
  gap_s: [0.0, 0.3]
expect:                      # checked by `mimetic run` (exit 1 when broken); also: no fall,
                             # the safety counters 0 (mimetic_scenarios.expect)
  min_com_margin_m: {min: 0.03}
  max_tilt_deg: {max: 3.0}

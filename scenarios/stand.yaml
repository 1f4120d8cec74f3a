# Standing in guard with trunk pushes (0.1 s each) in all four directions.
name: stand
description: guard stance, 1.0 N*s trunk pushes forward, backward, left, right
duration_s: 10.0
reference:
  kind: stand
pushes:
  - {time: 1.0, direction: forward, impulse: 1.0, duration: 0.1}
  - {time: 3.0, direction: backward, impulse: 1.0, duration: 0.1}
  - {time: 5.0, direction: left, impulse: 1.0, duration: 0.1}
  - {time: 7.0, direction: right, impulse: 1.0, duration: 0.1}
expect:                      # checked by `mimetic run` (exit 1 when broken); also: no fall,
                             # the safety counters 0 (mimetic_scenarios.expect)
  min_com_margin_m: {min: 0.02}
  max_tilt_deg: {max: 8.0}

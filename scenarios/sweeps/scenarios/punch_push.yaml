# Left punches (the seed draws their amplitude, speed and timing) with a forward and a
# backward trunk push near the standing push limit (about 1.3 N*s, see push_sweep).
name: punch_push
description: 6 s of varied left punches, 1.25 N*s pushes forward at 1.5 s and backward at 3.5 s
duration_s: 6.0
reference:
  kind: repeat
  patterns: [punch_left]
  amplitude: [0.8, 1.2]
  speed: [0.85, 1.15]
  variation: 1.0
  gap_s: [0.0, 0.3]
pushes:
  - {time: 1.5, direction: forward, impulse: 1.25, duration: 0.1}
  - {time: 3.5, direction: backward, impulse: 1.25, duration: 0.1}

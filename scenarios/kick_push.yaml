# Pushes during single support: nominal left kicks (no random variation, so the single-support
# phases are the same on every seed: 1.04-2.34 s and 5.24-6.54 s with the default controller),
# a 0.6 N*s push to the left in the middle of the first, a 0.8 N*s push to the right in the
# middle of the second. `mimetic run scenarios/kick_push.yaml --video kick_push.mp4`.
name: kick_push
description: nominal left kicks pushed in mid single support (left 0.6 N*s, right 0.8 N*s)
duration_s: 8.0
reference:
  kind: repeat
  patterns: [kick_left]
  amplitude: [1.0, 1.0]
  speed: [1.0, 1.0]
  variation: 0.0
  gap_s: [1.0, 1.0]
pushes:
  - {time: 1.64, direction: left, impulse: 0.6, duration: 0.1}
  - {time: 5.84, direction: right, impulse: 0.8, duration: 0.1}
expect:
  min_com_margin_m: {min: 0.005}
  max_tilt_deg: {max: 10.0}
  max_swing_foot_height_m: {min: 0.05}
  single_support_s: {min: 2.0}

# CI-size scenario for tests/test_sweep.py: 1.5 s of varied guard motions (the seed draws
# them) with a 1 N*s forward trunk push at 0.4 s that the robot survives.
name: tiny_push
description: 1.5 s of guard motions, a 1 N*s forward push at 0.4 s
duration_s: 1.5
reference:
  kind: repeat
  patterns: [guard]
  amplitude: [0.8, 1.2]
  speed: [0.85, 1.15]
  variation: 1.0
pushes:
  - {time: 0.4, direction: forward, impulse: 1.0, duration: 0.1}

# CI-size scenario for tests/test_sweep.py: a forward push far beyond the push limit
# (about 1.3 N*s standing, see push_sweep): every run falls and must be listed as failing.
name: tiny_big_push
description: standing, an 8 N*s forward push at 0.3 s (the robot falls)
duration_s: 1.5
reference:
  kind: stand
pushes:
  - {time: 0.3, direction: forward, impulse: 8.0, duration: 0.1}

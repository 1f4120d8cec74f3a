# CI-size push bisection for tests/test_sweep.py: forward only, to 0.25 N*s (5 short runs;
# with stepping the limit is about 2.8 N*s, inside the 4 N*s bound).
name: tiny_push_limit
description: largest survived forward push to 0.25 N*s, standing
duration_s: 1.5
reference:
  kind: stand
push_sweep:
  directions: [forward]
  max_impulse: 4.0
  tolerance: 0.25
  push_time: 0.3
  duration: 0.1
  settle_s: 1.0

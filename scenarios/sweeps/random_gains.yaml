# Random search: 12 points drawn uniformly in the ranges (seeded), x 2 seeds of kicks.
#   mimetic sweep scenarios/sweeps/random_gains.yaml --workers 2
name: random_gains
description: random balance gains on repeated left kicks (single support)
scenarios: [kick_left]
seeds: [0, 1]
duration_s: 6.0
random:
  samples: 12
  seed: 0
  ranges:
    balance.com_kp: [0.0, 1.0]
    balance.capture_kp: [0.0, 3.0]

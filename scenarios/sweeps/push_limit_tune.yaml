# "Find the gains that maximise the push limit": Ray Tune with OptunaSearch (TPE) proposes
# 16 sets of three balance gains; each trial runs the forward/backward push bisection and
# reports the smaller of the two limits.
#   mimetic sweep scenarios/sweeps/push_limit_tune.yaml --workers 2
name: push_limit_tune
description: Optuna search of the balance gains for the largest push limit (min of fwd/back)
scenarios: [scenarios/push_limit_fb.yaml]
seeds: [0]
tune:
  metric: push_limit_min_Ns
  mode: max
  aggregate: mean
  samples: 16
  seed: 0
  ranges:
    balance.com_kp: [0.0, 1.0]
    balance.capture_kp: [0.0, 3.0]
    balance.trunk_kp: [0.0, 1.0]

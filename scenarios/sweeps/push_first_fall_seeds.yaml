# The standing first-fall limits over 10 seeds (push_first_fall_seeds.yaml), stepping on: one
# Ray task per seed (about 3 min each on one core); summary.md ends with min / median / max.
#   mimetic sweep scenarios/sweeps/push_first_fall_seeds.yaml --workers 2
name: push_first_fall_seeds
description: the standing first-fall push limits over 10 seeds (stepping on)
scenarios: [../push_first_fall_seeds.yaml]
grid:
  stepping.enabled: [true]

# The push limits over 10 seeds, stepping on and off: 2 x 10 bisection tables (one Ray task
# per seed, about 4 min each on one core); summary.md ends with min / median / max per key.
#   mimetic sweep scenarios/sweeps/push_seeds.yaml --workers 2
name: push_seeds
description: push_sweep_seeds.yaml with stepping on and off
scenarios: [../push_sweep_seeds.yaml]
grid:
  stepping.enabled: [true, false]

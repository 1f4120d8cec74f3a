# CI-size sweep (tests/test_sweep.py runs it on a local Ray with 2 CPUs): 2 values of one
# balance gain x 3 scenarios (one survives its push, one falls, one push bisection) x 2 seeds
# (the bisection takes no seed: it runs once per value).
name: tiny
description: CI smoke sweep of balance.com_kp
scenarios: [scenarios/tiny_push.yaml, scenarios/tiny_big_push.yaml,
            scenarios/tiny_push_limit.yaml]
seeds: [0, 1]
grid:
  balance.com_kp: [0.0, 0.6]

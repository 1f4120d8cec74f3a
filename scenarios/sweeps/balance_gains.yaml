# Two balance gains on a 3 x 3 grid x 3 seeds: varied punches with pushes near the limit
# (seeded), and the push limit itself (the bisection; standing, so the seed changes nothing).
#   mimetic sweep scenarios/sweeps/balance_gains.yaml --workers 2
name: balance_gains
description: balance.com_kp x balance.capture_kp on punches with pushes and on the push limit
scenarios: [scenarios/punch_push.yaml, scenarios/push_limit_fb.yaml]
seeds: [0, 1, 2]
grid:
  balance.com_kp: [0.0, 0.3, 0.6]
  balance.capture_kp: [0.0, 1.25, 2.5]

# Stability baseline of `mimetic check` (scenarios/check_spec.py explains every key).
# `value` is the figure of the reference run, stored by `mimetic check --update`; a figure
# regresses when it is worse (`worse`) by more than max(rel * |value|, abs) (abs in the
# figure's unit: the looser of the two). The counters must stay 0; a fall always fails.
# Edit tolerances by hand; values only with --update.
name: quick-push_forward
scenario: "push_sweep"
seed: 0
description: "standing forward push limit, coarse bisection (0.1 N*s)"
quick: true
push_sweep: {directions: [forward], during: [stand], max_impulse: 2, tolerance: 0.1, push_time: 1, duration: 0.1, settle_s: 1.5}
counters: []  # none checked
figures:
  - {metric: push_limit_Ns.forward, value: 2, worse: lower, rel: 0.1, abs: 0.15}

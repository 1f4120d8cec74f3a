# Stability baseline of `mimetic check` (scenarios/check_spec.py explains every key).
# `value` is the figure of the reference run, stored by `mimetic check --update`; a figure
# regresses when it is worse (`worse`) by more than max(rel * |value|, abs) (abs in the
# figure's unit: the looser of the two). The counters must stay 0; a fall always fails.
# Edit tolerances by hand; values only with --update.
name: push_sweep
scenario: "push_sweep"
seed: 0
description: "the push table: 8 directions, standing and mid-kick (bisection to 0.05 N*s)"
quick: false
counters: []  # none checked
figures:
  - {metric: push_limit_Ns.backward, value: 3.125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.backward_left, value: 3.03125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.backward_right, value: 3.03125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.forward, value: 2.90625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.forward_left, value: 3.125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.forward_right, value: 3.15625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.backward, value: 2.03125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.backward_left, value: 2.21875, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.backward_right, value: 1.28125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.forward, value: 1.46875, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.forward_left, value: 3.1875, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.forward_right, value: 1.40625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.left, value: 2.53125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_left.right, value: 0.90625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.backward, value: 2.03125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.backward_left, value: 1.28125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.backward_right, value: 2.21875, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.forward, value: 2, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.forward_left, value: 1.40625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.forward_right, value: 3.1875, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.left, value: 0.90625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.kick_right.right, value: 2.53125, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.left, value: 2.90625, worse: lower, rel: 0.1, abs: 0.1}
  - {metric: push_limit_Ns.right, value: 2.90625, worse: lower, rel: 0.1, abs: 0.1}

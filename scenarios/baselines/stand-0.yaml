# Stability baseline of `mimetic check` (scenarios/check_spec.py explains every key).
# `value` is the figure of the reference run, stored by `mimetic check --update`; a figure
# regresses when it is worse (`worse`) by more than max(rel * |value|, abs) (abs in the
# figure's unit: the looser of the two). The counters must stay 0; a fall always fails.
# Edit tolerances by hand; values only with --update.
name: stand-0
scenario: "stand"
seed: 0
description: "guard stance with the four 1 N*s pushes, whole scenario"
quick: false
counters: [self_contacts, joint_limit_violations, nan_count, qp_failures, qp_failures_unrecovered, smoother_errors, decision_errors]  # must stay 0
figures:
  - {metric: min_com_margin_m, value: 0.0354523, worse: lower, rel: 0.2, abs: 0.003}
  - {metric: min_cop_margin_m, value: 1.73226e-06, worse: lower, rel: 0.2, abs: 0.003}
  - {metric: cop_edge_s, value: 1.68, worse: higher, rel: 0.25, abs: 0.1}
  - {metric: max_tilt_deg, value: 3.76706, worse: higher, rel: 0.2, abs: 1}
  - {metric: tracking_rmse_rad, value: 0.00760993, worse: higher, rel: 0.2, abs: 0.005}
  - {metric: min_command_limit_margin_rad, value: 0.393963, worse: lower, rel: 0.2, abs: 0.003}

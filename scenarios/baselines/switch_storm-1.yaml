# Stability baseline of `mimetic check` (scenarios/check_spec.py explains every key).
# `value` is the figure of the reference run, stored by `mimetic check --update`; a figure
# regresses when it is worse (`worse`) by more than max(rel * |value|, abs) (abs in the
# figure's unit: the looser of the two). The counters must stay 0; a fall always fails.
# Edit tolerances by hand; values only with --update.
name: switch_storm-1
scenario: "switch_storm"
seed: 1
description: "switch_storm, whole scenario"
quick: false
counters: [self_contacts, joint_limit_violations, nan_count, qp_failures, qp_failures_unrecovered, smoother_errors, decision_errors]  # must stay 0
figures:
  - {metric: min_com_margin_m, value: 0.0136419, worse: lower, rel: 0.2, abs: 0.003}
  - {metric: min_cop_margin_m, value: 6.94487e-07, worse: lower, rel: 0.2, abs: 0.003}
  - {metric: cop_edge_s, value: 1.05, worse: higher, rel: 0.25, abs: 0.1}
  - {metric: max_tilt_deg, value: 2.54082, worse: higher, rel: 0.2, abs: 1}
  - {metric: max_swing_foot_height_m, value: 0.00654543, worse: lower, rel: 0.2, abs: 0.01}
  - {metric: single_support_s, value: 0.61, worse: both, rel: 0.2, abs: 0.1}
  - {metric: tracking_rmse_rad, value: 0.0428489, worse: higher, rel: 0.2, abs: 0.005}
  - {metric: max_ref_jerk, value: 300, worse: higher, rel: 0.2, abs: 50}
  - {metric: min_command_limit_margin_rad, value: 0.0512945, worse: lower, rel: 0.2, abs: 0.003}

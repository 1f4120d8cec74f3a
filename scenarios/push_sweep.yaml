# Largest 0.1 s trunk push survived per direction (bisection on the impulse), standing in
# guard, in the middle of a kick's single-support phase and in the middle of a punch and a
# duck (`during`: a pattern is played once, nominal, and pushed in the middle of its first
# single-support phase, or of the demonstration without one). With the shipped controller
# (stepping on); push_sweep_stepping_off.yaml is the same sweep with stepping off.
# `mimetic run scenarios/push_sweep.yaml` prints the table (directions x during).
name: push_sweep
description: bisection on the trunk push impulse, standing, mid-kick, mid-punch, mid-duck
duration_s: 3.1              # a standing run: push_time + duration + settle_s
reference:
  kind: stand
push_sweep:
  directions: [forward, backward, left, right, forward_left, forward_right, backward_left,
               backward_right]
  during: [stand, kick_left, kick_right, punch_left, duck]
  max_impulse: 4.0
  tolerance: 0.05
  push_time: 1.0             # standing: when the push starts [s]
  duration: 0.1
  settle_s: 2.0              # no fall within this long after the push = survived [s]

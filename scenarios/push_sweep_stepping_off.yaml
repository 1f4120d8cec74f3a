# The same sweep as push_sweep.yaml with push recovery by stepping switched off
# (controller: stepping_off, the packaged control/configs/stepping_off.yaml = default.yaml
# with stepping.enabled false).
# `mimetic run scenarios/push_sweep_stepping_off.yaml` prints the table (directions x during).
name: push_sweep_stepping_off
description: the push sweep with stepping off (the limits the soles alone give)
controller: stepping_off     # packaged with mimetic_control (control/configs/)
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

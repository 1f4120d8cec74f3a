# The standing push limits read strictly: every 0.05 N*s from 0.05 up, the limit the last push
# survived before the first one that fell (`method: first_fall`). The bisection of
# push_sweep.yaml assumes a larger push never survives where a smaller one fell; it is not so
# (a recovery that takes one step at one impulse may take two at the next), and a bisection can
# step over a fall. About 8 x 60 runs:
#   mimetic run scenarios/push_first_fall.yaml
name: push_first_fall
description: standing push limits by first fall on a 0.05 N*s grid, eight directions
duration_s: 3.1
reference:
  kind: stand
push_sweep:
  directions: [forward, backward, left, right, forward_left, forward_right, backward_left,
               backward_right]
  during: [stand]
  max_impulse: 4.0
  tolerance: 0.05
  push_time: 1.0
  duration: 0.1
  settle_s: 2.0
  method: first_fall

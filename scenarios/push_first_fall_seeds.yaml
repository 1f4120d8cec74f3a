# The strict reading of the standing push limits over 10 seeds: push_first_fall.yaml (every
# 0.05 N*s from 0.05 up; the last impulse survived below the first fall) in the randomised
# situations of push_sweep_seeds.yaml (seed 0 nominal; every other seed a robot of randomised
# masses, friction and servo gains and a push start moved up to 50 ms). About 10 x 8 x 55 runs;
# one Ray task per seed:
#   mimetic sweep scenarios/sweeps/push_first_fall_seeds.yaml --workers 2
name: push_first_fall_seeds
description: standing push limits by first fall over 10 seeds, eight directions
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
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  jitter_s: 0.05
  mass_scale: 0.05
  friction_scale: 0.2
  servo_scale: 0.1

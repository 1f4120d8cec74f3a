# The push table of push_sweep.yaml over 10 seeds: seed 0 is that sweep's nominal run; every
# other seed plays a random demonstration of the pattern (amplitude 0.8-1.2, speed 0.85-1.15,
# variation 1, as the pattern scenarios draw theirs) and starts the push up to 50 ms earlier or
# later (standing: around push_time; mid-pattern: inside its single-support phase). Every
# direction of a seed is pushed in the same situation. `mimetic run` bisects the seeds one
# after the other (about 40 min); on Ray, with stepping on and off side by side:
#   mimetic sweep scenarios/sweeps/push_seeds.yaml --workers 2
name: push_sweep_seeds
description: the push bisection table over 10 seeds (varied patterns, push start +-50 ms)
duration_s: 3.1
reference:
  kind: stand
push_sweep:
  directions: [forward, backward, left, right, forward_left, forward_right, backward_left,
               backward_right]
  during: [stand, kick_left, kick_right, punch_left, duck]
  max_impulse: 4.0
  tolerance: 0.05
  push_time: 1.0
  duration: 0.1
  settle_s: 2.0
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  jitter_s: 0.05

# The push table of push_sweep.yaml over 10 seeds. Seed 0 is that sweep's nominal run; every
# other seed is a randomised situation (mimetic_scenarios.runner): a random demonstration of the
# pattern (amplitude 0.8-1.2, speed 0.85-1.15, variation 1, as the pattern scenarios draw
# theirs), a simulated robot whose body masses (+-5 %), floor friction (+-20 %) and servo
# stiffness and damping (+-10 %) differ from the controller's model, and a push start up to
# 50 ms earlier or later (mid-pattern: inside its single-support phase). Every direction of a
# seed is pushed in the same situation. `mimetic run` bisects the seeds one after the other
# (about 40 min); on Ray, with stepping on and off side by side:
#   mimetic sweep scenarios/sweeps/push_seeds.yaml --workers 2
name: push_sweep_seeds
description: the push bisection table over 10 seeds (varied patterns, robot and push start)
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
  mass_scale: 0.05
  friction_scale: 0.2
  servo_scale: 0.1

# The push bisection of push_sweep.yaml, forward and backward only, to 0.1 N*s: the push
# limit figures (push_limit_forward_Ns, push_limit_backward_Ns, push_limit_min_Ns) of a
# sweep. The robot stands still, so the seed changes nothing here.
name: push_limit_fb
description: largest survived 0.1 s trunk push forward and backward, standing in guard
duration_s: 3.0
reference:
  kind: stand
push_sweep:
  directions: [forward, backward]
  max_impulse: 3.0
  tolerance: 0.1
  push_time: 1.0
  duration: 0.1
  settle_s: 2.0

# The virtual fight (scenarios/virtual_fight.yaml) with trunk pushes while the person attacks
# and the robot replies. The person throws punches only (the robot ducks and punches back,
# mostly on both feet); five 0.1 s pushes of 1.0-2.0 N s in four directions, one every 5.5 s.
# The attacks come every 2-5 s and each reply lasts 1-2 s, so most pushes land during a strike
# or a reply: metrics.json lists, for each push, the attack and the robot's pattern under way
# when it began, the CoM velocity it gave (com_dv_mps) and the recovery steps that followed.
# The forward and backward pushes are above the no-step limits (1.31 / 1.41 N s standing):
# they need a step. The diagonal ones are 1.0 N s: the robot's replies still include a leg
# guard or a kick now and then, and on one foot a diagonal push above about 1.1 N s falls
# (README push table). More or harder pushes per fight fall more often (notes of issue 11).
#   mimetic run scenarios/fight_push.yaml --seed N
#   python -m mimetic_benchmarks.fight_eval --scenario scenarios/fight_push.yaml [--no-pushes]
name: fight_push
description: virtual fight (punches, short-circuit replies) with trunk pushes during the attacks
duration_s: 30.0
reference:
  kind: fight
fight:
  strategy: short_circuit      # or: counter, hold
  distance_m: 0.18
  decisions: inline
  lookahead_s: 0.3
  model: ""                    # trained on the fly as virtual_fight.yaml's (the same model)
  training:
    seed: 0
    n_fights: 6
  person:
    speed: [0.7, 0.9]
    idle_s: [0.8, 2.0]
    attacks: [punch_left, punch_right]
pushes:                        # [s], [N s]; the same schema as every scenario's pushes
  - {time: 2.5, direction: forward, impulse: 2.0, duration: 0.1}
  - {time: 8.0, direction: backward, impulse: 1.5, duration: 0.1}
  - {time: 13.5, direction: forward_left, impulse: 1.0, duration: 0.1}
  - {time: 19.0, direction: backward_right, impulse: 1.0, duration: 0.1}
  - {time: 24.5, direction: forward, impulse: 1.5, duration: 0.1}
expect:
  fell: false                  # and the safety counters 0 (the default)

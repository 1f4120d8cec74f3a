# fight_push.yaml's five pushes in the full virtual fight: the person punches and kicks, so the
# robot guards with a leg and kicks back, standing on one foot for part of each reply. A push
# then meets the single-support limits of the push table (0.9-2.0 N s): several fights fall
# (README, pushes in the fight).
#   python -m mimetic_benchmarks.fight_eval --scenario scenarios/fight_push_kicks.yaml
name: fight_push_kicks
description: virtual fight (punches and kicks) with fight_push.yaml's trunk pushes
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
pushes:                        # [s], [N s]; the same schema as every scenario's pushes
  - {time: 2.5, direction: forward, impulse: 2.0, duration: 0.1}
  - {time: 8.0, direction: backward, impulse: 1.5, duration: 0.1}
  - {time: 13.5, direction: forward_left, impulse: 1.0, duration: 0.1}
  - {time: 19.0, direction: backward_right, impulse: 1.0, duration: 0.1}
  - {time: 24.5, direction: forward, impulse: 1.5, duration: 0.1}
expect:
  fell: false                  # and the safety counters 0 (the default)

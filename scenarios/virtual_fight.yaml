# The paper's virtual fight (EXPO 2005): a person faces the robot; the robot recognises the
# person's motion in the person's proto-symbol space, the state of the interaction in the
# meta proto-symbol space, and -- short-circuiting the meta recognition into the meta
# generation -- generates its reply from its own proto-symbol space: it ducks a punch and
# punches back, guards a kick with a leg and kicks back. Nothing is replayed from the motion
# library. `mimetic run scenarios/virtual_fight.yaml --seed N [--video fight.mp4]`; another
# person: `--source FILE` (a motion-capture clip, absolute or under $MIMETIC_DATA).
# Trunk pushes during the fight: a `pushes:` list as in every scenario (scenarios/fight_push.yaml).
name: virtual_fight
description: procedural person attacks; short-circuit replies from the symbol spaces
duration_s: 30.0
reference:
  kind: fight
fight:
  strategy: short_circuit      # or: counter (designed: always the recognised exchange), hold
  distance_m: 0.18             # the person stands this far in front, facing the robot [m]
  decisions: inline            # or: threaded (a worker thread; the control loop never waits)
  lookahead_s: 0.3             # the robot's next proto point is read this far ahead [s]
  model: ""                    # a folder from `mimetic train`; empty: train on the fly
  training:                    # FightTrainingConfig (procedural training fights)
    seed: 0
    n_fights: 6
  person:                      # the procedural person's style ranges
    speed: [0.7, 0.9]
    idle_s: [0.8, 2.0]
